"""PlanarForceMonitor's streaming median equals the batch formula it replaced (issue #17):
sliding_window_view + np.median over the stream, bit for bit, in any batching."""

import numpy as np
import pytest

from grasp_nodes.core.errors import SensorError
from grasp_nodes.core.force_metrics import PlanarForceMonitor, planar_magnitude
from grasp_nodes.core.hand_port import SampleBatch

NAMES = ("fx", "fy", "fz", "tx", "ty", "tz")


def _reference(mags: np.ndarray, window: int) -> np.ndarray:
    if mags.size < window:
        return np.zeros(0)
    return np.median(np.lib.stride_tricks.sliding_window_view(mags, window), axis=1)


@pytest.mark.parametrize("window", [1, 2, 5, 20, 21])
def test_streaming_median_is_the_batch_median_bit_for_bit(window):
    rng = np.random.default_rng(window)
    data = rng.normal(0.0, 3.0, (600, 6))
    data[rng.random(600) < 0.05, 0] = np.nan  # dropped samples
    data[100:140, :2] = 1.25  # ties: runs of equal magnitudes
    data[200:230, :2] = 0.0
    whole = planar_magnitude(SampleBatch(NAMES, 0.0, 1e-3, data))
    want = _reference(whole[np.isfinite(whole)], window)
    mon = PlanarForceMonitor(window)
    got, k = [], 0
    while k < len(data):
        n = int(rng.integers(0, 25))
        got.append(mon.filtered(SampleBatch(NAMES, k * 1e-3, 1e-3, data[k:k + n])))
        k += n
    got = np.concatenate(got)
    assert got.tobytes() == want.tobytes()
    assert mon.max_n == float(want.max())
    assert mon.last_filtered == want[-1]
    assert mon.n_samples == int(np.isfinite(whole).sum())


def test_reset_and_bad_window():
    mon = PlanarForceMonitor(3)
    batch = SampleBatch(NAMES, 0.0, 1e-3, np.ones((5, 6)))
    assert mon.filtered(batch).size == 3
    mon.reset()
    assert mon.filtered(SampleBatch(NAMES, 0.0, 1e-3, np.ones((2, 6)))).size == 0
    assert mon.max_n == 0.0 and mon.n_samples == 2
    with pytest.raises(SensorError):
        PlanarForceMonitor(0)
