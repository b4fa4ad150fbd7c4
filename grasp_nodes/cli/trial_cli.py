"""`grasp trial SKILL --object SPEC ...` (one grasp trial) and `grasp skills` (the catalogue)."""

from __future__ import annotations

# Handlers import their machinery inside the function on purpose (start-up time: every
# `grasp` command registers all subcommands, and must not load rclpy, pybullet or numba
# for the ones it does not run).
import argparse
import json
import math
import sys

from grasp_nodes.core.errors import GraspNodesError, SkillError
from grasp_nodes.core.mounts import MOUNTS, mounts_help


class TrialCliError(GraspNodesError):
    """A mistake in how `grasp trial` was called."""


def parse_offset_arg(text: str) -> tuple[float, float, float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise TrialCliError(f"--offset must be DX,DY[,DYAW] numbers, got {text!r}") from None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise TrialCliError(f"--offset must be 2 or 3 finite numbers, got {text!r}")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)


def parse_sets(items: list[str] | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise TrialCliError(f"--set expects key=value, got {item!r}")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise TrialCliError(f"--set {key}: {value!r} is not a number") from None
    return out


def cmd_trial(args: argparse.Namespace) -> int:
    from grasp_nodes.core.skills.base import get_skill_class

    cls = get_skill_class(args.skill)
    params = parse_sets(args.set)
    cls.resolve_params(params)  # SkillError on a bad override before anything runs
    offset = parse_offset_arg(args.offset)
    if args.ros or args.record:
        try:
            from grasp_nodes.experiments.trial_ros import run_trial_ros
        except ImportError:
            raise TrialCliError("--ros/--record need grasp_nodes.experiments.trial_ros, which "
                                "is not available in this build") from None
        result = run_trial_ros(args.skill, args.object, hand=args.hand, offset=offset,
                               seed=args.seed, params=params, record=args.record,
                               mount=args.mount)
    else:
        from grasp_nodes.experiments.trial import run_trial

        result = run_trial(args.skill, args.object, hand=args.hand, offset=offset,
                           seed=args.seed, params=params, mount=args.mount)
    if args.json:
        print(json.dumps(result))
    else:
        force = result.get("max_planar_force_n")
        print(f"{result['skill']} on {result['object']} ({result['hand']}, "
              f"{result.get('mount', '?')} mount) offset "
              f"{result['offset']}: {result['outcome']} - {result['reason']}; max planar "
              f"force {'n/a' if force is None else f'{force:.2f} N'}; "
              f"{result['duration_s']:.2f} s")
    return 0 if result["success"] else 1


def cmd_skills(args: argparse.Namespace) -> int:
    import grasp_nodes.core.skills  # noqa: F401 - registers the skills
    from grasp_nodes.core.object_classes import class_for_skill
    from grasp_nodes.core.skills.base import SKILLS

    rows = []
    for name in sorted(SKILLS):
        cls = SKILLS[name]
        oc = class_for_skill(name)
        rows.append({"name": name, "hands": list(cls.hands), "template_object":
                     cls.template_object, "summary": cls.summary,
                     "object_class": None if oc is None else {
                         "name": oc.name, "description": oc.describe()},
                     "params": {k: {"default": p.default, "min": p.lo, "max": p.hi, "doc": p.doc}
                                for k, p in cls.all_params().items()}})
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    for row in rows:
        print(f"{row['name']}  hands={','.join(row['hands'])}  template={row['template_object']}"
              f"  - {row['summary']}")
        oc = row["object_class"]
        print(f"    class: {oc['description'] if oc else '(none declared: nothing refused)'}")
        for key, p in row["params"].items():
            print(f"    {key} = {p['default']:g}  [{p['min']:g}, {p['max']:g}]  {p['doc']}")
    return 0


def add_trial_subcommands(subparsers) -> None:
    p = subparsers.add_parser("trial", help="run one grasp trial (in-process simulation)")
    p.add_argument("skill")
    p.add_argument("--object", required=True, help="object spec, e.g. pvc_tube")
    p.add_argument("--hand", choices=("sdm", "ihy", "sdm_stiff", "ihy_stiff"), default=None)
    p.add_argument("--offset", default="0,0", help="DX,DY[,DYAW] perception error (m, rad)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--mount", choices=MOUNTS, default=None,
                   help=f"where the object stands: {mounts_help()}; default: fixed for the "
                   "SDM hand (§2.4), free for the i-HY (§5.4.4 puts the cylinder on fixed)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="skill parameter")
    p.add_argument("--ros", action="store_true", help="run through the ROS graph")
    p.add_argument("--record", metavar="DIR", help="record a bag of the trial (ROS)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_trial)
    s = subparsers.add_parser("skills", help="list skills, their hands, object classes and "
                              "parameters")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_skills)


if __name__ == "__main__":  # pragma: no cover
    from grasp_nodes.cli.main import main

    sys.exit(main(["trial", *sys.argv[1:]]))

__all__ = ["SkillError", "add_trial_subcommands"]
