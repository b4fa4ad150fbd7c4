"""What an idle default graph costs: CPU seconds per process over a wall window, and its tick
rate (issue #12 part 6: the suite is CPU-bound and many graph tests sit idle between checks).

Launches config/graph.yaml (every node its own process), waits until it is ready and a few
seconds more (discovery, the first ticks), then counts, over `--seconds` of wall time, each
node's CPU (user + system, psutil) and the ticks the simulator stepped (the newest /sim/tick a
probe node received, before and after). `--set node.param=value` overrides a node's parameter (e.g.
`--set skill_executor.idle_real_time_factor=0` for the unbounded lockstep idle).

    .venv/bin/python bench/idle_graph_cost.py [--seconds 20] [--set NODE.PARAM=VALUE ...]
        [--viz]

Prints one JSON line. Not part of `make bench` (run it alone; note `uptime` beside it).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import socket
import sys
import time
from pathlib import Path

import psutil
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
READY_TIMEOUT_S = 120.0
WARM_UP_S = 3.0


class _TickProbe:
    """The latest /sim/tick's number and sim time, in a context of its own (tick numbers, not
    message counts: a probe that falls behind loses messages, not ticks)."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from grasp_interfaces.msg import SimTick
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("idle_cost_probe", context=self.context)
        self.tick = 0
        self.sim_t = 0.0
        self.heard = False  # a /sim/tick arrived (the subscription has matched)
        self.node.create_subscription(
            SimTick, "/sim/tick", self._on_tick,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_tick(self, msg) -> None:
        self.heard = True
        self.tick = max(self.tick, int(msg.tick))  # one epoch: the graph's first scene
        self.sim_t = max(self.sim_t, float(msg.sim_time_s))

    def spin(self, seconds: float) -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def _cpu(pid: int) -> float:
    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


def _with_overrides(graph, sets: list[str]):
    """The graph with `node.param=value` overrides (value parsed as YAML) in its nodes."""
    per_node: dict[str, dict] = {}
    for item in sets:
        key, _, value = item.partition("=")
        node, _, param = key.partition(".")
        if not param or not value:
            raise SystemExit(f"--set wants NODE.PARAM=VALUE, got {item!r}")
        per_node.setdefault(node, {})[param] = yaml.safe_load(value)
    nodes = []
    for spec in graph.nodes:
        extra = per_node.pop(spec.name, None)
        nodes.append(dataclasses.replace(spec, parameters={**spec.parameters, **extra})
                     if extra else spec)
    if per_node:
        raise SystemExit(f"no such node(s) in the graph: {sorted(per_node)}")
    return dataclasses.replace(graph, nodes=tuple(nodes))


def measure(seconds: float, sets: list[str], viz: bool) -> dict:
    from grasp_nodes.launch import NodeSpec, launch, load_graph

    graph = load_graph(ROOT / "config" / "graph.yaml")
    if viz:
        with socket.socket() as sock:  # a free port for the Foxglove server
            sock.bind(("127.0.0.1", 0))
            port = sock.getsockname()[1]
        viz_node = NodeSpec("viz_bridge", "grasp_nodes.nodes.viz_bridge_node:main",
                            parameters={"port": port})
        graph = dataclasses.replace(graph, nodes=(*graph.nodes, viz_node))
    graph = _with_overrides(graph, sets)
    with launch(graph) as running:
        running.wait_ready(READY_TIMEOUT_S)
        probe = _TickProbe(running.domain_id)
        try:
            deadline = time.monotonic() + READY_TIMEOUT_S
            while not probe.heard:  # else the window's first reading is 0, not the graph's tick
                if time.monotonic() > deadline:
                    raise SystemExit("no /sim/tick reached the probe")
                probe.spin(0.1)
            probe.spin(WARM_UP_S)
            pids = running.pids()
            cpu0 = {name: _cpu(pid) for name, pid in pids.items()}
            n0, t0, w0 = probe.tick, probe.sim_t, time.monotonic()
            probe.spin(seconds)
            wall = time.monotonic() - w0
            cpu = {name: round(_cpu(pid) - cpu0[name], 2) for name, pid in pids.items()}
            ticks, sim_s = probe.tick - n0, probe.sim_t - t0
        finally:
            probe.close()
    return {"window_s": round(wall, 2), "cpu_s": cpu, "cpu_s_total": round(sum(cpu.values()), 2),
            "ticks_per_s": round(ticks / wall, 1), "sim_s_per_wall_s": round(sim_s / wall, 3),
            "load": [round(x, 2) for x in psutil.getloadavg()], "set": sets}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE")
    ap.add_argument("--viz", action="store_true", help="add viz_bridge (no viewer)")
    args = ap.parse_args()
    print(json.dumps(measure(args.seconds, args.set, args.viz)))


if __name__ == "__main__":
    main()
