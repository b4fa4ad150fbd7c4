"""Maximum planar force on the fixed mount (thesis §2.4).

§2.4: "Planar forces were sampled at 1KHz; forces outside the plane of the workspace and torques
were ignored, and a 20-sample (0.02s) median filter was applied to reduce noise." The metric of
a grasp is the maximum of the filtered planar magnitude |(fx, fy)| over the trial.

`PlanarForceMonitor` is streaming and bounded: it keeps the last 19 samples between batches.
"""

from __future__ import annotations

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
        self._tail = np.zeros(0)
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
        mag = mag[np.isfinite(mag)]
        self.n_samples += mag.size
        buf = np.concatenate([self._tail, mag])
        med = np.zeros(0)
        if buf.size >= self.window:
            win = np.lib.stride_tricks.sliding_window_view(buf, self.window)
            med = np.median(win, axis=1)
            self.max_n = max(self.max_n, float(med.max()))
            self.last_filtered = float(med[-1])
        self._tail = buf[-(self.window - 1):] if self.window > 1 else np.zeros(0)
        return med

    def reset(self) -> None:
        self._tail = np.zeros(0)
        self.max_n = 0.0
        self.n_samples = 0
        self.last_filtered = float("nan")
