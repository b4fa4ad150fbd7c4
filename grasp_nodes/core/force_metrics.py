"""Maximum planar force on the fixed mount (thesis §2.4).

§2.4: "Planar forces were sampled at 1KHz; forces outside the plane of the workspace and torques
were ignored, and a 20-sample (0.02s) median filter was applied to reduce noise." The metric of
a grasp is the maximum of the filtered planar magnitude |(fx, fy)| over the trial.

`PlanarForceMonitor` is streaming and bounded: it keeps the last 19 samples between batches.
"""

from __future__ import annotations

from bisect import bisect_left, insort
from collections import deque

import numpy as np

from grasp_nodes.core.errors import SensorError
from grasp_nodes.core.hand_port import SampleBatch

MEDIAN_WINDOW = 20  # samples at 1 kHz (§2.4)


def planar_magnitude(batch: SampleBatch) -> np.ndarray:
    """|(fx, fy)| per sample of a wrench batch (names must include fx, fy)."""
    try:
        ix, iy = batch.names.index("fx"), batch.names.index("fy")
    except ValueError as exc:
        raise SensorError(f"wrench batch without fx/fy channels: {batch.names}") from exc
    data = np.asarray(batch.data, dtype=float)
    return np.hypot(data[:, ix], data[:, iy])


class PlanarForceMonitor:
    """Streaming 20-sample median of the planar force magnitude and its running maximum."""

    def __init__(self, window: int = MEDIAN_WINDOW) -> None:
        if int(window) < 1:
            raise SensorError(f"median window must be >= 1 sample, got {window}")
        self.window = int(window)
        # the last `window` - 1 samples in arrival order and the same values sorted: each new
        # sample is one insort and one removal, its median two list reads. Per 10 ms batch this
        # is ~10x cheaper than sliding_window_view + np.median (issue #17) and gives the same
        # numbers: np.median of an even window is the mean of its two middle order
        # statistics, (a + b) / 2 in float64, of an odd one the middle value itself
        self._recent: deque[float] = deque()
        self._sorted: list[float] = []
        self.max_n = 0.0
        self.n_samples = 0
        self.last_filtered = float("nan")

    def update(self, batch: SampleBatch | None) -> float:
        """Add one batch; returns the running maximum (N). Non-finite samples are dropped."""
        self.filtered(batch)
        return self.max_n

    def filtered(self, batch: SampleBatch | None) -> np.ndarray:
        """Add one batch; returns the filtered values it completed (N; empty while fewer than
        `window` samples have arrived). Non-finite samples are dropped."""
        if batch is None or batch.n_samples == 0:
            return np.zeros(0)
        mag = planar_magnitude(batch)
        values = mag[np.isfinite(mag)].tolist()
        self.n_samples += len(values)
        recent, ordered, w = self._recent, self._sorted, self.window
        hi = w // 2
        even = w % 2 == 0
        med: list[float] = []
        for v in values:
            recent.append(v)
            insort(ordered, v)
            if len(recent) == w:
                med.append((ordered[hi - 1] + ordered[hi]) / 2 if even else ordered[hi])
                # keep the last w - 1 (magnitudes are finite and >= +0.0: equal values are
                # the same bits, whichever of them is removed)
                del ordered[bisect_left(ordered, recent.popleft())]
        if not med:
            return np.zeros(0)
        self.max_n = max(self.max_n, max(med))
        self.last_filtered = med[-1]
        return np.array(med)

    def reset(self) -> None:
        self._recent.clear()
        self._sorted.clear()
        self.max_n = 0.0
        self.n_samples = 0
        self.last_filtered = float("nan")
