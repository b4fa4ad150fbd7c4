"""BarometerTaxelModel: static, spread, quantised, drifting pressure (§5.3)."""

import numpy as np
import pytest

from sim_bridge.sensors.barometer import RANGE_PA, BarometerTaxelModel

pytestmark = pytest.mark.unit
TAXELS = [(f"f0_proximal_{i}", "f0_proximal", 0.005 + 0.01 * i) for i in range(5)] + [
    (f"f0_distal_{i}", "f0_distal", 0.01 + 0.01 * i) for i in range(3)
]


def model(**kw):
    kw.setdefault("rng", np.random.default_rng(0))
    return BarometerTaxelModel(TAXELS, **kw)


def test_static_load_reads_at_the_right_taxel_and_spreads_3_to_5_mm():
    m = model(noise_n=0.0, quantization_pa=0.0, drift_n_per_sqrt_s=0.0)
    rest = m.sample({})
    p = m.sample({"f0_proximal": [(0.025, 0.3)]})
    f = (p - rest) * m.newton_per_pa
    print("taxel forces (N):", np.round(f, 4))
    assert np.argmax(f) == 2 and f[2] == pytest.approx(0.3, rel=1e-6)
    assert f[1] == pytest.approx(f[3]) and f[1] < 0.05 * f[2]  # 10 mm away: mostly gone
    assert np.all(f[5:] == 0.0)  # other link untouched
    half = m.true_forces({"f0_proximal": [(0.025 + 0.004, 1.0)]})[2]
    assert half == pytest.approx(np.exp(-0.5), rel=1e-9)  # 1/e^0.5 at spread_m (4 mm)
    # held static load keeps reading (no high-pass, unlike the piezofilm)
    for _ in range(100):
        p = m.sample({"f0_proximal": [(0.025, 0.3)]})
    assert (p[2] - rest[2]) * m.newton_per_pa == pytest.approx(0.3, rel=1e-6)


def test_quantised_noisy_readings_with_atmospheric_offset():
    m = model()
    p = np.array([m.sample({}) for _ in range(2000)])
    assert np.allclose(np.round(p / 150.0) * 150.0, p)  # 0.15 kPa resolution (§5.3)
    assert np.all(np.abs(p.mean(axis=0) - 101_325) < 3000)
    sd_n = (p - p.mean(axis=0)).std() * m.newton_per_pa
    print(f"noise incl. quantisation {sd_n * 1000:.1f} mN (thesis §5.3: sensitivity < 10 mN)")
    assert 0.004 < sd_n < 0.01


def test_offsets_drift_like_a_random_walk():
    many = [(f"t{i}", "l", 0.0) for i in range(300)]
    m = BarometerTaxelModel(many, noise_n=0.0, quantization_pa=0.0,
                            drift_n_per_sqrt_s=0.001, rng=np.random.default_rng(1))
    first = m.sample({})
    for _ in range(99):
        m.sample({})
    after_1s = (m.sample({}) - first) * m.newton_per_pa
    for _ in range(2899):
        m.sample({})
    after_30s = (m.sample({}) - first) * m.newton_per_pa
    ratio = after_30s.std() / after_1s.std()
    print(f"drift sd 1 s {after_1s.std() * 1e3:.2f} mN, 30 s {after_30s.std() * 1e3:.2f} mN")
    assert ratio == pytest.approx(np.sqrt(30), rel=0.25)  # grows like sqrt(t)


def test_saturates_at_sensor_range():
    m = model(noise_n=0.0)
    p = m.sample({"f0_distal": [(0.02, 1e4)]})
    assert p[6] == RANGE_PA[1]


def test_drawing_noise_ahead_gives_the_same_readings():
    """The world's model draws its noise in blocks (draw_ahead, issue #17): reading for reading
    the same numbers as drawing each sample's when it is taken, with and without contacts."""
    many = TAXELS + [(f"f1_distal_{i}", "f1_distal", 0.004 * i) for i in range(4)]
    ahead = BarometerTaxelModel(many, rng=np.random.default_rng(7), draw_ahead=True)
    each = BarometerTaxelModel(many, rng=np.random.default_rng(7))
    rng = np.random.default_rng(1)
    for k in range(700):
        contacts = {} if k % 3 == 0 else {
            "f0_proximal": [(float(rng.uniform(0.0, 0.05)), float(rng.uniform(-0.2, 3.0)))],
            "f1_distal": [(float(rng.uniform(0.0, 0.02)), float(rng.uniform(0.0, 2.0)))
                          for _ in range(int(rng.integers(0, 4)))]}
        assert ahead.sample(contacts).tobytes() == each.sample(contacts).tobytes()
