"""`grasp bag record|play|info|repair|reprocess`: rosbag2 MCAP bags without the ros2 CLI.

Options follow `ros2 bag record` / `ros2 bag play` where they exist. Errors are typed
(grasp_nodes.bag.errors) and end as one line on stderr with a non-zero exit (grasp's main).
"""

from __future__ import annotations

# Handlers import their machinery inside the function on purpose (start-up time: every
# `grasp` command registers all subcommands, and must not load rclpy, pybullet or numba
# for the ones it does not run).
import argparse
import json
import sys

from grasp_nodes.nodes.bag_node_args import add_play_arguments, add_record_arguments


def add_bag_subcommands(subparsers) -> None:
    """Register `bag record|play|info|repair` on the `grasp` CLI's subparsers."""
    bag = subparsers.add_parser("bag", help="record, play, inspect and repair MCAP bags")
    sub = bag.add_subparsers(dest="bag_command", metavar="BAG_COMMAND")
    bag.set_defaults(func=lambda a: (bag.print_help(), 2)[1])

    rec = sub.add_parser("record", help="record topics to a rosbag2 MCAP bag")
    add_record_arguments(rec)
    rec.set_defaults(func=run_record)

    play = sub.add_parser("play", help="play a bag into the graph")
    add_play_arguments(play)
    play.set_defaults(func=run_play)

    info = sub.add_parser("info", help="topics, types, counts, duration, metadata")
    info.add_argument("bag")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.add_argument("--allow-damaged", action="store_true",
                      help="report a truncated/corrupt bag instead of failing")
    info.set_defaults(func=run_info)

    rep = sub.add_parser("repair", help="rebuild MCAP summaries and metadata.yaml")
    rep.add_argument("bag")
    rep.add_argument("--no-backup", action="store_true", help="do not keep *.mcap.orig")
    rep.set_defaults(func=run_repair)

    rp = sub.add_parser("reprocess", help="run the contact detector and the mapper over a bag "
                        "offline (no simulator, no ROS graph) into a new bag")
    rp.add_argument("bag")
    rp.add_argument("--out", required=True, help="new bag directory")
    rp.add_argument("--hand", default="", help="hand name (default: the bag's run metadata)")
    rp.add_argument("--namespace", default="",
                    help="the recorded graph's namespace:= (its topics /NS/...; default none)")
    rp.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    rp.add_argument("--json", action="store_true", help="machine-readable summary")
    rp.set_defaults(func=run_reprocess)


def run_record(args) -> int:
    from grasp_nodes.nodes.recorder_node import run_record as record  # rclpy: start-up time

    return record(args)


def run_play(args) -> int:
    from grasp_nodes.nodes.player_node import run_play as play  # rclpy: start-up time

    return play(args)


def run_info(args) -> int:
    from grasp_nodes.bag.info import bag_info, format_info

    info = bag_info(args.bag, strict=not args.allow_damaged)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 0


def run_repair(args) -> int:
    from grasp_nodes.bag.repair import repair

    result = repair(args.bag, backup=not args.no_backup)
    for line in result["issues"]:
        print(f"found: {line}")
    print(f"repaired {args.bag}: {result['messages']} messages in {len(result['files'])} "
          f"file(s), {result['lost_chunks']} unreadable chunk(s) dropped")
    return 0


def run_reprocess(args) -> int:
    from grasp_nodes.bag.recorder import WriterOptions
    from grasp_nodes.experiments.reprocess import reprocess_bag

    result = reprocess_bag(args.bag, args.out, args.hand or None,
                           WriterOptions(compression=args.compression), args.namespace)
    if args.json:
        print(json.dumps(result))
    else:
        counts = ", ".join(f"{t}: {n}" for t, n in result["written"].items()) or "nothing"
        print(f"reprocessed {args.bag} (hand {result['hand']}, {result['inputs']} input "
              f"messages) -> {args.out}: {counts}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Standalone `grasp-bag` entry (the lead wires add_bag_subcommands into `grasp`)."""
    from grasp_nodes.core.errors import GraspNodesError

    parser = argparse.ArgumentParser(prog="grasp")
    add_bag_subcommands(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (GraspNodesError, FileNotFoundError, PermissionError) as exc:
        print(f"grasp bag: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
