"""PiezoFilmModel: high-pass film physics with the §2.2 figures."""

import numpy as np
import pytest

from sim_bridge.sensors.piezo_film import PiezoFilmModel

pytestmark = pytest.mark.unit


def _model(noise=0.0, seed=1, pads=("p0",)):
    return PiezoFilmModel(list(pads), noise_n_rms=noise, rng=np.random.default_rng(seed))


def test_fast_step_reads_sensitivity_negative_at_loading_positive_at_release():
    m = _model()
    f = np.zeros((400, 1))
    f[100:300] = 1.0  # 1 N step, applied and removed within one 1 ms sample (§2.2: <10 ms)
    v = m.sample_batch(f)[:, 0]
    print(f"onset peak {v.min():.3f} V, release peak {v.max():.3f} V (thesis §2.2: 1.38 V/N)")
    assert v[100] == pytest.approx(-1.38, rel=1e-6)
    assert np.argmin(v) == 100 and np.argmax(v) == 300
    assert v.max() > 1.0  # positive peak at removal (Fig. 2.2)


def test_held_static_load_decays_to_nothing():
    m = _model()
    f = np.full((1000, 1), 2.0)  # 2 N applied at t=0 and held for 1 s
    v = m.sample_batch(f)[:, 0]
    assert abs(v[0]) > 2.0
    assert np.all(np.abs(v[200:]) < 0.01 * abs(v[0]))  # no static response (§2.2)


def test_noise_floor_is_0015_n_rms():
    m = _model(noise=0.015, seed=3)
    v = m.sample_batch(np.zeros((20000, 1)))[:, 0]
    rms_n = np.sqrt(np.mean(v**2)) / 1.38
    print(f"noise {rms_n * 1000:.2f} mN RMS (thesis §2.2: 15 mN)")
    assert rms_n == pytest.approx(0.015, rel=0.05)


def test_slow_press_gives_signal_below_noise():
    m = _model()
    t = np.arange(3000) * 1e-3
    f = np.clip(t / 2.0, 0.0, 1.0)[:, None] * 0.5  # 0.5 N over 2 s: slow soft press (§2.6)
    v = m.sample_batch(f)[:, 0]
    expected = 1.38 * m.tau_s * 0.25  # S * tau * dF/dt
    print(f"slow press peak {abs(v).max() * 1000:.2f} mV vs noise {0.015 * 1.38 * 1000:.1f} mV")
    assert abs(v).max() == pytest.approx(expected, rel=0.05)
    assert abs(v).max() < 0.015 * 1.38


def test_sample_and_batch_agree_and_state_carries_over():
    f = np.abs(np.random.default_rng(0).normal(0.0, 0.3, size=(50, 2)))
    a = _model(noise=0.015, seed=5, pads=("a", "b"))
    b = _model(noise=0.015, seed=5, pads=("a", "b"))
    one = np.array([a.sample(row) for row in f])
    halves = np.vstack([b.sample_batch(f[:20]), b.sample_batch(f[20:])])
    np.testing.assert_allclose(one, halves, atol=1e-12)


def test_bad_shapes_rejected():
    m = _model(pads=("a", "b"))
    with pytest.raises(ValueError):
        m.sample_batch(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        PiezoFilmModel(["a"], rate_hz=0.0)


def _array_form(model, forces):
    """The model's batch in its array form (before issue #17's scalar pass): the spec."""
    from grasp_nodes.core.first_order_filter import first_order_iir

    forces = np.maximum(np.nan_to_num(np.asarray(forces, dtype=float), nan=0.0), 0.0)
    steps = np.diff(forces, axis=0, prepend=model._last_force[np.newaxis, :])
    drive = -model.sensitivity_v_per_n * steps
    clean, zf = first_order_iir(1.0, -model._a, drive, zi=(model._a * model._v)[np.newaxis, :])
    model._v = zf[0] / model._a
    model._last_force = forces[-1].copy()
    noise = model.rng.normal(0.0, model.noise_v_rms, size=clean.shape)
    return np.clip(clean + noise, -model.saturation_v, model.saturation_v)


@pytest.mark.parametrize("noise", [0.0, 0.015])
def test_batches_equal_the_array_form_bit_for_bit(noise):
    rng = np.random.default_rng(5)
    pads = [f"p{i}" for i in range(8)]
    new, ref = _model(noise, 9, pads), _model(noise, 9, pads)
    for _ in range(300):
        f = rng.normal(size=(int(rng.integers(1, 15)), 8)) * 10 ** rng.uniform(-3, 2)
        for value, share in ((np.nan, 0.05), (np.inf, 0.02), (-np.inf, 0.02), (0.0, 0.1),
                             (-0.0, 0.05), (1e12, 0.01)):
            f[rng.random(f.shape) < share] = value
        with np.errstate(over="ignore", invalid="ignore"):
            a, b = new.sample_batch(f), _array_form(ref, f)
        assert a.tobytes() == b.tobytes()
        assert new._v.tobytes() == ref._v.tobytes()
        assert new._last_force.tobytes() == ref._last_force.tobytes()
