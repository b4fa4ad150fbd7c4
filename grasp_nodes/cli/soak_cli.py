"""`grasp soak --minutes M [--realtime] --out DIR`: the graph under scene changes for a while."""

from __future__ import annotations

# Handlers import their machinery inside the function on purpose (start-up time: every
# `grasp` command registers all subcommands, and must not load rclpy, pybullet or numba
# for the ones it does not run).
import argparse
import math

from grasp_nodes.core.errors import GraspNodesError


def add_soak_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "soak", help="repeated scene load/reset + perception skills on one graph",
        description="Launch the default graph and, for M minutes, alternate /sim/load_scene and "
        "/sim/reset with empty skill requests (perception) and the judge's shake, recording "
        "every topic. Reports answered and success rates, wall time per round, node RSS "
        "growth and lost messages (grasp_nodes/experiments/soak.py).")
    p.add_argument("--minutes", type=float, required=True, metavar="M")
    p.add_argument("--realtime", action="store_true",
                   help="real-time pacing of the simulator (default: lockstep)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="new directory for soak.json and the bag")
    p.add_argument("--graph", default=None, help="graph YAML (default config/graph.yaml)")
    p.set_defaults(func=_soak)


def _soak(args: argparse.Namespace) -> int:
    from grasp_nodes.experiments.soak import run_soak

    if not (math.isfinite(args.minutes) and args.minutes > 0):
        raise GraspNodesError(f"--minutes must be a positive number, got {args.minutes}")
    summary = run_soak(args.minutes, args.out, realtime=args.realtime, graph=args.graph)
    return 0 if summary["answered_rate"] == 1.0 else 1
