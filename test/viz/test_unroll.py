"""Batches unrolled into per-sample plot messages (grasp_nodes/viz/unroll.py), on real
messages built by this package's conversions."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_nodes.core.hand_port import SampleBatch
from grasp_nodes.ros_conversions import piezo_msg, wrench_msg
from grasp_nodes.viz.unroll import unroll

T0 = 1_000.25  # s


def batch(names, n=10, period=1e-3) -> SampleBatch:
    values = np.arange(n * len(names), dtype=float).reshape(n, len(names))
    return SampleBatch(names=tuple(names), t_first=T0, period=period, data=values)


@pytest.mark.unit
def test_piezo_batch_gives_one_message_per_pad_and_sample_at_its_own_stamp():
    msg = piezo_msg(batch(["f0_proximal", "f0_distal"]))
    out = list(unroll("grasp_interfaces/msg/PiezoArray", "/hand/piezo", msg, 5_000_000_000))
    assert len(out) == 20
    topics = {t for t, _, _ in out}
    assert topics == {"/viz/hand/piezo/f0_proximal", "/viz/hand/piezo/f0_distal"}
    distal = [(lt, body) for t, lt, body in out if t.endswith("f0_distal")]
    assert [b["voltage"] for _, b in distal] == [float(2 * k + 1) for k in range(10)]
    stamps = [b["header"]["stamp"]["sec"] * 10**9 + b["header"]["stamp"]["nsec"]
              for _, b in distal]
    assert np.allclose(np.diff(stamps), 1e6, atol=2)  # 1 ms apart, from header.stamp
    assert abs(stamps[0] - T0 * 1e9) < 1e3
    logs = [lt for lt, _ in distal]
    assert logs[-1] == 5_000_000_000 and np.allclose(np.diff(logs), 1e6, atol=2)


@pytest.mark.unit
def test_wrench_batch_gives_ten_samples():
    names = ["fx", "fy", "fz", "tx", "ty", "tz"]
    msg = wrench_msg(batch(names))
    out = list(unroll("grasp_interfaces/msg/WrenchBatch", "/mount/wrench", msg, 10**9))
    assert len(out) == 10 and {t for t, _, _ in out} == {"/viz/mount/wrench"}
    assert out[3][2]["force"]["z"] == 20.0 and out[3][2]["torque"]["x"] == 21.0


@pytest.mark.unit
def test_a_malformed_batch_gives_nothing():
    msg = piezo_msg(batch(["a", "b"]))
    msg.n_samples = 3  # disagrees with the data length
    assert list(unroll("grasp_interfaces/msg/PiezoArray", "/hand/piezo", msg, 0)) == []
