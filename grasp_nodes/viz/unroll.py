"""Batches -> one plot message per sample, so Foxglove's Plot panel draws every sample.

The sensor topics carry 10 samples per message (PiezoArray, TaxelArray, WrenchBatch: header
stamp = first sample, sample k at stamp + k * period). A plot of `/hand/piezo.voltage[0]`
would draw one point in ten; here each sample becomes its own JSON message on a plot topic
under `/viz<topic>/`, stamped with its own time:

- PiezoArray  -> `/viz<topic>/<pad>`   {"header": {"stamp"}, "voltage": V}
- TaxelArray  -> `/viz<topic>/<link>`  {"header": {"stamp"}, "<taxel>": Pa, ...}
- WrenchBatch -> `/viz<topic>`          {"header": {"stamp"}, "force": {x,y,z}, "torque": {x,y,z}}

`header.stamp` is the sample's ROS time (sim time in the graph), for plots on the header
stamp; the log time spreads the batch's samples back from the time it arrived by the sample
period, for plots on receive time. Messages are read by field name (duck typing), so this
module needs no rclpy.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

PLOT_PREFIX = "/viz"
BATCH_TYPES = ("grasp_interfaces/msg/PiezoArray", "grasp_interfaces/msg/TaxelArray",
               "grasp_interfaces/msg/WrenchBatch")

Sample = tuple[str, int, dict[str, Any]]  # (plot topic, log time ns, JSON message)


def plot_prefix(topic: str) -> str:
    return PLOT_PREFIX + topic


def _stamp(first_ns: int, k: int, period_ns: int) -> dict[str, int]:
    ns = first_ns + k * period_ns
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _times(msg: Any, n: int, received_ns: int) -> tuple[int, int, list[int]]:
    first = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    period = max(0, round(float(msg.sample_period_s) * 1e9))
    logs = [received_ns - (n - 1 - k) * period for k in range(n)]
    return first, period, logs


def unroll(msgtype: str, topic: str, msg: Any, received_ns: int) -> Iterator[Sample]:
    """Per-sample plot messages of one batch; nothing for a malformed batch (the raw message
    is still relayed as it came)."""
    base = plot_prefix(topic)
    if msgtype.endswith("/PiezoArray"):
        names, n = list(msg.pad_names), int(msg.n_samples)
        values = msg.voltage
        if not names or len(values) != n * len(names):
            return
        first, period, logs = _times(msg, n, received_ns)
        for k in range(n):
            header = {"stamp": _stamp(first, k, period)}
            row = values[k * len(names):(k + 1) * len(names)]
            for name, v in zip(names, row, strict=True):
                yield f"{base}/{name}", logs[k], {"header": header, "voltage": float(v)}
    elif msgtype.endswith("/TaxelArray"):
        names, links, n = list(msg.taxel_names), list(msg.link_names), int(msg.n_samples)
        values = msg.pressure
        if not names or len(links) != len(names) or len(values) != n * len(names):
            return
        first, period, logs = _times(msg, n, received_ns)
        for k in range(n):
            header = {"stamp": _stamp(first, k, period)}
            rows: dict[str, dict[str, Any]] = {}
            row = values[k * len(names):(k + 1) * len(names)]
            for name, link, v in zip(names, links, row, strict=True):
                rows.setdefault(link, {"header": header})[name] = float(v)
            for link, body in rows.items():
                yield f"{base}/{link}", logs[k], body
    elif msgtype.endswith("/WrenchBatch"):
        samples = list(msg.samples)
        if not samples:
            return
        first, period, logs = _times(msg, len(samples), received_ns)
        for k, w in enumerate(samples):
            yield base, logs[k], {
                "header": {"stamp": _stamp(first, k, period)},
                "force": {"x": w.force.x, "y": w.force.y, "z": w.force.z},
                "torque": {"x": w.torque.x, "y": w.torque.y, "z": w.torque.z}}
