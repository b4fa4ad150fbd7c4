"""Piezofilm contact detection, exactly the §2.2 pipeline, vectorised over pads.

Per pad, per sample x (V):
    baseline <- first-order IIR low-pass (0.1 Hz cutoff) of |x|      (noise level estimate)
    signal   <- first-order IIR low-pass (500 Hz cutoff) of x        (de-noised reading)
    snr      =  |signal| / baseline
    contact  =  snr >= threshold                                      (binary contact, §2.2)
Polarity tells the event apart (Fig. 2.2): negative signal at the start of an excursion above
threshold = onset (loading), positive = removal (unloading).

First-order IIR low-pass: y[k] = y[k-1] + alpha * (x[k] - y[k-1]), alpha = 1 - exp(-2π fc dt).

Baseline during contact (design choice). The thesis' literal filter averages |x| all the time,
so a large contact transient inflates the "noise" estimate for several seconds (tau = 1.6 s)
and desensitises the pad to the following removal. `baseline_mode="literal"` (the default) does
exactly what §2.2 says; `baseline_mode="gated"` skips the baseline update on samples that are
part of an excursion above threshold, so the baseline remains a noise estimate.

Threshold (not given in the thesis): default 7. With white noise the 500 Hz filter passes
~96 % of the noise sd and the baseline converges to E|x| = 0.8 sd, so snr ≈ 1.2 |z|; 7 gives
P ≈ 5e-9 per sample (≈ 0.02 false onsets per pad-hour at 1 kHz) and a fast-step sensitivity of
≈ 7 × 0.8 × 0.015 N ≈ 0.085 N with the §2.2 figures (1.38 V/N, 0.015 N RMS noise).

Start-up (start the detector in free space). A 0.1 Hz IIR started from the mean |x| of the first
10-sample batch keeps that (noisy, often 30-50 % low) estimate for seconds (tau = 1.6 s), so the
effective threshold is far below 7 and noise fires onsets in the first second of a trial. The
baseline is therefore the standard unbiased start of an exponential average: the running mean
of |x| (gain 1/n at the n-th sample) until n reaches the filter's own memory 1/alpha (~1600
samples at 1 kHz), then the §2.2 IIR. No excursion can start before `warmup_samples` (default
100, 0.1 s; not in the thesis) samples have been averaged (relative error of the mean ~7.5 %).

An excursion is a Schmitt trigger: it starts when snr >= threshold and ends when snr drops below
threshold * release_ratio, so one transient gives one event, not a burst. State is a few
numbers per pad (no buffers); cost per sample is O(n_pads).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.errors import ConfigError, SensorError
from grasp_nodes.core.first_order_filter import first_order_iir, first_order_iir_columns
from grasp_nodes.core.hand_port import SampleBatch

BASELINE_MODES = ("literal", "gated")


def lowpass_alpha(cutoff_hz: float, period_s: float) -> float:
    """Gain of the first-order IIR low-pass y += alpha * (x - y) for a cutoff and sample period."""
    return float(1.0 - np.exp(-2.0 * np.pi * cutoff_hz * period_s))


@dataclass
class PiezoBatchResult:
    """What the pads did during one batch (arrays are [n_pads])."""

    pad_names: tuple[str, ...]
    t_end: float
    snr_peak: np.ndarray  # max snr over the batch
    active: np.ndarray  # bool: inside an excursion at the end of the batch
    fired: np.ndarray  # bool: inside an excursion at any sample of the batch
    onset: np.ndarray  # bool: an excursion with negative polarity started in the batch
    removal: np.ndarray  # bool: an excursion with positive polarity started in the batch
    event_time: np.ndarray  # time of the first excursion start in the batch (NaN if none)
    baseline: np.ndarray  # V, baseline at the end of the batch


class PiezoContactDetector:
    """§2.2 signal/noise thresholding of piezofilm pads."""

    def __init__(
        self,
        pad_names: Sequence[str],
        snr_threshold: float = 7.0,
        baseline_cutoff_hz: float = 0.1,
        signal_cutoff_hz: float = 500.0,
        release_ratio: float = 0.5,
        baseline_mode: str = "literal",
        min_baseline_v: float = 1e-4,
        warmup_samples: int = 100,
    ) -> None:
        self.pad_names = tuple(pad_names)
        self.snr_threshold = 0.0
        self.baseline_cutoff_hz = 0.0
        self.signal_cutoff_hz = 0.0
        self.release_ratio = 0.0
        self.min_baseline_v = 0.0
        self.baseline_mode = ""
        self.set_param("snr_threshold", snr_threshold)
        self.set_param("baseline_cutoff_hz", baseline_cutoff_hz)
        self.set_param("signal_cutoff_hz", signal_cutoff_hz)
        self.set_param("release_ratio", release_ratio)
        self.set_param("min_baseline_v", min_baseline_v)
        self.set_baseline_mode(baseline_mode)
        if int(warmup_samples) != warmup_samples or warmup_samples < 0:
            raise ConfigError(f"warmup_samples must be an integer >= 0, got {warmup_samples!r}")
        self.warmup_samples = int(warmup_samples)
        n = len(self.pad_names)
        self._count = np.zeros(n)  # samples averaged into the baseline so far
        self._baseline = np.full(n, np.nan)  # NaN until the first batch initialises it
        self._signal = np.zeros(n)
        self._active = np.zeros(n, dtype=bool)

    # -- parameters ---------------------------------------------------------------------
    def set_param(self, name: str, value: float) -> None:
        """Set a numeric parameter; raises ConfigError (state unchanged) on a bad value."""
        limits = {
            "snr_threshold": (0.0, np.inf),
            "baseline_cutoff_hz": (0.0, np.inf),
            "signal_cutoff_hz": (0.0, np.inf),
            "release_ratio": (0.0, 1.0),
            "min_baseline_v": (0.0, np.inf),
        }
        if name not in limits:
            raise ConfigError(f"piezo detector has no parameter {name!r}")
        v = float(value)
        lo, hi = limits[name]
        if not np.isfinite(v) or v <= lo or v > hi:
            raise ConfigError(f"piezo {name} must be finite and in ({lo}, {hi}], got {value!r}")
        setattr(self, name, v)

    def set_baseline_mode(self, mode: str) -> None:
        if mode not in BASELINE_MODES:
            raise ConfigError(f"baseline_mode must be one of {BASELINE_MODES}, got {mode!r}")
        self.baseline_mode = mode

    @property
    def baseline(self) -> np.ndarray:
        return self._baseline.copy()

    def reset(self) -> None:
        self._baseline[:] = np.nan
        self._count[:] = 0.0
        self._signal[:] = 0.0
        self._active[:] = False

    # -- processing ---------------------------------------------------------------------
    def _columns(self, batch: SampleBatch) -> np.ndarray:
        data = np.asarray(batch.data, dtype=float)
        if data.ndim != 2 or data.shape[1] != len(batch.names):
            raise SensorError(f"piezo batch shape {data.shape} does not match its names")
        if tuple(batch.names) == self.pad_names:
            return data
        try:
            idx = [batch.names.index(p) for p in self.pad_names]
        except ValueError as exc:
            raise SensorError(f"piezo batch lacks pads: {exc}") from exc
        return data[:, idx]

    def process(self, batch: SampleBatch) -> PiezoBatchResult:
        """Run the §2.2 pipeline over one batch of samples [n_samples, n_pads]."""
        x = self._columns(batch)
        x = np.where(np.isfinite(x), x, 0.0)  # a dropped sample reads as silence, not as a peak
        n_s = x.shape[0]
        dt = float(batch.period)
        if n_s == 0:
            return self._empty(batch.t_first)
        self._baseline = np.where(np.isnan(self._baseline), 0.0, self._baseline)
        a_sig = lowpass_alpha(self.signal_cutoff_hz, dt)
        a_base = lowpass_alpha(self.baseline_cutoff_hz, dt)
        on = self.snr_threshold
        off = self.snr_threshold * self.release_ratio
        if self.baseline_mode == "literal":
            return self._process_literal(batch, x, dt, a_sig, a_base, on, off)
        signal, _ = first_order_iir(a_sig, a_sig - 1.0, x,
                                    zi=((1.0 - a_sig) * self._signal)[np.newaxis, :])
        self._signal = signal[-1].copy()
        snr = np.empty_like(x)
        active = np.empty(x.shape, dtype=bool)
        state = self._active.copy()
        base = self._baseline.copy()
        count = self._count.copy()
        for k in range(n_s):
            armed = count >= self.warmup_samples
            snr[k] = np.where(armed, np.abs(signal[k]) / np.maximum(base, self.min_baseline_v),
                              0.0)
            state = np.where(snr[k] >= on, True, np.where(snr[k] < off, False, state))
            active[k] = state
            quiet = ~state
            count[quiet] += 1.0
            gain = np.maximum(a_base, 1.0 / count[quiet])
            base[quiet] += gain * (np.abs(x[k, quiet]) - base[quiet])
        self._baseline, self._count = base, count
        starts = active & ~np.vstack([self._active[np.newaxis, :], active[:-1]])
        self._active = active[-1].copy()
        neg = signal < 0.0
        onset = np.any(starts & neg, axis=0)
        removal = np.any(starts & ~neg, axis=0)
        first = np.argmax(starts, axis=0)
        t = batch.t_first + dt * first
        event_time = np.where(np.any(starts, axis=0), t, np.nan)
        return PiezoBatchResult(
            pad_names=self.pad_names,
            t_end=batch.t_first + dt * (n_s - 1),
            snr_peak=np.max(snr, axis=0),
            active=self._active.copy(),
            fired=np.any(active, axis=0),
            onset=onset,
            removal=removal,
            event_time=event_time,
            baseline=self._baseline.copy(),
        )

    def _process_literal(self, batch: SampleBatch, x: np.ndarray, dt: float, a_sig: float,
                         a_base: float, on: float, off: float) -> PiezoBatchResult:
        """The literal §2.2 pipeline, pad by pad in scalar floats (issue #17: a 10 x 8 batch
        is ~100 short array calls in array form). Per sample, in this order:
        signal   y = z + a_sig x, z = -((a_sig - 1) y)   (`first_order_iir_columns`)
        baseline before the sample (the snr of sample k uses it), then the sample averaged
                 in: running mean (baseline_0 count_0 + cumsum |x|) / count while count <=
                 1/alpha (unbiased start), from then on the IIR seeded from the last mean
        snr      |y| / max(baseline, min_baseline_v), 0 until warmup_samples are averaged
        Schmitt  on at snr >= threshold, off below threshold * release_ratio, else held.
        Every operation is the one the array form did per element (IEEE: the same bits;
        test_piezo_contact compares both on random streams)."""
        n_s = len(x)
        n_switch = 1.0 / a_base
        b_base, a1_base, keep_base = a_base, a_base - 1.0, 1.0 - a_base
        warm, floor = self.warmup_samples, self.min_baseline_v
        t_first = batch.t_first
        n_pads = len(self.pad_names)
        signal_end, base_end = [0.0] * n_pads, [0.0] * n_pads
        peak, act_end, fired = [0.0] * n_pads, [False] * n_pads, [False] * n_pads
        onset, removal = [False] * n_pads, [False] * n_pads
        event = [math.nan] * n_pads
        cols = x.T.tolist()
        signals, _ = first_order_iir_columns(a_sig, a_sig - 1.0, cols,
                                             [(1.0 - a_sig) * s for s in self._signal.tolist()])
        for j, (col, ys, base, count, state) in enumerate(zip(
                cols, signals, self._baseline.tolist(), self._count.tolist(),
                self._active.tolist(), strict=True)):
            base_count = base * count
            csum = 0.0  # cumsum of |x| (|x| >= +0.0: 0.0 + |x_0| is |x_0|)
            z_base = 0.0
            iir = False  # switched to the IIR (stays switched for the rest of the batch)
            top, any_on, first = 0.0, False, -1
            for i, (v, y) in enumerate(zip(col, ys, strict=True)):
                ax = abs(v)
                prev = base  # the baseline before this sample
                csum += ax
                if not iir:
                    k = count + (i + 1)
                    mean = (base_count + csum) / k
                    if k <= n_switch and mean == mean:  # (a NaN mean ends the mean, as NaN did)
                        base = mean
                    else:
                        iir = True
                        z_base = keep_base * base  # seeded from the last mean (or the state)
                if iir:
                    base = z_base + b_base * ax
                    z_base = -(a1_base * base)
                if count + i >= warm:  # armed (np.maximum's NaN propagation kept)
                    snr = abs(y) / (prev if prev >= floor or prev != prev else floor)
                else:
                    snr = 0.0
                was = state
                if snr >= on:
                    state = True
                elif snr < off:
                    state = False
                if state:
                    any_on = True
                    if not was:  # an excursion starts: its polarity tells the event
                        if first < 0:
                            first = i
                        if y < 0.0:
                            onset[j] = True
                        else:
                            removal[j] = True
                if snr > top or i == 0 or snr != snr:  # = np.max (a NaN stays)
                    top = snr
            signal_end[j], base_end[j], act_end[j] = y, base, state
            peak[j], fired[j] = top, any_on
            if first >= 0:
                event[j] = t_first + dt * first
        self._signal = np.array(signal_end)
        self._baseline = np.array(base_end)
        self._count = self._count + n_s
        self._active = np.array(act_end, dtype=bool)
        return PiezoBatchResult(
            pad_names=self.pad_names,
            t_end=t_first + dt * (n_s - 1),
            snr_peak=np.array(peak),
            active=self._active.copy(),
            fired=np.array(fired, dtype=bool),
            onset=np.array(onset, dtype=bool),
            removal=np.array(removal, dtype=bool),
            event_time=np.array(event),
            baseline=self._baseline.copy(),
        )

    def _empty(self, t: float) -> PiezoBatchResult:
        n = len(self.pad_names)
        z = np.zeros(n, dtype=bool)
        return PiezoBatchResult(self.pad_names, t, np.zeros(n), self._active.copy(), z, z.copy(),
                                z.copy(), np.full(n, np.nan), self._baseline.copy())
