"""Benchmark: the lockstep simulation's tick rate with a Foxglove viewer connected (#15).

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}.

The default graph (config/graph.yaml: sim_bridge lockstep with the i-HY over the allen wrench,
contact_detector, space_sweeper, skill_executor; idle and unpaced - the executor's
idle_real_time_factor 0, so the simulator ticks as fast as the graph answers, as every idle
default graph did before session 12's 10 Hz idle pacing) plus the viz_bridge node, all
launched once. /sim/tick is counted by a
subscriber in this process over WINDOW_S windows, ROUNDS times in turn: no viewer; a viewer
(the `websockets` client of test/viz/foxglove_ws.py, its own process at normal priority, like
a Foxglove app beside the graph) subscribed to every channel (every ROS topic and every
per-sample plot topic); a slow viewer (the same, sleeping SLOW_S after every message, so it
reads far less than is sent and the server's per-viewer queue overflows). Interleaved and
medians, because the load of a shared machine drifts by more than the effect. Baseline = the
no-viewer median; target ratio >= 0.95. Also reported: viz_bridge's CPU per window.
Runs (2026-12-23, load 5-6 on 2 cores shared with other work): 3 rounds: viewer 0.94, slow
viewer 1.02; 6 rounds: 0.92 and 0.99; 4 rounds: 0.92 and 0.97 (viz_bridge 0.07 -> 0.10 core,
the viewer process 0.09 core); single windows spread +-15 %. So a viewer costs the saturated
machine ~0.12 core of CPU, and that (not backpressure: the slow viewer, which the server drops
for, costs nothing measurable) is the ~8 % of ticks.
"""

from __future__ import annotations

import dataclasses
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

WINDOW_S = 10.0
ROUNDS = int(os.environ.get("BENCH_VIZ_ROUNDS", "3"))  # interleaved window triples
SLOW_S = 0.005  # s per message: ~200 messages/s, far below what the graph sends
READY_TIMEOUT_S = 240.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _TickCounter:
    def __init__(self, domain_id: int) -> None:
        import rclpy
        from grasp_interfaces.msg import SimTick
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("bench_viz_ticks", context=self.context)
        self.count = 0
        self.node.create_subscription(
            SimTick, "/sim/tick", self._on_tick,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_tick(self, _msg) -> None:
        self.count += 1

    def rate(self, seconds: float) -> float:
        start, t0 = self.count, time.monotonic()
        while time.monotonic() - t0 < seconds:
            self.executor.spin_once(timeout_sec=0.05)
        return (self.count - start) / (time.monotonic() - t0)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def _viewer(url: str, seconds: float, slow_s: float) -> subprocess.Popen:
    """The viewer as its own process (normal priority), like a Foxglove app beside the graph."""
    code = ("import sys, json; sys.path.insert(0, sys.argv[1]); "
            "from viz.foxglove_ws import watch; "
            "w = watch(sys.argv[2], float(sys.argv[3]), '.*', slow_s=float(sys.argv[4])); "
            "print(json.dumps({'channels': len(w.channels), 'messages': sum(w.counts.values())}))")
    return subprocess.Popen([sys.executable, "-c", code, str(ROOT / "test"), url, str(seconds),
                             str(slow_s)], stdout=subprocess.PIPE, text=True)


def _window(counter: _TickCounter, url: str | None, slow_s: float, viz_pid: int) -> dict:
    proc = _viewer(url, WINDOW_S + 3.0, slow_s) if url else None
    if proc is not None:
        time.sleep(2.0)  # connected and subscribed before the window opens
    cpu0 = _cpu(viz_pid)
    view0 = _cpu(proc.pid) if proc is not None else 0.0
    rate = counter.rate(WINDOW_S)
    out = {"rate": rate, "viz_cpu": (_cpu(viz_pid) - cpu0) / WINDOW_S,
           "viewer_cpu": (_cpu(proc.pid) - view0) / WINDOW_S if proc is not None else 0.0}
    if proc is not None:
        text, _ = proc.communicate(timeout=60)
        out.update(json.loads(text.strip().splitlines()[-1]))
    return out


def _cpu(pid: int) -> float:
    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


def run() -> dict:
    from grasp_nodes.launch import NodeSpec, launch, load_graph

    port = _free_port()
    graph = load_graph(ROOT / "config" / "graph.yaml")
    # saturated, as measured before: an idle executor paced at 10 Hz would cap the tick rate
    nodes = tuple(dataclasses.replace(n, parameters={**n.parameters,
                                                     "idle_real_time_factor": 0.0})
                  if n.name == "skill_executor" else n for n in graph.nodes)
    graph = dataclasses.replace(graph, nodes=nodes)
    viz = NodeSpec("viz_bridge", "grasp_nodes.nodes.viz_bridge_node:main",
                   parameters={"port": port})
    graph = dataclasses.replace(graph, nodes=(*graph.nodes, viz))
    url = f"ws://127.0.0.1:{port}"
    with launch(graph) as running:
        running.wait_ready(READY_TIMEOUT_S)
        viz_pid = running.pids()["viz_bridge"]
        counter = _TickCounter(running.domain_id)
        windows: dict[str, list[dict]] = {"none": [], "viewer": [], "slow": []}
        try:
            counter.rate(3.0)  # warm-up: discovery, first ticks
            for _ in range(ROUNDS):  # interleaved: load drifts on a shared machine
                windows["none"].append(_window(counter, None, 0.0, viz_pid))
                windows["viewer"].append(_window(counter, url, 0.0, viz_pid))
                windows["slow"].append(_window(counter, url, SLOW_S, viz_pid))
        finally:
            counter.close()

    def med(kind: str, key: str) -> float:
        return statistics.median(w[key] for w in windows[kind])

    base = med("none", "rate")
    note = (f"lockstep ticks/s of the idle default graph + viz_bridge, median of {ROUNDS} "
            f"interleaved {WINDOW_S:.0f} s windows; baseline: no viewer (viz_bridge CPU "
            f"{med('none', 'viz_cpu'):.2f} core)")
    out = {}
    for kind, name, what in (("viewer", "viz_tick_rate_with_viewer", "viewer subscribed to "
                              "every channel"),
                             ("slow", "viz_tick_rate_with_slow_viewer", "slow viewer "
                              f"({SLOW_S * 1e3:.0f} ms per message)")):
        rate = med(kind, "rate")
        out[name] = {
            "value": rate, "unit": "ticks/s", "baseline": base, "ratio": rate / base,
            "note": f"{note}; {what}: {med(kind, 'channels'):.0f} channels, "
                    f"{med(kind, 'messages'):.0f} messages received per window, viz_bridge "
                    f"CPU {med(kind, 'viz_cpu'):.2f} core, the viewer's own "
                    f"{med(kind, 'viewer_cpu'):.2f} core; rates "
                    f"{[round(w['rate'], 1) for w in windows[kind]]} vs "
                    f"{[round(w['rate'], 1) for w in windows['none']]}; target ratio >= 0.95"}
    return out


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
