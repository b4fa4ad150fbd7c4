"""contact_detector across processes: sensor-stamp -> /contacts latency and CPU at 100 Hz.

This process plays the simulator: every 10 ms a PiezoArray (10 samples x 8 SDM pads, §2.2
noise of 0.015 N RMS at 1.38 V/N, a loading transient every 0.5 s) whose last sample is stamped
with the wall clock at publication, then /sim/tick for that tick. Two other processes run in the
same graph: the contact_detector node, and a plain echo node that republishes each PiezoArray
unchanged (the baseline: bare transport of the same message over the same two hops). Latency =
receipt here - publication time of the tick's last sample. Processing overhead = detector
median - echo median, against one piezo sample period (1 ms, §2.2's 1 kHz stream). CPU
(psutil) of the detector process against the echo process over the same window.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RATE_HZ = 100.0  # design.md: one piezo batch per 10 ms tick
PADS = ("f0_proximal", "f0_distal", "f1_proximal", "f1_distal", "f2_proximal", "f2_distal",
        "f3_proximal", "f3_distal")
NOISE_V = 0.015 * 1.38  # §2.2


def _echo_class():
    from grasp_interfaces.msg import PiezoArray
    from rclpy.node import Node

    class PiezoEcho(Node):
        """Republishes /hand/piezo on /bench/piezo_echo (bare transport baseline)."""

        def __init__(self, **kwargs) -> None:
            super().__init__("piezo_echo", **kwargs)
            self.pub = self.create_publisher(PiezoArray, "/bench/piezo_echo", 100)
            self.create_subscription(PiezoArray, "/hand/piezo", self.pub.publish, 100)

    return PiezoEcho


def echo_main(args=None) -> int:
    from grasp_nodes.nodes.runtime import node_main

    return node_main(_echo_class())(args)


def _graph(domain_id: int):
    from grasp_nodes.launch import GraphSpec, NodeSpec

    path = os.pathsep.join(p for p in (str(HERE), os.environ.get("PYTHONPATH", "")) if p)
    return GraphSpec(domain_id=domain_id, env={"PYTHONPATH": path}, nodes=(
        NodeSpec("contact_detector", "grasp_nodes.nodes.contact_detector_node:main",
                 param_files=(ROOT / "config" / "contact_detector.yaml",),
                 wait_topics=("/contacts",)),
        NodeSpec("piezo_echo", "bench_contact_detector:echo_main",
                 wait_topics=("/bench/piezo_echo",)),
    ))


def _measure(duration_s: float, warmup_s: float) -> dict:
    import psutil
    import rclpy
    from grasp_interfaces.msg import ContactState, LinkContact, PiezoArray, SimTick
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from grasp_nodes.core.hand_port import SampleBatch
    from grasp_nodes.launch import claim_domain_id, launch
    from grasp_nodes.launch.environment import apply_dds_env_here
    from grasp_nodes.ros_conversions import piezo_msg, to_time

    claim = claim_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(claim.id)
    apply_dds_env_here()
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=claim.id)
    node = rclpy.create_node("bench_contact_feed", context=context)
    executor = EventsExecutor(context=context)  # as every grasp_nodes process (runtime.py)
    executor.add_node(node)
    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    piezo_pub = node.create_publisher(PiezoArray, "/hand/piezo", qos)
    tick_pub = node.create_publisher(SimTick, "/sim/tick", qos)
    sent: dict[int, int] = {}  # tick -> wall ns of its last sample (= publication)
    contact_lat: list[float] = []
    onset_lat: list[float] = []
    echo_lat: list[float] = []
    measuring = [False]

    def on_contacts(msg: ContactState) -> None:
        now = time.time_ns()
        t_pub = sent.get(msg.tick)
        if t_pub is None or not measuring[0]:
            return
        contact_lat.append((now - t_pub) * 1e-9)
        if any(lk.event == LinkContact.EVENT_ONSET for lk in msg.links):
            onset_lat.append((now - t_pub) * 1e-9)

    def on_echo(msg: PiezoArray) -> None:
        now = time.time_ns()
        k = round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) * RATE_HZ)
        t_pub = sent.get(k)
        if t_pub is not None and measuring[0]:
            echo_lat.append((now - t_pub) * 1e-9)

    node.create_subscription(ContactState, "/contacts", on_contacts, qos)
    node.create_subscription(PiezoArray, "/bench/piezo_echo", on_echo, qos)
    rng = np.random.default_rng(0)
    period = 1.0 / RATE_HZ
    running = launch(_graph(claim.id), sigint_grace=3.0)
    try:
        running.wait_ready(timeout=60)
        procs = {label: psutil.Process(pid) for label, pid in running.pids().items()}
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not (
                piezo_pub.get_subscription_count() >= 2 and tick_pub.get_subscription_count()):
            executor.spin_once(timeout_sec=0.05)
        k = 0
        start = time.monotonic()
        next_t = start
        cpu_started = False
        while time.monotonic() - start < warmup_s + duration_s:
            if not cpu_started and time.monotonic() - start >= warmup_s:
                measuring[0] = True
                cpu_started = True
                for p in procs.values():
                    p.cpu_percent(None)
                t_cpu = time.monotonic()
            data = rng.normal(0.0, NOISE_V, (10, len(PADS)))
            if k % 50 == 25:  # a loading transient (negative, Fig. 2.2) of 0.2 N
                data[3:, k // 50 % len(PADS)] -= 0.2 * 1.38 * np.exp(-np.arange(7) / 3.0)
            # tick k covers (k, k+1] periods of bench time; its last sample is stamped now
            t_last = (k + 1) * period
            msg = piezo_msg(SampleBatch(PADS, t_last - 9e-3, 1e-3, data))
            tick = SimTick(tick=k, sim_time_s=t_last + 1e-6, period_s=period,
                           topics=["/hand/piezo"], message_counts=[1])
            tick.header.stamp = to_time(t_last)
            sent[k] = time.time_ns()
            piezo_pub.publish(msg)
            tick_pub.publish(tick)
            k += 1
            next_t += period
            while time.monotonic() < next_t:
                executor.spin_once(timeout_sec=max(0.0, next_t - time.monotonic()))
        elapsed = time.monotonic() - t_cpu
        cpu = {label: p.cpu_percent(None) for label, p in procs.items()}
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
    finally:
        running.stop()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.shutdown()
        claim.release()
    n_measured = round(duration_s * RATE_HZ)
    return {"contact": np.array(contact_lat), "onset": np.array(onset_lat),
            "echo": np.array(echo_lat), "cpu": cpu, "elapsed": elapsed, "n": n_measured}


def run(duration_s: float = 10.0, warmup_s: float = 2.0) -> dict:
    r = _measure(duration_s, warmup_s)
    c, e = r["contact"], r["echo"]
    cm, cp = float(np.median(c)) * 1e3, float(np.percentile(c, 99)) * 1e3
    em, ep = float(np.median(e)) * 1e3, float(np.percentile(e, 99)) * 1e3
    om = float(np.median(r["onset"])) * 1e3 if len(r["onset"]) else float("nan")
    overhead = cm - em
    cpu_det, cpu_echo = r["cpu"]["contact_detector"], r["cpu"]["piezo_echo"]
    note = (f"SDM hand, 8 pads x 10 samples per 10 ms tick, PiezoArray + SimTick, "
            f"{duration_s:.0f} s at {RATE_HZ:.0f} Hz; received {len(c)} /contacts and {len(e)} "
            f"echoes of ~{r['n']} ticks; onset ticks median {om:.3f} ms (n={len(r['onset'])})")
    return {
        "contact_detector.latency_median": {
            "value": cm, "unit": "ms", "baseline": em, "ratio": cm / em,
            "note": "sensor stamp -> /contacts, baseline = echo node (same message, two hops). "
                    + note},
        "contact_detector.latency_p99": {
            "value": cp, "unit": "ms", "baseline": ep, "ratio": cp / ep, "note": note},
        "contact_detector.processing_overhead_median": {
            "value": overhead, "unit": "ms", "baseline": 1.0, "ratio": overhead / 1.0,
            "note": "detector median - echo median, against one piezo sample period (1 kHz, "
                    "§2.2); aim < 1"},
        "contact_detector.cpu": {
            "value": cpu_det, "unit": "% of a core", "baseline": cpu_echo,
            "ratio": cpu_det / cpu_echo if cpu_echo else float("nan"),
            "note": f"psutil over {r['elapsed']:.1f} s at 100 Hz batches; baseline = the echo "
                    "node's CPU on the same stream"},
    }


if __name__ == "__main__":
    import json

    sys.exit(print(json.dumps(run(), indent=2)) or 0)
