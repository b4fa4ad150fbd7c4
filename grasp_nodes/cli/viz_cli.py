"""`grasp viz`: the graph (or a bag) in Foxglove, over a WebSocket server on 127.0.0.1:8765.

Live: runs the viz_bridge node (grasp_nodes/nodes/viz_bridge_node.py) on $ROS_DOMAIN_ID (or
--domain-id: the id `grasp launch` printed) until Ctrl-C. `--bag DIR`: serves a recorded bag
instead (grasp_nodes/viz/bag_view.py), with Foxglove's playback bar (play, pause, speed, seek).
In Foxglove: Open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765; then import the
layout config/foxglove_layout.json.
"""

from __future__ import annotations

# Handlers import their machinery inside the function on purpose (start-up time: `grasp`
# registers every subcommand and must not load rclpy, foxglove-sdk or the launcher for the
# ones it does not run).
import argparse
import os
import signal


def add_viz_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("viz", help="Foxglove WebSocket server for the live graph or a bag",
                       description="Serve the running graph's topics (or a bag's, --bag) to "
                       "Foxglove on ws://HOST:PORT (127.0.0.1:8765); batches also as "
                       "per-sample plot topics /viz/<topic>/...; Ctrl-C stops.")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (loopback only unless --allow-non-loopback)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (0 = any free)")
    p.add_argument("--allow-non-loopback", action="store_true",
                   help="allow binding an address other interfaces reach (think first)")
    p.add_argument("--domain-id", type=int, default=None, metavar="ID",
                   help="ROS_DOMAIN_ID of the graph (default: $ROS_DOMAIN_ID)")
    p.add_argument("--bag", metavar="DIR", default=None,
                   help="serve this MCAP rosbag2 (directory or .mcap) instead of the graph")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="bag: playback rate")
    p.add_argument("-l", "--loop", action="store_true", help="bag: start over at the end")
    p.add_argument("--start-paused", action="store_true", help="bag: wait for play")
    p.set_defaults(func=_viz)


def viz_node_spec(host: str = "127.0.0.1", port: int = 8765, namespace: str = "",
                  use_sim_time: bool = False):
    """The viz_bridge node as `grasp launch --viz` adds it to a graph, in the graph's
    `namespace`, on the graph's clock (`use_sim_time`; not required: a viewer server that
    cannot start or dies never stops the graph)."""
    from grasp_nodes.launch import NodeSpec
    from grasp_nodes.viz.server import ServerOptions

    ServerOptions(host=host, port=port)  # refuse a bad address before anything starts
    return NodeSpec("viz_bridge", "grasp_nodes.nodes.viz_bridge_node:main",
                    namespace=namespace, parameters={"host": host, "port": port,
                                                     "use_sim_time": use_sim_time},
                    required=False)


def viz_node_specs(host: str = "127.0.0.1", port: int = 8765, namespace: str = "",
                   hand: str = "ihy", use_sim_time: bool = False) -> tuple:
    """What `viz:=true` adds to a graph (both launchers): viz_bridge and contact_markers (the
    contacts and taxel loads as MarkerArrays on the URDF links, for the 3D view), in the
    graph's namespace with its frame prefix and on its clock (`use_sim_time`, as every graph
    node); neither is required."""
    from grasp_nodes.core.config_files import CONFIG_DIR
    from grasp_nodes.launch import NodeSpec

    markers = NodeSpec("contact_markers", "grasp_nodes.nodes.contact_markers_node:main",
                       namespace=namespace, param_files=(CONFIG_DIR / "contact_markers.yaml",),
                       parameters={"hand": hand, "frame_prefix": namespace,
                                   "use_sim_time": use_sim_time}, required=False)
    return viz_node_spec(host, port, namespace, use_sim_time), markers


def _viz(args: argparse.Namespace) -> int:
    from grasp_nodes.core.errors import ConfigError
    from grasp_nodes.viz.server import ServerOptions

    server = ServerOptions(host=args.host, port=args.port,
                           allow_non_loopback=args.allow_non_loopback)  # refuses bad ones
    if args.bag:
        return _viz_bag(args, server)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ConfigError(f"--domain-id must be 0..232, got {args.domain_id}")
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    from grasp_nodes.nodes import viz_bridge_node

    ros = ["--ros-args", "-p", f"host:={server.host}", "-p", f"port:={server.port}",
           "-p", f"allow_non_loopback:={str(server.allow_non_loopback).lower()}"]
    return viz_bridge_node.main(["viz_bridge", *ros])


def _viz_bag(args: argparse.Namespace, server) -> int:
    from grasp_nodes.bag.player import PlayOptions
    from grasp_nodes.viz.bag_view import BagView

    view = BagView(args.bag, server, PlayOptions(rate=args.rate, loop=args.loop,
                                                 start_paused=args.start_paused))
    signal.signal(signal.SIGTERM, lambda *_: view.stop())
    print(f"serving {args.bag} on {view.server.url} ({len(view.server.topics())} topics); "
          "Ctrl-C stops", flush=True)
    try:
        view.run()
    except KeyboardInterrupt:
        pass
    finally:
        view.close()
    return 0
