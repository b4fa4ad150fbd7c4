"""Model of the 6-axis force/torque sensor under the fixed object mount (thesis §2.4).

§2.4: ATI Gamma, 0.1 N resolution, planar forces sampled at 1 kHz, a 20-sample (0.02 s) median
filter applied to reduce noise. The thesis gives no noise figure or torque resolution; the
defaults below (noise sigma = half the force resolution, 0.005 N*m torque resolution) are
assumptions and are named as such.
"""

from __future__ import annotations

import math

import numpy as np

from grasp_nodes.core.errors import ConfigError, SensorError

WRENCH_NAMES = ("fx", "fy", "fz", "tx", "ty", "tz")
SAMPLE_RATE_HZ = 1000.0  # §2.4: "Planar forces were sampled at 1KHz"
FORCE_RESOLUTION_N = 0.1  # §2.4: Gamma F/T sensor, 0.1 N resolution
MEDIAN_WINDOW = 20  # §2.4: 20-sample (0.02 s) median filter
TORQUE_RESOLUTION_NM = 0.005  # assumed (the thesis ignores torques)
NOISE_SIGMA_N = 0.05  # assumed: half the stated resolution
NOISE_SIGMA_NM = 0.0025  # assumed: half the torque resolution
_FIRST_BLOCK, _MAX_BLOCK = 100, 2000  # samples of noise drawn ahead (`_noise`), 0.1-2 s


def _check(name: str, value: float, allow_zero: bool) -> float:
    ok = math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        raise ConfigError(f"{name}={value} must be {'>= 0' if allow_zero else '> 0'} and finite")
    return float(value)


class ForceTorqueSensorModel:
    """True wrench -> reading: additive Gaussian noise, then quantization to the resolution."""

    def __init__(self, resolution_n: float = FORCE_RESOLUTION_N,
                 resolution_nm: float = TORQUE_RESOLUTION_NM,
                 noise_sigma_n: float = NOISE_SIGMA_N, noise_sigma_nm: float = NOISE_SIGMA_NM,
                 rate_hz: float = SAMPLE_RATE_HZ, rng: np.random.Generator | None = None,
                 draw_ahead: bool = False):
        """``draw_ahead``: ``rng`` is this sensor's own (nothing else draws from it), so the
        noise of coming samples may be drawn in blocks; otherwise each call draws its own."""
        self.resolution_n = _check("resolution_n", resolution_n, allow_zero=True)
        self.resolution_nm = _check("resolution_nm", resolution_nm, allow_zero=True)
        self.noise_sigma_n = _check("noise_sigma_n", noise_sigma_n, allow_zero=True)
        self.noise_sigma_nm = _check("noise_sigma_nm", noise_sigma_nm, allow_zero=True)
        self.rate_hz = _check("rate_hz", rate_hz, allow_zero=False)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._draw_ahead = bool(draw_ahead)
        self._z = np.zeros((0, 6))  # standard normals drawn ahead, rows from `_next` unused
        self._next = 0
        self._block = _FIRST_BLOCK
        self._scaled: tuple[np.ndarray | None, np.ndarray] = (None, self._z)  # (sigma, sigma*z)

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(sigma, resolution, divisor, quantised?) per axis, rebuilt only when a figure was
        changed."""
        key = (self.noise_sigma_n, self.noise_sigma_nm, self.resolution_n, self.resolution_nm)
        if getattr(self, "_cached_key", None) != key:
            sigma = np.array([self.noise_sigma_n] * 3 + [self.noise_sigma_nm] * 3)
            res = np.array([self.resolution_n] * 3 + [self.resolution_nm] * 3)
            self._cached = (sigma, res, np.where(res > 0, res, 1.0), res > 0)
            self._all_quantised = bool((res > 0).all())
            self._cached_key = key
        return self._cached

    def measure(self, wrench: np.ndarray) -> np.ndarray:
        """One (6,) reading [fx, fy, fz, tx, ty, tz] of a true (6,) wrench."""
        w = np.asarray(wrench, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise SensorError(f"F/T model needs a finite (6,) wrench, got {w!r}")
        return self.measure_batch(w[np.newaxis])[0]

    def measure_batch(self, wrenches: np.ndarray) -> np.ndarray:
        """Readings (n, 6) of n consecutive true wrenches (n, 6): the same noise draws, in the
        same order, as n calls of `measure` (the world samples a control tick at once)."""
        w = np.asarray(wrenches, dtype=float)
        if w.ndim != 2 or w.shape[1] != 6 or not np.isfinite(w).all():
            raise SensorError(f"F/T model needs finite (n, 6) wrenches, got shape {w.shape}")
        sigma, res, div, quantised = self._arrays()
        noisy = w + self._noise(sigma, w.shape[0])
        if self._all_quantised:  # (the where below selects the quantised value everywhere)
            return (noisy / div).round() * res
        return np.where(quantised, (noisy / div).round() * res, noisy)

    def _noise(self, sigma: np.ndarray, n: int) -> np.ndarray:
        """``sigma * standard_normal((n, 6))`` of the sensor's stream. With ``draw_ahead`` the
        normals come from a block drawn ahead (the stream gives the same numbers in the same
        order either way) and are scaled once per block: a generator call and a multiply less
        per control tick (issue #17); blocks grow from `_FIRST_BLOCK` to `_MAX_BLOCK` rows."""
        if not self._draw_ahead:
            return sigma * self.rng.standard_normal((n, 6))
        k = self._next
        if k + n > len(self._z):
            size = max(self._block, n)
            self._block = min(2 * self._block, _MAX_BLOCK)
            self._z = np.concatenate([self._z[k:], self.rng.standard_normal((size, 6))])
            self._scaled = (None, self._z)
            k = 0
        if self._scaled[0] is not sigma:  # a new block or changed noise figures
            self._scaled = (sigma, sigma * self._z)
        self._next = k + n
        return self._scaled[1][k:k + n]


def median_filter(samples: np.ndarray, window: int = MEDIAN_WINDOW) -> np.ndarray:
    """Causal running median over the last `window` samples of [n, k] data (§2.4)."""
    data = np.asarray(samples, dtype=float)
    if data.ndim != 2 or window < 1:
        raise SensorError(f"median_filter needs [n, k] samples and window >= 1, got {data.shape}")
    out = np.empty_like(data)
    for i in range(data.shape[0]):
        out[i] = np.median(data[max(0, i - window + 1): i + 1], axis=0)
    return out


class MedianFilter:
    """Streaming version of `median_filter`: push one (6,) sample, get the filtered one."""

    def __init__(self, window: int = MEDIAN_WINDOW):
        if window < 1:
            raise ConfigError(f"median window {window} must be >= 1")
        self.window = int(window)
        self._buf: list[np.ndarray] = []

    def push(self, sample: np.ndarray) -> np.ndarray:
        self._buf.append(np.asarray(sample, dtype=float))
        if len(self._buf) > self.window:
            self._buf.pop(0)
        return np.median(np.stack(self._buf), axis=0)

    def reset(self) -> None:
        self._buf.clear()
