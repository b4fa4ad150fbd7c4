"""`grasp launch` and `grasp nodes`."""

from __future__ import annotations

# Handlers import their machinery inside the function on purpose (start-up time: every
# `grasp` command registers all subcommands, and must not load rclpy, pybullet or numba
# for the ones it does not run).
import argparse
import time


def add_graph_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("launch", help="start a node graph and serve until Ctrl-C",
                       description="Start the nodes of GRAPH (default: config/graph.yaml, the "
                       "default simulated graph) as processes, wait until every node is up, "
                       "serve until Ctrl-C; exit non-zero if a required node dies. "
                       "NAME:=VALUE sets a launch argument the graph declares (the default "
                       "graph: hand, object, mount, pacing, use_sim_time, namespace), or "
                       "record:=DIR, viz:=true, as `ros2 launch grasp_nodes "
                       "grasp_graph.launch.py` takes them. Example: grasp launch hand:=sdm "
                       "object:=pvc_tube; two hands on one domain: namespace:=left and "
                       "namespace:=right (docs/design.md \"Names\")")
    p.add_argument("items", nargs="*", metavar="[GRAPH] [NAME:=VALUE ...]",
                   help="graph YAML (see config/graph.yaml) and launch arguments")
    p.add_argument("--composed", action="store_true",
                   help="all nodes in one process on one executor")
    p.add_argument("--ready-timeout", type=float, default=60.0, metavar="S")
    p.add_argument("--record", metavar="DIR", default=None,
                   help="also record every topic to an MCAP rosbag2 directory DIR")
    p.add_argument("--viz", nargs="?", const=8765, type=int, default=None, metavar="PORT",
                   help="also run viz_bridge: Foxglove on ws://127.0.0.1:PORT (8765); "
                   "the launch_ros file's viz:=true")
    p.set_defaults(func=_launch)

    d = sub.add_parser("demo", help="the main job: the simulated graph grasps an object",
                       description="Launch the default graph, run a skill through its service "
                       "(empty request: perception), judge it (3 s shake), print the result.")
    d.add_argument("--skill", default="surface_grasp")
    d.add_argument("--graph", default=None, help="graph YAML (default config/graph.yaml)")
    d.add_argument("--record", metavar="DIR", default=None,
                   help="record every topic to this new MCAP rosbag2 directory")
    d.add_argument("--timeout", type=float, default=600.0, metavar="S")
    d.set_defaults(func=_demo)

    n = sub.add_parser("nodes", help="list this package's node executables (or live nodes)")
    n.add_argument("--running", action="store_true",
                   help="list the nodes visible in the ROS graph (this machine, $ROS_DOMAIN_ID)")
    n.set_defaults(func=_nodes)


def launch_request(items: list[str], record: str | None = None, viz_port: int | None = None):
    """(graph, record dir or None, viz port or None) from `grasp launch`'s positional items
    (one graph file at most, NAME:=VALUE launch arguments) and its --record/--viz options.
    Unknown arguments, bad values and a thing given twice are ConfigErrors (exit 2)."""
    import dataclasses

    from grasp_nodes.core.errors import ConfigError
    from grasp_nodes.dds import PROJECT_ROOT
    from grasp_nodes.launch.arguments import (
        LAUNCHER_ARGUMENTS,
        parse_cli_arguments,
        resolve_values,
    )
    from grasp_nodes.launch.graph import load_graph

    paths = [item for item in items if ":=" not in item]
    if len(paths) > 1:
        raise ConfigError(f"one graph file at most, got {', '.join(paths)}")
    given = parse_cli_arguments(item for item in items if ":=" in item)
    mine = {a.name for a in LAUNCHER_ARGUMENTS}
    own = resolve_values(LAUNCHER_ARGUMENTS, {k: v for k, v in given.items() if k in mine})
    graph = load_graph(paths[0] if paths else PROJECT_ROOT / "config" / "graph.yaml",
                       arguments={k: v for k, v in given.items() if k not in mine})
    _check_object_specs(graph)
    if record and "record" in given:
        raise ConfigError("give the bag directory once: --record DIR or record:=DIR")
    record = record or own["record"] or None
    if viz_port is not None and "viz" in given:
        raise ConfigError("give viz once: --viz[=PORT] or viz:=true")
    if viz_port is None and own["viz"] == "true":
        viz_port = 8765
    if viz_port is not None:
        from grasp_nodes.cli.viz_cli import viz_node_specs

        values = graph.argument_values
        viz = viz_node_specs(port=viz_port, namespace=values.get("namespace", ""),
                             hand=values.get("hand", "ihy"),
                             use_sim_time=values.get("use_sim_time") == "true")
        graph = dataclasses.replace(graph, nodes=(*graph.nodes, *viz))
    return graph, record, viz_port


def _check_object_specs(graph) -> None:
    """The simulator's object spec refused here (SpecError: one line, exit 2), not by a
    sim_bridge process dying at start (exit 1) after the other nodes came up."""
    for node in graph.nodes:
        spec = node.parameters.get("object") if node.entry == "sim_bridge.node:main" else None
        if isinstance(spec, str) and spec.strip().lower() != "none":
            from sim_bridge.object_spec import parse_object_spec

            parse_object_spec(spec)


def _launch(args: argparse.Namespace) -> int:
    from grasp_nodes.launch import run

    graph, record, _ = launch_request(args.items, args.record, args.viz)
    on_ready = None
    if record:
        from grasp_nodes.launch.recording import recorder_on_ready

        on_ready = recorder_on_ready(record, {"command": "grasp launch"},
                                     graph.argument_values.get("namespace", ""))
    return run(graph, composed=args.composed, ready_timeout=args.ready_timeout,
               on_ready=on_ready)


def _demo(args: argparse.Namespace) -> int:
    from grasp_nodes.experiments.demo import run_demo

    out = run_demo(args.skill, args.graph, args.record, args.timeout)
    return 0 if out["result"]["success"] and out["judgement"].get("success") else 1


def _nodes(args: argparse.Namespace) -> int:
    if not args.running:
        from grasp_nodes.node_catalog import NODE_EXECUTABLES

        for name, (entry, summary) in NODE_EXECUTABLES.items():
            print(f"{name:18s} {entry:52s} {summary}")
        return 0
    import rclpy

    from grasp_nodes.dds import localhost_dds_env

    localhost_dds_env()
    rclpy.init()
    try:
        node = rclpy.create_node("grasp_cli_nodes")
        time.sleep(1.5)  # let discovery complete
        for name, ns in sorted(node.get_node_names_and_namespaces()):
            if name != "grasp_cli_nodes":
                print(f"{ns.rstrip('/')}/{name}")
        node.destroy_node()
    finally:
        rclpy.shutdown()
    return 0
