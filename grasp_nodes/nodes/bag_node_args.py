"""Command lines of the recorder and player nodes (shared by `grasp bag record|play`).

The options are defined once, here, for both the node executables (`recorder_node.main`,
`player_node.main`) and `grasp bag record|play` (tools layer), so the nodes need nothing from
the CLI. No rclpy here: every `grasp` command registers these options at start-up.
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


def add_record_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("topics_pos", nargs="*", metavar="TOPIC", help="topics (default: all)")
    add_selection_arguments(p)
    p.add_argument("-a", "--all", action="store_true", help="all topics (the default)")
    p.add_argument("--include-hidden-topics", action="store_true")
    p.add_argument("-o", "--output", default="", help="bag directory (default rosbag2_<date>)")
    p.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd",
                   help="MCAP chunk compression")
    p.add_argument("-b", "--max-bag-size", type=size, default=0, help="split at this size")
    p.add_argument("-d", "--max-bag-duration", type=float, default=0.0,
                   help="split after this many seconds")
    p.add_argument("--chunk-size", type=size, default=512 * 1024)
    p.add_argument("--flush-period", type=float, default=0.5,
                   help="s between chunk flushes (crash safety)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds")
    p.add_argument("--meta", type=key_value, action="append", default=[], metavar="KEY=VALUE",
                   help="run metadata (skill=, object=, offsets=, seed=, params=JSON)")
    p.add_argument("--meta-file", default="", metavar="YAML",
                   help="YAML/JSON mapping added to the run metadata (values stored as JSON)")


def add_play_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="bag directory or .mcap file")
    add_selection_arguments(p)
    p.add_argument("-r", "--rate", type=float, default=1.0)
    p.add_argument("-l", "--loop", action="store_true")
    p.add_argument("-m", "--remap", type=remap, nargs="+", action="extend", default=[],
                   metavar="OLD:=NEW")
    p.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0, metavar="HZ",
                   help="publish /clock at HZ (default 40 when given without a value)")
    p.add_argument("--start-offset", type=float, default=0.0, help="s into the bag")
    p.add_argument("-p", "--start-paused", action="store_true")
    p.add_argument("-d", "--delay", type=float, default=0.0, help="s to wait before playing")
    p.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                   help="before playing, wait up to S s until every topic has a subscriber")
    p.add_argument("--no-validate", action="store_true",
                   help="publish without checking each message deserializes")
    p.add_argument("--allow-damaged", action="store_true",
                   help="play what is readable from a truncated/corrupt bag")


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
