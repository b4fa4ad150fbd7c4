"""Bag benchmarks: recorder write throughput vs the bare mcap writer, recorder CPU at default rates.

run() -> {"name": {"value", "unit", "baseline", "ratio", "note"}}; baselines are measured in
the same run on the same machine (docs/contributing.md). `python bench/bench_bag.py` prints JSON.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RAW_SUBSCRIBER = """
import sys, time, rclpy
from rclpy.experimental import EventsExecutor
from grasp_interfaces.msg import PiezoArray
from sensor_msgs.msg import JointState
rclpy.init(); n = rclpy.create_node('bench_raw_sub'); ex = EventsExecutor(); ex.add_node(n)
count = [0]
for cls, topic in ((PiezoArray, '/hand/piezo'), (JointState, '/hand/joint_states')):
    n.create_subscription(cls, topic, lambda m: count.__setitem__(0, count[0] + 1), 1000, raw=True)
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    ex.spin_once(timeout_sec=0.05)
print(count[0], flush=True)
"""


def _messages(n: int) -> list[tuple[str, bytes, int]]:
    """n serialized messages at the design rates: JointState 200 Hz, PiezoArray 100 Hz batches."""
    from grasp_interfaces.msg import PiezoArray
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    out = []
    t0 = time.time_ns()
    k = 0
    while len(out) < n:
        t = t0 + k * 5_000_000
        js = JointState(name=["f0_proximal", "f1_proximal"], position=[0.01 * k, -0.01 * k])
        out.append(("/hand/joint_states", serialize_message(js), t))
        if k % 2 == 0:  # 10 samples x 4 pads per batch (§2.2 piezo at 1 kHz, 10 ms ticks)
            pa = PiezoArray(pad_names=[f"p{i}" for i in range(4)], sample_period_s=1e-3,
                            n_samples=10, voltage=[0.001 * (k % 97)] * 40)
            out.append(("/hand/piezo", serialize_message(pa), t + 1))
        k += 1
    return out[:n]


BLOCK = 1000  # messages per timed block; BagWriter's flush check follows each (node's timer)
REPS = 5  # whole interleaved runs; the ratio of record is the median run's


def _bare_writer(path: Path, types):
    """Baseline: bare mcap writer, same chunk size and compression, no bookkeeping.
    Returns (write one block, finish)."""
    from mcap.writer import CompressionType, Writer

    from grasp_nodes.bag import typestore

    f = open(path, "wb")
    w = Writer(f, chunk_size=512 * 1024, compression=CompressionType.ZSTD)
    w.start(profile="ros2")
    cids = {}
    for topic, typ in types.items():
        sid = w.register_schema(typ, "ros2msg", typestore.full_schema(typ).encode())
        cids[topic] = w.register_channel(topic, "cdr", sid)
    add = w.add_message

    def block(msgs):
        for topic, data, ts in msgs:
            add(cids[topic], ts, data, ts)

    def finish():
        w.finish()
        f.close()

    return block, finish


def _bag_writer(path: Path, types):
    """BagWriter as the recorder node drives it: a write per message and, in place of the
    node's flush timer (4 checks per flush period), `flush_if_due` after every block (~5 ms
    of writing here: more checks than the node makes, all charged to BagWriter)."""
    from grasp_nodes.bag.recorder import BagWriter, WriterOptions

    bw = BagWriter(path, WriterOptions(), {"bench": "1"})
    for topic, typ in types.items():
        bw.add_topic(topic, typ)
    write = bw.write

    def block(msgs):
        for topic, data, ts in msgs:
            write(topic, data, ts)
        bw.flush_if_due()

    return block, bw.close


def _interleaved(tmp: Path, msgs, types) -> tuple[float, float]:
    """(bare s, BagWriter s) for the same messages written to both files at once, block by
    block in alternating order, each side's time its opens, blocks and close: the machine's
    speed, which drifts on this VM over fractions of a second, is the same for both."""
    pc = time.perf_counter
    spent = [0.0, 0.0]
    sides = []
    for k, make in enumerate((_bare_writer, _bag_writer)):
        t = pc()
        sides.append(make(tmp / f"w{k}", types))
        spent[k] += pc() - t
    for n, start in enumerate(range(0, len(msgs), BLOCK)):
        block = msgs[start:start + BLOCK]
        for k in ((0, 1) if n % 2 == 0 else (1, 0)):
            t = pc()
            sides[k][0](block)
            spent[k] += pc() - t
    for k, (_, finish) in enumerate(sides):
        t = pc()
        finish()
        spent[k] += pc() - t
    return spent[0], spent[1]


def bench_throughput(n: int = 100_000, reps: int = REPS) -> dict:
    """BagWriter vs the bare writer over the same messages, interleaved block by block
    (`_interleaved`), `reps` times; the ratio of record is the median run's. Session 17's
    best-of-10 of whole 0.55 s writes gave 0.92-1.04 on the same code minutes apart: one
    whole write takes 0.55 s or 1.1 s on this VM, in no order (docs/parameters.md)."""
    msgs = _messages(n)
    nbytes = sum(len(d) for _, d, _ in msgs)
    types = {"/hand/joint_states": "sensor_msgs/msg/JointState",
             "/hand/piezo": "grasp_interfaces/msg/PiezoArray"}
    runs = []
    for _ in range(reps):
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(_interleaved(Path(tmp), msgs, types))
    ratios = [bare / rec for bare, rec in runs]
    bare_s, rec_s = runs[ratios.index(statistics.median_low(ratios))]
    results = {}
    for unit, scale in (("msg/s", n), ("MB/s", nbytes / 1e6)):
        value, base = scale / rec_s, scale / bare_s
        results[f"bag_write_{unit.split('/')[0].lower()}_per_s"] = {
            "value": round(value, 1), "unit": unit, "baseline": round(base, 1),
            "ratio": round(value / base, 3),
            "note": f"BagWriter vs bare mcap.Writer, {n} msgs ({nbytes / 1e6:.1f} MB), zstd, "
                    f"both written at once in alternating {BLOCK}-message blocks; the median "
                    f"of {reps} runs (ratios {', '.join(f'{r:.3f}' for r in ratios)}); "
                    f"includes open/close, flushes + metadata.yaml rewrites (flush_if_due "
                    f"after every block, as the node's timer)"}
    return results


def _cpu_seconds(pid: int) -> float:
    import psutil

    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


def bench_recorder_cpu(seconds: float = 6.0) -> dict:
    """CPU of the recorder (raw subscriptions + MCAP writing) vs a bare raw subscriber."""
    from grasp_nodes.dds import localhost_dds_env

    env = dict(os.environ)
    localhost_dds_env(env)
    env.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    env["PYTHONPATH"] = str(ROOT)
    procs = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            rec = subprocess.Popen([sys.executable, "-m", "grasp_nodes.nodes.recorder_node", "-o",
                                    str(Path(tmp) / "cpu"), "--topics", "/hand/piezo",
                                    "/hand/joint_states", "--duration", str(seconds + 12)],
                                   cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
            procs.append(rec)
            sub = subprocess.Popen([sys.executable, "-c", RAW_SUBSCRIBER, str(seconds + 12)],
                                   env=env, stdout=subprocess.PIPE, text=True)
            procs.append(sub)
            pub = subprocess.Popen([sys.executable, str(ROOT / "test/bag/graph_publisher.py"),
                                    str(seconds), "--wait-subs", "2"], env=env,
                                   stdout=subprocess.PIPE, text=True)
            procs.append(pub)
            while "ready" not in pub.stdout.readline():
                if pub.poll() is not None:
                    raise RuntimeError("publisher died")
            c_rec, c_sub, t0 = _cpu_seconds(rec.pid), _cpu_seconds(sub.pid), time.monotonic()
            time.sleep(seconds)
            c_rec = _cpu_seconds(rec.pid) - c_rec
            c_sub = _cpu_seconds(sub.pid) - c_sub
            wall = time.monotonic() - t0
            pub.communicate(timeout=30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
    rec_pct, sub_pct = 100 * c_rec / wall, 100 * c_sub / wall
    return {"recorder_cpu_default_rates": {
        "value": round(rec_pct, 1), "unit": "% of one core", "baseline": round(sub_pct, 1),
        "ratio": round(rec_pct / sub_pct, 2) if sub_pct > 0 else None,
        "note": "JointState 200 Hz + PiezoArray 100 Hz (design.md rates); baseline = bare raw "
                "subscriber process (EventsExecutor) on the same topics, same run"}}


def run() -> dict:
    results = bench_throughput()
    results.update(bench_recorder_cpu())
    return results


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
