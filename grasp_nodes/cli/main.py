"""`grasp`: the one entry point users learn.

Subcommands register themselves through `_SUBCOMMANDS` (module path + registration function),
imported lazily so `grasp --help` stays fast and one broken tool doesn't break the others.
User mistakes end as one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from grasp_nodes import __version__
from grasp_nodes.core.errors import GraspNodesError

# (module, function): function(subparsers) adds one or more subcommands; each sets `func`.
_SUBCOMMANDS: list[tuple[str, str]] = [
    ("grasp_nodes.cli.graph_cli", "add_graph_subcommands"),
    ("grasp_nodes.cli.bag_cli", "add_bag_subcommands"),
    ("grasp_nodes.cli.trial_cli", "add_trial_subcommands"),
    ("grasp_nodes.cli.map_cli", "add_map_subcommands"),
    ("grasp_nodes.cli.experiment_cli", "add_experiment_subcommands"),
    ("grasp_nodes.cli.generality_cli", "add_generality_subcommands"),
    ("grasp_nodes.cli.calibrate_cli", "add_calibrate_subcommands"),
    ("grasp_nodes.cli.soak_cli", "add_soak_subcommands"),
    ("grasp_nodes.cli.bench_cli", "add_bench_subcommands"),
    ("grasp_nodes.cli.urdf_cli", "add_urdf_subcommands"),
    ("grasp_nodes.cli.viz_cli", "add_viz_subcommands"),
]


class UserError(GraspNodesError):
    """A mistake in how the command was called."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="grasp",
        description="grasp_nodes: robust grasping with simple hands (simulation, skills, "
        "bags, sweeps).",
    )
    parser.add_argument("--version", action="version", version=f"grasp_nodes {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name, function_name in _SUBCOMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:  # tool not part of this build yet
                continue
            raise
        getattr(module, function_name)(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "pass_through", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    if getattr(args, "pass_through", False):
        args.rest = [*getattr(args, "rest", []), *extra]
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("grasp: interrupted", file=sys.stderr)
        return 130
    except (GraspNodesError, FileNotFoundError, PermissionError) as exc:
        print(f"grasp {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
