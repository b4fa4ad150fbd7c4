"""`grasp generality [SKILL ...]`: each skill over objects sampled from its class (issue #18).

User mistakes raise GraspNodesError subclasses; `grasp` prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import sys

from grasp_nodes.cli.experiment_cli import add_exec_args

# The handler imports the benchmark inside the function on purpose (start-up time: `grasp`
# registers every subcommand and must not load pybullet or numba for the ones it does not run).


def cmd_generality(args: argparse.Namespace) -> int:
    from grasp_nodes.experiments.generality import (
        GeneralitySpec,
        default_skills,
        run_generality,
        summary_lines,
    )

    skills = tuple(args.skills) or default_skills()
    spec = GeneralitySpec(skills, args.n, args.seed, trial_fn=args.trial_fn)
    outcome = run_generality(spec, args.out, workers=args.workers, executor=args.executor,
                             scheduler=args.scheduler, progress=not args.no_progress,
                             start_method=args.start_method)
    for line in summary_lines(outcome.results):
        print(line)
    print(f"{outcome.out_dir}: {outcome.ran} trials run, {outcome.resumed} resumed; "
          f"results.json, summary.md, generality.png")
    return 0


def add_generality_subcommands(subparsers) -> None:
    p = subparsers.add_parser(
        "generality", help="success of skills over objects sampled from their object class",
        description="Sample N objects per skill from its class (config/object_classes.yaml), "
        "try each at the nominal pose and at an offset inside the skill's basin, report success "
        "with 95 % Wilson intervals, failures by outcome and the worst objects. Resumable: the "
        "same --seed into the same --out continues, also with more skills or a larger --n.")
    p.add_argument("skills", nargs="*", metavar="SKILL",
                   help="skills to run (default: every skill with an object class)")
    p.add_argument("--n", type=int, default=30, help="objects per skill (default 30)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--out", required=True, help="output directory (resumed if it exists)")
    add_exec_args(p)
    p.set_defaults(func=cmd_generality)


if __name__ == "__main__":  # pragma: no cover
    from grasp_nodes.cli.main import main

    sys.exit(main(["generality", *sys.argv[1:]]))
