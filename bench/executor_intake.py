"""Tick intake of the skill executor (or the contact detector) under real-time pacing, without
the simulator.

Replays the control ticks of a recorded bag (a `grasp soak` / `grasp demo` recording: every
sensor topic, /sim/tick and /contacts) into a freshly launched skill_executor at one tick per
control period of wall time, as a real-time simulator publishes them (sensors, the tick, the
detector's /contacts), and counts the ticks the executor answers on /control/command and how
late. Only ticks whose announced messages are all in the bag are replayed, so every replayed
tick is complete on the wire: an unanswered one was lost or left incomplete inside the
executor. The executor is idle (no skill), as between soak rounds: it answers every tick with
a hold command. `--node contact_detector` replays the sensors and ticks (no /contacts) into a
launched contact detector instead and counts its /contacts per tick.

    .venv/bin/python bench/executor_intake.py BAG [--seconds S] [--rate-factor F]
        [--node skill_executor|contact_detector] [--param NAME=VALUE] [--profile OUT.pstats]

`--profile` runs the executor process under cProfile (every thread) and writes its stats.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import struct
import sys
import time
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SENSOR_TOPICS = ("/hand/piezo", "/hand/taxels", "/hand/flexure", "/hand/joint_states",
                 "/hand/servo_states", "/arm/pose", "/arm/velocity", "/mount/wrench")
_STAMP = struct.Struct("<iI")


def load_ticks(bag: Path, limit: int) -> list[dict]:
    """The bag's complete ticks (all announced messages present, /contacts too), in order:
    [{"key": (epoch, tick), "period": s, "msgs": [(topic, type, bytes)], "tick": ...}]."""
    from rclpy.serialization import deserialize_message

    from grasp_nodes.bag.reader import BagReader
    from grasp_nodes.bag.typestore import message_class

    by_stamp: dict[tuple[str, int], tuple[str, bytes]] = {}
    ticks, contacts = [], {}
    tick_cls = contact_cls = None
    for m in BagReader(bag).messages():
        if m.topic == "/sim/tick":
            tick_cls = tick_cls or message_class(m.msgtype)
            ticks.append((deserialize_message(m.data, tick_cls), m.msgtype, bytes(m.data)))
        elif m.topic == "/contacts":
            contact_cls = contact_cls or message_class(m.msgtype)
            c = deserialize_message(m.data, contact_cls)
            contacts[(int(c.epoch), int(c.tick))] = (m.msgtype, bytes(m.data))
        elif m.topic in SENSOR_TOPICS and len(m.data) >= 12:
            sec, nsec = _STAMP.unpack_from(m.data, 4)
            by_stamp[(m.topic, sec * 1_000_000_000 + nsec)] = (m.msgtype, bytes(m.data))
    stamps = defaultdict(list)
    for topic, ns in by_stamp:
        stamps[topic].append(ns)
    for v in stamps.values():
        v.sort()
    out, seen = [], set()
    for tm, ttype, tdata in ticks:
        key = (int(tm.epoch), int(tm.tick))
        if key in seen or key not in contacts:
            continue
        seen.add(key)
        msgs = _tick_messages(tm, stamps, by_stamp)
        if msgs is None:
            continue
        msgs.append(("/sim/tick", ttype, tdata))
        msgs.append(("/contacts", *contacts[key]))
        out.append({"key": key, "period": float(tm.period_s), "msgs": msgs})
        if len(out) >= limit:
            break
    return out


def _tick_messages(tm, stamps, by_stamp):
    import bisect

    end = int(tm.epoch_start.sec) * 1_000_000_000 + round(tm.sim_time_s * 1e9)
    start = end - round(tm.period_s * 1e9)
    msgs = []
    for topic, n in zip(tm.topics, tm.message_counts, strict=False):
        got = stamps.get(topic, [])
        lo, hi = bisect.bisect_right(got, start + 1000), bisect.bisect_right(got, end + 1000)
        if hi - lo < n:
            return None
        msgs += [(topic, *by_stamp[(topic, ns)]) for ns in got[lo:hi][:n]]
    return msgs


@dataclasses.dataclass
class Result:
    ticks_sent: int
    ticks_answered: int
    answered_fraction: float
    latency_ms_median: float
    latency_ms_p95: float
    late_fraction: float  # answered after the next tick was published
    wall_s: float
    executor_cpu_s: float
    # time the node's threads were runnable but waited for a CPU (/proc/<pid>/task/*/schedstat):
    # large next to executor_cpu_s = the machine, not the node, sets the pace
    executor_runqueue_wait_s: float
    load_average: list


ANSWERS = {"skill_executor": "/control/command", "contact_detector": "/contacts"}


def replay(ticks: list[dict], domain_id: int, rate_factor: float, executor_pid: int,
           node_name: str = "skill_executor") -> Result:
    import psutil
    import rclpy
    from grasp_interfaces.msg import ContactState, ControlCommand
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from grasp_nodes.bag.typestore import message_class
    from grasp_nodes.nodes.runtime import make_executor

    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init(domain_id=domain_id)
    node = rclpy.create_node("intake_bench")
    pubs = {}
    for tick in ticks:
        for topic, mtype, _ in tick["msgs"]:
            if topic not in pubs:
                pubs[topic] = node.create_publisher(message_class(mtype), topic, qos)
    sent_at: dict[tuple[int, int], float] = {}
    answered: dict[tuple[int, int], float] = {}

    def on_cmd(msg) -> None:
        key = (int(msg.epoch), int(msg.tick))
        answered.setdefault(key, time.monotonic())

    answer = ANSWERS[node_name]
    node.create_subscription(ControlCommand if answer == "/control/command" else ContactState,
                             answer, on_cmd, qos)
    executor = make_executor([node])
    executor.add_node(node)
    proc = psutil.Process(executor_pid)
    try:
        _wait_matched(node, pubs, executor)
        cpu0 = sum(proc.cpu_times()[:2])
        wait0 = _runqueue_wait_s(executor_pid)
        t0 = time.monotonic()
        for i, tick in enumerate(ticks):
            due = t0 + i * tick["period"] / rate_factor
            while True:
                left = due - time.monotonic()
                if left <= 0:
                    break
                executor.spin_once(timeout_sec=min(left, 0.005))
            for topic, _, data in tick["msgs"]:
                pubs[topic].publish(data)
            sent_at[tick["key"]] = time.monotonic()
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        wall = time.monotonic() - t0
        cpu = sum(proc.cpu_times()[:2]) - cpu0
        waited = _runqueue_wait_s(executor_pid) - wait0
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown()
    lat = sorted(answered[k] - sent_at[k] for k in sent_at if k in answered)
    period = ticks[0]["period"] / rate_factor
    n = len(sent_at)
    return Result(n, len(lat), len(lat) / max(n, 1),
                  1000 * lat[len(lat) // 2] if lat else float("nan"),
                  1000 * lat[int(0.95 * (len(lat) - 1))] if lat else float("nan"),
                  sum(x > period for x in lat) / max(len(lat), 1), wall, cpu, waited,
                  list(os.getloadavg()))


def _runqueue_wait_s(pid: int) -> float:
    """Seconds the process' threads (alive now) have spent runnable on a run queue."""
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            total += int((task / "schedstat").read_text().split()[1])
        except (OSError, IndexError, ValueError):
            continue  # a thread that ended meanwhile
    return total / 1e9


def _wait_matched(node, pubs, executor, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(p.get_subscription_count() > 0 for t, p in pubs.items()):
            break
        executor.spin_once(timeout_sec=0.05)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def _graph(profile: str | None, node_name: str = "skill_executor", params: dict | None = None):
    from grasp_nodes.launch import load_graph

    spec = load_graph(ROOT / "config" / "graph.yaml")
    # ready once it serves: its answers come only with ticks
    ready = {"skill_executor": "/skills/state", "contact_detector": "/diagnostics"}[node_name]
    nodes = [dataclasses.replace(n, wait_topics=(ready,),
                                 parameters={**n.parameters, **(params or {})})
             for n in spec.nodes if n.name == node_name]
    if profile:
        env = {**spec.env, "PYTHONPATH": f"{HERE}:{os.environ.get('PYTHONPATH', '')}",
               "INTAKE_PROFILE_OUT": str(Path(profile).resolve()),
               "INTAKE_PROFILE_ENTRY": nodes[0].entry}
        nodes = [dataclasses.replace(n, entry="profiled_entry:main") for n in nodes]
        return dataclasses.replace(spec, nodes=tuple(nodes), env=env)
    return dataclasses.replace(spec, nodes=tuple(nodes))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("bag")
    p.add_argument("--seconds", type=float, default=30.0, help="wall seconds of ticks")
    p.add_argument("--rate-factor", type=float, default=1.0, help="ticks faster than real")
    p.add_argument("--profile", default=None, metavar="OUT.pstats")
    p.add_argument("--node", default="skill_executor", choices=sorted(ANSWERS))
    p.add_argument("--param", action="append", default=[], metavar="NAME=YAML",
                   help="a parameter of the node under test (repeatable)")
    args = p.parse_args(argv)
    from grasp_nodes.dds import localhost_dds_env
    from grasp_nodes.launch import launch

    localhost_dds_env()
    ticks = load_ticks(Path(args.bag), limit=1_000_000)
    period = ticks[0]["period"] / args.rate_factor
    ticks = ticks[:int(args.seconds / period)]
    if args.node != "skill_executor":  # the node under test makes the answers itself
        ticks = [dict(t, msgs=[m for m in t["msgs"] if m[0] != ANSWERS[args.node]])
                 for t in ticks]
    print(f"{len(ticks)} complete ticks to replay", file=sys.stderr)
    import yaml

    params = {k: yaml.safe_load(v) for k, _, v in (a.partition("=") for a in args.param)}
    with launch(_graph(args.profile, args.node, params)) as running:
        running.wait_ready(120.0)
        pid = running.pids()[args.node]
        result = replay(ticks, running.domain_id, args.rate_factor, pid, args.node)
    print(json.dumps(dataclasses.asdict(result), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
