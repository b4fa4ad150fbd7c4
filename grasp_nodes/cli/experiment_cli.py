"""`grasp sweep`, `grasp reproduce`, `grasp budget`: basin-of-attraction tools (§2.4, §6.2).

x / y ranges are in mm and yaw in degrees unless suffixed (see grasp_nodes.experiments.grid).
User mistakes raise GraspNodesError subclasses; `grasp` prints one line and exits 2.
"""

from __future__ import annotations

# Handlers import their machinery inside the function on purpose (start-up time: every
# `grasp` command registers all subcommands, and must not load rclpy, pybullet or numba
# for the ones it does not run).
import argparse
import json
import math
import re
import sys
from pathlib import Path

import yaml

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.mounts import MOUNTS, mounts_help

_TRIAL_FN_HELP = argparse.SUPPRESS  # "module:function" stand-in trial (tests, plug-ins)


def _parse_sets(items: list[str] | None) -> dict:
    params = {}
    for item in items or []:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise ConfigError(f"--set expects key=value, got {item!r}")
        try:
            params[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ConfigError(f"--set {item!r}: cannot parse value: {exc}") from None
    return params


def add_exec_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, default=1, help="parallel trials (default 1)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local process pool or dask.distributed (default local)")
    p.add_argument("--scheduler", default=None,
                   help="address of a running Dask scheduler (with --executor dask)")
    p.add_argument("--start-method", choices=("spawn", "forkserver"), default="spawn",
                   help="local executor: start each fresh trial process by spawn (default) or "
                        "fork it from a server that imported the simulator once (faster)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--trial-fn", default=None, help=_TRIAL_FN_HELP)


# Ranges such as "-40:60:10" start with "-": let argparse take them as values, not options
# (argparse only does that for plain negative numbers; this widens its own matcher).
_NEGATIVE_VALUE = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.]+(e-?\d+)?:")


def _add_grid_args(p: argparse.ArgumentParser, required: bool) -> None:
    p._negative_number_matcher = _NEGATIVE_VALUE
    p.add_argument("--x", required=required, help="x offsets A:B:STEP in mm (e.g. 0:120:10)")
    p.add_argument("--y", default=None, help="y offsets A:B:STEP in mm (default 0)")
    p.add_argument("--yaw", default=None, help="yaw offsets A:B:STEP in degrees (default 0)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="skill parameter")
    p.add_argument("--seeds", type=int, default=1, help="trials per grid cell (default 1)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--mount", choices=MOUNTS, default=None,
                   help=f"where the object stands: {mounts_help()} (default: the hand's "
                        "protocol: SDM fixed, i-HY free)")


def _spec_from_args(args):
    from grasp_nodes.experiments.grid import parse_grid
    from grasp_nodes.experiments.sweep import SweepSpec

    grid = parse_grid(args.x, args.y, args.yaw)
    return SweepSpec(args.skill, args.object, grid, args.hand, args.seeds, args.seed,
                     _parse_sets(args.set), args.mount)


def _mm(r) -> str:
    return "none" if r is None else f"{r[0] * 1e3:+.0f}…{r[1] * 1e3:+.0f} mm"


def cmd_sweep(args) -> int:
    from grasp_nodes.experiments.sweep import run_sweep

    spec = _spec_from_args(args)
    outcome = run_sweep(spec, args.out, workers=args.workers, executor=args.executor,
                        scheduler=args.scheduler, trial_fn=args.trial_fn,
                        progress=not args.no_progress, start_method=args.start_method)
    s = outcome.results["summary"]
    area = s["basin_area_m2"]
    print(f"{outcome.out_dir}: {s['n_success']}/{s['n_trials']} successful "
          f"(ran {outcome.ran}, resumed {outcome.skipped}); basin area "
          f"{'n/a' if area is None else f'{area * 1e4:.1f} cm²'}; x {_mm(s['x_range_m'])}, "
          f"y {_mm(s['y_range_m'])}")
    return 0


def cmd_reproduce(args) -> int:
    from grasp_nodes.experiments.presets import reproduce
    from grasp_nodes.experiments.report import reproduce_all, write_report

    if args.report_only:  # REPORT.md again from the result files, nothing is run
        if args.name != "all":
            raise ConfigError("--report-only re-makes REPORT.md and index.html of "
                              "`grasp reproduce all`")
        print(write_report(args.out))
        return 0
    if args.name == "ch3-calibration":  # Tables 3.1/3.2: no trials, so no sweep options
        from grasp_nodes.experiments.calibration_tables import write_tables

        print(write_tables(args.out))
        return 0
    run = reproduce_all if args.name == "all" else reproduce
    name = () if args.name == "all" else (args.name,)
    report = run(*name, args.out, workers=args.workers, quick=args.quick,
                 executor=args.executor, scheduler=args.scheduler,
                 trial_fn=args.trial_fn, progress=not args.no_progress,
                 start_method=args.start_method)
    print(f"{report}")
    return 0


def _sigma(v: float | None, scale: float, what: str) -> float:
    if v is None:
        return 0.0
    if not math.isfinite(v) or v < 0:
        raise ConfigError(f"{what} must be a finite number >= 0 (got {v})")
    return v * scale


def cmd_budget(args) -> int:
    from grasp_nodes.core import variation_budget as vb
    from grasp_nodes.experiments.sweep import load_results, run_sweep, validate_spec, write_atomic

    if args.results:
        results = load_results(args.results)
        if results["sweep"]["skill"] != args.skill:
            raise ConfigError(f"{args.results} is a sweep of {results['sweep']['skill']!r}, "
                              f"not {args.skill!r}")
    else:
        if args.x is None:
            raise ConfigError("budget needs the basin: --results DIR or a grid (--x ...)")
        spec = _spec_from_args(args)
        validate_spec(spec)
        results = run_sweep(spec, Path(args.out) / "sweep", workers=args.workers,
                            executor=args.executor, scheduler=args.scheduler,
                            trial_fn=args.trial_fn, progress=not args.no_progress,
                            start_method=args.start_method).results
    sources = [
        vb.perception_source(_sigma(args.centroid_sigma, 1e-3, "--centroid-sigma"),
                             _sigma(args.axis_sigma, math.pi / 180, "--axis-sigma")),
        vb.arm_source(_sigma(args.arm_sigma, 1e-3, "--arm-sigma")),
        vb.object_source(_sigma(args.object_sigma, 1e-3, "--object-sigma")),
    ]
    basin = vb.Basin.from_results(results)
    if args.mirror_x:
        basin = basin.mirrored_x()
    report = vb.variation_budget(basin, sources, k_design=args.k_design)
    report["mirrored_x"] = bool(args.mirror_x)
    from grasp_nodes.experiments.presets import hand_mass_range, skill_default_hand

    hand = results["sweep"].get("hand") or args.hand or skill_default_hand(args.skill)

    mass = hand_mass_range(hand)
    report["mass_dynamic_range"] = mass
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md = vb.budget_markdown(report, f"Variation budget: {args.skill} on {args.object}")
    if args.mirror_x:
        md += "\nThe x >= 0 sweep was mirrored to x < 0 (§2.4 symmetry assumption).\n"
    md += "\n" + mass_markdown(mass)
    write_atomic(out / "budget.json", json.dumps(report, indent=1, default=_json_default))
    write_atomic(out / "budget.md", md)
    print(f"{out / 'budget.md'}: {report['sigma_margin']:.2f} sigma fit, "
          f"P(success) {report['p_success']:.1%}")
    return 0


def _json_default(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    raise TypeError(f"not JSON-serialisable: {o!r}")


def mass_markdown(mass: dict) -> str:
    lines = [f"## Mass dynamic range (§5.2, eq. 5.1-5.3): hand {mass['hand']}", "",
             f"Fingertip stiffness k = {mass['k_tip_n_per_m']:.1f} N/m ({mass['k_source']}).",
             "", "| case | Δx_max | Δx_min | μ | m_max (eq. 5.1) | m_min (eq. 5.2) | "
             "m_max/m_min (eq. 5.3) |", "|---|---|---|---|---|---|---|"]
    for name in ("worst", "nominal", "best"):
        c = mass["cases"][name]
        lines.append(f"| {name} | {c['dx_max_m'] * 1e3:.0f} mm | {c['dx_min_m'] * 1e3:.0f} mm | "
                     f"{c['mu']:.2f} | {c['m_max_kg'] * 1e3:.0f} g | {c['m_min_kg'] * 1e3:.0f} g "
                     f"| {c['ratio']:.2f} |")
    lines += ["", "Thesis: the range is \"roughly an order of magnitude\" (§5.2)."]
    return "\n".join(lines) + "\n"


def add_experiment_subcommands(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="basin of attraction: a skill over a grid of offsets")
    p.add_argument("skill")
    p.add_argument("--object", required=True, help="object spec (catalog name or shape:...)")
    p.add_argument("--hand", default=None, help="sdm | ihy | ihy_stiff (default: the skill's)")
    _add_grid_args(p, required=True)
    add_exec_args(p)
    p.add_argument("--out", required=True, help="output directory (resumed if it exists)")
    p.set_defaults(func=cmd_sweep)

    r = subparsers.add_parser("reproduce", help="re-run a thesis experiment (see --help)")
    r.add_argument("name", help="ch2-cylinder | ch2-block | ch5-bottle | ch5-tape | "
                                "ch5-forces | ch6-wrench | ch3-calibration (Tables 3.1/3.2 "
                                "into OUT/tables.json, seconds) | all (every preset and the "
                                "tables into OUT/<name>, then OUT/REPORT.md)")
    r.add_argument("--out", required=True, help="output directory (resumed if it exists)")
    r.add_argument("--quick", action="store_true", help="coarse grid (minutes, not hours)")
    r.add_argument("--report-only", action="store_true",
                   help="with 'all': rewrite OUT/REPORT.md and OUT/index.html from the "
                   "results already in OUT")
    add_exec_args(r)
    r.set_defaults(func=cmd_reproduce)

    b = subparsers.add_parser("budget", help="variation budget of a skill's basin (§6.2)")
    b.add_argument("skill")
    b.add_argument("--object", required=True)
    b.add_argument("--hand", default=None)
    b.add_argument("--results", default=None, help="an existing sweep DIR (else run --x ...)")
    _add_grid_args(b, required=False)
    add_exec_args(b)
    b.add_argument("--centroid-sigma", type=float, default=None, help="perception centroid, mm")
    b.add_argument("--axis-sigma", type=float, default=None, help="perception major axis, deg")
    b.add_argument("--arm-sigma", type=float, default=None, help="arm positioning, mm")
    b.add_argument("--object-sigma", type=float, default=None, help="object size, mm")
    b.add_argument("--k-design", type=float, default=2.0, help="design sigma level (default 2)")
    b.add_argument("--mirror-x", action="store_true",
                   help="the sweep covered x >= 0 only: mirror it (§2.4 symmetry assumption)")
    b.add_argument("--out", required=True)
    b.set_defaults(func=cmd_budget)


if __name__ == "__main__":  # pragma: no cover
    from grasp_nodes.cli.main import main

    sys.exit(main())
