"""Command lines of the recorder and player nodes (shared by `grasp bag record|play`).

The node modules own their options (`recorder_node.add_record_arguments`,
`player_node.add_play_arguments`); the `grasp bag` CLI (tools layer) registers the same
functions, so the options are defined once and the nodes need nothing from the CLI.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from grasp_nodes.core.errors import GraspNodesError


def key_value(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    k, v = text.split("=", 1)
    return k.strip(), v


def remap(text: str) -> tuple[str, str]:
    if ":=" not in text:
        raise argparse.ArgumentTypeError(f"expected OLD:=NEW, got {text!r}")
    old, new = text.split(":=", 1)
    if not old.startswith("/") or not new.startswith("/"):
        raise argparse.ArgumentTypeError(f"remap topics must be absolute: {text!r}")
    return old, new


def size(text: str) -> int:
    mult = {"k": 1024, "m": 1024**2, "g": 1024**3}
    t = text.strip().lower().rstrip("b")
    try:
        return int(float(t[:-1]) * mult[t[-1]]) if t and t[-1] in mult else int(t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"bad size {text!r} (e.g. 100M)") from None


def add_selection_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--topics", nargs="+", default=[], metavar="TOPIC", help="exact topic names")
    p.add_argument("-e", "--regex", default="", help="record/play topics matching this regex")
    p.add_argument("-x", "--exclude-regex", default="", help="leave out topics matching this")


def split_argv(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(own args, args for rclpy.init) from argv = [prog, ...]. Not rclpy's remove_ros_args:
    rcl strips legacy `a:=b` words outside --ros-args, which would eat --remap OLD:=NEW."""
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[1:i], [argv[0], *argv[i:]]
    return argv[1:], argv[:1]


def bag_node_main(prog: str, description: str,
                  add_arguments: Callable[[argparse.ArgumentParser], None],
                  run: Callable[[argparse.Namespace], int],
                  argv: Sequence[str] | None = None) -> int:
    """Console entry of the recorder/player nodes: their options, then --ros-args."""
    own, full = split_argv(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog=prog, description=description)
    add_arguments(parser)
    args = parser.parse_args(own)
    args.ros_args = full
    try:
        return run(args)
    except GraspNodesError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
