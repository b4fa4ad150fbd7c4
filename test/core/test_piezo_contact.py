"""§2.2 piezo SNR pipeline fed by the piezofilm sensor model."""

import math

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.first_order_filter import first_order_iir
from grasp_nodes.core.hand_port import SampleBatch
from grasp_nodes.core.piezo_contact import PiezoBatchResult, PiezoContactDetector, lowpass_alpha
from sim_bridge.sensors.piezo_film import PiezoFilmModel

pytestmark = pytest.mark.unit
DT = 1e-3
BATCH = 10  # one 10 ms control tick of 1 kHz samples (docs/design.md)


def run(forces, detector=None, seed=0, pads=("p0",)):
    """Force profile [n, pads] -> film model -> detector, batch by batch; returns results."""
    model = PiezoFilmModel(list(pads), rng=np.random.default_rng(seed))
    det = detector or PiezoContactDetector(pads)
    volts = model.sample_batch(forces)
    out = []
    for k in range(0, len(volts), BATCH):
        out.append(det.process(SampleBatch(tuple(pads), k * DT, DT, volts[k:k + BATCH])))
    return det, out


def events(results, pad=0):
    on = [r.event_time[pad] for r in results if r.onset[pad]]
    off = [r.event_time[pad] for r in results if r.removal[pad]]
    return on, off


def contact_profile(n=6000, t_on=2.0, t_off=4.0, force=0.5, rise_s=0.005):
    t = np.arange(n) * DT
    f = force * (np.clip((t - t_on) / rise_s, 0, 1) - np.clip((t - t_off) / rise_s, 0, 1))
    return f[:, None]


def test_alpha_is_first_order_lowpass():
    assert lowpass_alpha(0.1, 1e-3) == pytest.approx(1 - math.exp(-2 * math.pi * 1e-4))


def test_onset_and_release_transients_and_nothing_while_held():
    _, res = run(contact_profile())
    on, off = events(res)
    print(f"onset events at {on}, removal events at {off}")
    assert len(on) == 1 and on[0] == pytest.approx(2.0, abs=0.01)
    assert len(off) == 1 and off[0] == pytest.approx(4.0, abs=0.01)
    held = [r for r in res if 2.2 <= r.t_end <= 3.95]
    assert not any(r.fired[0] for r in held)  # a held static load gives nothing (§2.2)


def test_slow_soft_press_is_near_noise_floor():
    t = np.arange(6000) * DT
    f = (0.5 * np.clip((t - 1.0) / 2.0, 0, 1))[:, None]  # 0.5 N over 2 s (§2.6)
    _, res = run(f, seed=2)
    peak = max(r.snr_peak[0] for r in res[200:])
    print(f"slow press: peak snr {peak:.2f} (threshold 7)")
    assert not any(r.onset[0] or r.removal[0] for r in res)
    assert peak < 7.0


def test_noise_only_minutes_give_no_contact():
    minutes, pads = 3.0, ("a", "b", "c", "d")
    n = int(minutes * 60 / DT)
    det, res = run(np.zeros((n, len(pads))), seed=11, pads=pads)
    n_events = sum(int(r.onset.sum() + r.removal.sum()) for r in res)
    rate = n_events / (minutes * len(pads))
    peak = max(float(r.snr_peak.max()) for r in res[100:])
    print(f"noise only: {n_events} events in {minutes} min x {len(pads)} pads "
          f"-> {rate:.3f} false positives / pad-minute; max snr {peak:.2f}")
    assert n_events == 0
    assert np.allclose(det.baseline, 0.015 * 1.38 * math.sqrt(2 / math.pi), rtol=0.1)


def test_polarity_onset_negative_removal_positive():
    f = contact_profile(n=3000, t_on=1.0, t_off=2.0, force=0.3)
    _, res = run(f, seed=4)
    kinds = [("onset" if r.onset[0] else "removal") for r in res if r.onset[0] or r.removal[0]]
    assert kinds == ["onset", "removal"]


def test_literal_baseline_inflates_after_contact_gated_does_not():
    f = contact_profile(n=5000, t_on=1.5, t_off=2.0, force=2.0)
    _, res_l = run(f, PiezoContactDetector(("p0",), baseline_mode="literal"), seed=6)
    _, res_g = run(f, PiezoContactDetector(("p0",), baseline_mode="gated"), seed=6)
    base_l = next(r.baseline[0] for r in res_l if r.t_end >= 1.9)
    base_g = next(r.baseline[0] for r in res_g if r.t_end >= 1.9)
    snr_l = max(r.snr_peak[0] for r in res_l if 1.99 < r.t_end < 2.05)
    snr_g = max(r.snr_peak[0] for r in res_g if 1.99 < r.t_end < 2.05)
    print(f"baseline before release: literal {base_l * 1e3:.1f} mV, gated {base_g * 1e3:.1f} mV;"
          f" removal snr literal {snr_l:.0f}, gated {snr_g:.0f}")
    assert base_l > 1.5 * base_g
    assert snr_g > 1.5 * snr_l
    assert events(res_g)[1] and events(res_l)[1]


def test_bad_parameters_rejected_and_old_value_kept():
    det = PiezoContactDetector(("p0",))
    for bad in (float("nan"), -1.0, 0.0, float("inf")):
        with pytest.raises(ConfigError):
            det.set_param("snr_threshold", bad)
    assert det.snr_threshold == 7.0
    with pytest.raises(ConfigError):
        det.set_param("release_ratio", 1.5)
    with pytest.raises(ConfigError):
        det.set_baseline_mode("adaptive")
    assert det.release_ratio == 0.5 and det.baseline_mode == "literal"


def test_state_is_bounded_and_nan_samples_do_not_fire():
    det = PiezoContactDetector(("a", "b"))
    rng = np.random.default_rng(0)
    sizes = None
    for k in range(200):
        data = rng.normal(0, 0.02, size=(10, 2))
        if k == 100:
            data[3, 0] = np.nan
        r = det.process(SampleBatch(("a", "b"), k * 0.01, DT, data))
        assert not r.onset.any() or k < 2
        now = {n: v.size for n, v in vars(det).items() if isinstance(v, np.ndarray)}
        assert sizes is None or now == sizes
        sizes = now


def test_no_false_onsets_at_start_up_on_noise_only():
    """Fresh detectors on noise-only pads: the 0.1 Hz baseline starts as a running mean
    (unbiased) and arms after warmup_samples, so start-up noise does not fire (was 46 false
    events in 300 x 3 s x 8 pads with the first-batch initialisation)."""
    pads = tuple(f"p{i}" for i in range(8))
    false_events = 0
    for seed in range(60):
        model = PiezoFilmModel(list(pads), rng=np.random.default_rng(seed))
        volts = model.sample_batch(np.zeros((1500, 8)))
        det = PiezoContactDetector(pads)
        for k in range(0, 1500, BATCH):
            r = det.process(SampleBatch(pads, k * DT, DT, volts[k:k + BATCH]))
            false_events += int(r.onset.sum() + r.removal.sum())
    print(f"false events over 60 fresh starts x 1.5 s x 8 pads: {false_events}")
    assert false_events == 0
    # the old behaviour for comparison: baseline frozen near the first batch's mean |x|
    det = PiezoContactDetector(pads, warmup_samples=0)
    det.process(SampleBatch(pads, 0.0, DT, np.zeros((1, 8))))
    assert np.all(det.baseline == pytest.approx(0.0, abs=1e-3))  # running mean of |0|


def test_baseline_warm_up_is_the_running_mean_then_iir():
    det = PiezoContactDetector(("p0",))
    x = np.abs(np.random.default_rng(1).normal(0, 0.02, (200, 1)))
    for k in range(0, 200, BATCH):
        det.process(SampleBatch(("p0",), k * DT, DT, x[k:k + BATCH]))
    assert det.baseline[0] == pytest.approx(float(np.mean(x)), rel=1e-9)
    with pytest.raises(ConfigError):
        PiezoContactDetector(("p0",), warmup_samples=-1)
    early = PiezoContactDetector(("p0",))
    big = np.zeros((BATCH, 1))
    big[5] = -1.0  # a huge transient inside the warm-up: not an event (not armed yet)
    assert not early.process(SampleBatch(("p0",), 0.0, DT, big)).onset[0]


class _ArrayLiteral(PiezoContactDetector):
    """The literal pipeline in its array form (the code before issue #17's scalar pass), the
    spec the scalar pass must equal bit for bit."""

    def process(self, batch):
        x = self._columns(batch)
        x = np.where(np.isfinite(x), x, 0.0)
        n_s = x.shape[0]
        dt = float(batch.period)
        if n_s == 0:
            return self._empty(batch.t_first)
        self._baseline = np.where(np.isnan(self._baseline), 0.0, self._baseline)
        a_sig = lowpass_alpha(self.signal_cutoff_hz, dt)
        signal, _ = first_order_iir(a_sig, a_sig - 1.0, x,
                                    zi=((1.0 - a_sig) * self._signal)[np.newaxis, :])
        self._signal = signal[-1].copy()
        a_base = lowpass_alpha(self.baseline_cutoff_hz, dt)
        on = self.snr_threshold
        off = self.snr_threshold * self.release_ratio
        prev = self._literal_baseline(np.abs(x), a_base)
        snr = np.abs(signal) / np.maximum(prev, self.min_baseline_v)
        armed = (self._count[np.newaxis, :] - n_s + np.arange(n_s)[:, np.newaxis]
                 >= self.warmup_samples)
        snr = np.where(armed, snr, 0.0)
        active = self._schmitt(snr, on, off)
        starts = active & ~np.vstack([self._active[np.newaxis, :], active[:-1]])
        self._active = active[-1].copy()
        neg = signal < 0.0
        first = np.argmax(starts, axis=0)
        t = batch.t_first + dt * first
        return PiezoBatchResult(
            pad_names=self.pad_names, t_end=batch.t_first + dt * (n_s - 1),
            snr_peak=np.max(snr, axis=0), active=self._active.copy(),
            fired=np.any(active, axis=0), onset=np.any(starts & neg, axis=0),
            removal=np.any(starts & ~neg, axis=0),
            event_time=np.where(np.any(starts, axis=0), t, np.nan),
            baseline=self._baseline.copy())

    def _literal_baseline(self, ax, a_base):
        n_s = ax.shape[0]
        n_switch = 1.0 / a_base
        k = self._count[np.newaxis, :] + np.arange(1, n_s + 1)[:, np.newaxis]
        mean = (self._baseline * self._count + np.cumsum(ax, axis=0)) / k
        iir, _ = first_order_iir(a_base, a_base - 1.0, ax,
                                 zi=((1.0 - a_base) * self._baseline)[np.newaxis, :])
        if np.all(self._count >= n_switch):
            after = iir
        else:
            after = np.where(k <= n_switch, mean, np.nan)
            for j in np.flatnonzero(np.isnan(after).any(axis=0)):
                i0 = int(np.argmax(np.isnan(after[:, j])))
                seed = after[i0 - 1, j] if i0 > 0 else self._baseline[j]
                rest, _ = first_order_iir(a_base, a_base - 1.0, ax[i0:, j],
                                          zi=[(1.0 - a_base) * seed])
                after[i0:, j] = rest
        prev = np.vstack([self._baseline[np.newaxis, :], after[:-1]])
        self._baseline = after[-1].copy()
        self._count = self._count + n_s
        return prev

    def _schmitt(self, snr, on, off):
        code = np.where(snr >= on, 1, np.where(snr < off, -1, 0))
        idx = np.where(code != 0, np.arange(snr.shape[0])[:, np.newaxis], -1)
        last = np.maximum.accumulate(idx, axis=0)
        picked = np.take_along_axis(code, np.maximum(last, 0), axis=0)
        return np.where(last >= 0, picked > 0, self._active[np.newaxis, :])


@pytest.mark.parametrize("seed", range(6))
def test_scalar_literal_pipeline_equals_the_array_form_bit_for_bit(seed):
    """Random film streams with contacts, dropped samples, odd batch sizes, a reset and a
    baseline cut-off whose 1/alpha switch falls inside a batch, on 8 pads."""
    rng = np.random.default_rng(seed)
    pads = tuple(f"p{i}" for i in range(8))
    kw = {"snr_threshold": float(rng.uniform(2.0, 9.0)),
          "baseline_cutoff_hz": float(rng.choice([0.1, 3.0, 7.3])),
          "release_ratio": float(rng.uniform(0.2, 0.9)),
          "warmup_samples": int(rng.integers(0, 150))}
    model = PiezoFilmModel(list(pads), rng=np.random.default_rng(seed + 100))
    forces = np.zeros((3000, 8))
    for _ in range(30):  # steps and ramps of contact force on random pads
        j, t0, n = int(rng.integers(8)), int(rng.integers(3000)), int(rng.integers(1, 400))
        forces[t0:t0 + n, j] += rng.uniform(0.05, 3.0)
    volts = model.sample_batch(forces)
    volts[rng.random(volts.shape) < 0.01] = np.nan
    volts[rng.random(volts.shape) < 0.01] = 0.0
    new, ref = PiezoContactDetector(pads, **kw), _ArrayLiteral(pads, **kw)
    k = 0
    while k < len(volts):
        n = int(rng.integers(0, 23))
        if rng.random() < 0.01:
            new.reset()
            ref.reset()
        b = SampleBatch(pads, k * DT, DT, volts[k:k + n])
        a, r = new.process(b), ref.process(b)
        for f in ("snr_peak", "active", "fired", "onset", "removal", "event_time", "baseline"):
            ga, gr = getattr(a, f), getattr(r, f)
            assert ga.dtype == gr.dtype and ga.tobytes() == gr.tobytes(), (k, f)
        assert a.t_end == r.t_end
        for f in ("_signal", "_baseline", "_count", "_active"):
            assert getattr(new, f).tobytes() == getattr(ref, f).tobytes(), (k, f)
        k += n
