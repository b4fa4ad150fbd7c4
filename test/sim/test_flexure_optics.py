"""Raw optical flexure sensor models (thesis §3.2, §3.3.2): monotonic response, noise, units."""

import dataclasses

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError
from sim_bridge.sensors.flexure_optics import (
    FibreFlexureModel,
    FibreParams,
    PhototransistorFlexureModel,
    PhototransistorParams,
)

pytestmark = pytest.mark.unit
DEG = np.pi / 180


def nominal(params):
    """The same design with every manufacturing spread set to zero."""
    zero = {f.name: 0.0 for f in dataclasses.fields(params) if f.name.endswith("_sd")}
    zero.update({k: 0.0 for k in ("pos_sd_m", "tip_offset_sd_m") if hasattr(params, k)})
    zero.update({k: 0.0 for k in ("pt_angle_sd_rad", "ambient_sd_v") if hasattr(params, k)})
    return dataclasses.replace(params, **zero)


def strictly_monotonic(v: np.ndarray) -> bool:
    dv = np.diff(v, axis=0)
    return bool(np.all([np.all(dv[:, k] > 0) or np.all(dv[:, k] < 0) for k in range(v.shape[1])]))


def photo_monotonic(m: PhototransistorFlexureModel) -> bool:
    r = m.working_range_deg
    fx = np.linspace(*r["flexion"], 71) * DEG
    tw = np.linspace(*r["twist"], 31) * DEG
    for lat in (r["lateral"][0], 0.0, r["lateral"][1]):
        for t in (r["twist"][0], 0.0, r["twist"][1]):
            th = np.stack([fx, np.full_like(fx, lat * DEG), np.full_like(fx, t * DEG)], 1)
            if not strictly_monotonic(m.expected_batch(th)):
                return False
        for f in (r["flexion"][0], 30.0, r["flexion"][1]):
            th = np.stack([np.full_like(tw, f * DEG), np.full_like(tw, lat * DEG), tw], 1)
            if not strictly_monotonic(m.expected_batch(th)):
                return False
    return True


def fibre_monotonic(m: FibreFlexureModel) -> bool:
    r = m.working_range_deg
    fx = np.linspace(*r["flexion"], 61) * DEG
    tw = np.linspace(*r["twist"], 51) * DEG
    for t in (r["twist"][0], 0.0, r["twist"][1]):
        kz = np.full_like(fx, t * DEG)
        if not strictly_monotonic(m.expected_batch(np.stack([fx, kz, fx, kz], 1))):
            return False
    for f in (r["flexion"][0], 0.0, r["flexion"][1]):
        kx = np.full_like(tw, f * DEG)
        if not strictly_monotonic(m.expected_batch(np.stack([kx, tw, kx, tw], 1))):
            return False
    return True


def test_phototransistor_nominal_unit_monotonic_and_about_1v_swing():
    m = PhototransistorFlexureModel(nominal(PhototransistorParams()), np.random.default_rng(0))
    assert photo_monotonic(m)
    fx = np.linspace(-5, 65, 50) * DEG
    v = m.expected_batch(np.stack([fx, 0 * fx, 0 * fx], 1))
    swing = np.ptp(v, axis=0)
    print("flexion swing per PT [V]:", swing.round(3))
    assert 0.2 < swing.max() < 2.0  # §3.2.1: "approximately 1 volt response"
    # the two PTs of a pair move in opposite directions as the LED moves between them
    assert np.sign(v[-1, 0] - v[0, 0]) != np.sign(v[-1, 1] - v[0, 1])
    assert np.all(v > 0.0) and np.all(v < m.params.vcc)


def test_phototransistor_most_manufactured_units_monotonic():
    units = [PhototransistorFlexureModel(rng=np.random.default_rng(s)) for s in range(20)]
    ok = [photo_monotonic(m) for m in units]
    print(f"monotonic phototransistor units: {sum(ok)}/20")
    assert sum(ok) >= 17


def test_phototransistor_lateral_and_twist_are_nearly_parallel_in_volts():
    """The optical reason the sweeps' lateral/twist errors exceed Table 3.1's: over Table
    3.1's box the sensitivity columns d(volts)/d(lateral) and d(volts)/d(twist) are nearly
    parallel, so the smallest singular value is a tenth of the noise per degree and one
    sample pins flexion to < 1.5° but lateral and twist only to several degrees (noise-limited
    SD, Cramér-Rao of the local linear model). Measured on 20 units x 25 poses: column angle
    median 9.9° (p90 19°), SD median flexion 0.81°, lateral 5.5°, twist 8.8°."""
    angles, sds = [], []
    for seed in range(6):
        m = PhototransistorFlexureModel(rng=np.random.default_rng(seed))
        noise = np.hypot(m.params.noise_v, m.params.vcc / 2**m.params.adc_bits / np.sqrt(12))
        for th in np.random.default_rng(100 + seed).uniform([-4, -2, -11], [61, 10, 15], (10, 3)):
            J = m.sensitivity(th * DEG) * DEG  # V/deg
            lat, tw = (J[:, k] / np.linalg.norm(J[:, k]) for k in (1, 2))
            angles.append(np.degrees(np.arccos(abs(lat @ tw))))
            sds.append(np.sqrt(np.diag(noise**2 * np.linalg.inv(J.T @ J))))
    sd = np.median(sds, axis=0)
    print(f"lateral-twist column angle median {np.median(angles):.1f} deg, "
          f"noise-limited SD (flexion, lateral, twist) {sd.round(2)} deg")
    assert np.median(angles) < 15.0
    assert sd[0] < 1.5 and sd[1] > 3.0 and sd[2] > 3.0
    with pytest.raises(ConfigError):
        m.sensitivity(np.array([np.nan, 0.0, 0.0]))


def test_fibre_units_monotonic_and_twist_splits_the_pairs():
    assert fibre_monotonic(FibreFlexureModel(nominal(FibreParams()), np.random.default_rng(0)))
    ok = [fibre_monotonic(FibreFlexureModel(rng=np.random.default_rng(s))) for s in range(20)]
    print(f"monotonic fibre units: {sum(ok)}/20")
    assert sum(ok) >= 17
    m = FibreFlexureModel(nominal(FibreParams()), np.random.default_rng(0))
    v = m.expected_batch(np.radians([[0, 20, 0, 20], [20, 0, 20, 0]]))
    a = (v[:, 0::2] - v[:, 1::2]) / (v[:, 0::2] + v[:, 1::2])
    # eq. 3.4: flexion moves both pairs of an end the same way, twist moves them oppositely
    assert np.sign(a[0, 0]) == -np.sign(a[0, 1])
    assert np.sign(a[1, 0]) == np.sign(a[1, 1])


def test_fibre_ratio_cancels_intensity_variation():
    m = FibreFlexureModel(nominal(FibreParams()), np.random.default_rng(0))
    d = np.radians([[10.0, 5.0, 12.0, 3.0]])
    v0 = m.expected_batch(d)
    m.gain = m.gain * 1.25  # a 25 % brighter LED / better fibre (§3.3.2: cancelled to 1st order)
    v1 = m.expected_batch(d)
    a0 = (v0[:, 0::2] - v0[:, 1::2]) / (v0[:, 0::2] + v0[:, 1::2])
    a1 = (v1[:, 0::2] - v1[:, 1::2]) / (v1[:, 0::2] + v1[:, 1::2])
    assert np.min(v1 / v0) > 1.1
    assert np.max(np.abs(a1 - a0)) < 0.03


@pytest.mark.parametrize("cls", [PhototransistorFlexureModel, FibreFlexureModel])
def test_noise_level_and_seeding(cls):
    m = cls(rng=np.random.default_rng(5))
    x = np.radians([20.0, 2.0, 5.0]) if cls is PhototransistorFlexureModel else np.radians(
        [10.0, 5.0, 8.0, 4.0]
    )
    batch = np.tile(x, (4000, 1))
    v = m.sample_batch(batch)
    assert v.shape == (4000, cls.n_channels)
    sd = v.std(axis=0)
    print(cls.__name__, "noise sd [mV]:", (sd * 1e3).round(2), "set", m.params.noise_v * 1e3)
    # Gaussian noise plus 10-bit quantisation (LSB/sqrt(12) adds ~1.4 mV at 5 V, 0.9 at 3.3 V)
    assert np.all(sd > 0.8 * m.params.noise_v) and np.all(sd < 1.6 * m.params.noise_v)
    np.testing.assert_allclose(v.mean(axis=0), m.expected_batch(x[None])[0], atol=2e-3)
    assert m.sample(x).shape == (cls.n_channels,)
    assert m.rate_hz == 1000.0
    # per-unit variation: same seed same unit, other seed another unit
    a = cls(rng=np.random.default_rng(7)).expected_batch(x[None])
    b = cls(rng=np.random.default_rng(7)).expected_batch(x[None])
    c = cls(rng=np.random.default_rng(8)).expected_batch(x[None])
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.01
    with pytest.raises(ConfigError):
        m.sample_batch(np.full((2, x.size), np.nan))
    with pytest.raises(ConfigError):
        m.sample_batch(np.zeros((2, x.size + 1)))


def test_phototransistor_pose_input_matches_euler_input():
    m = PhototransistorFlexureModel(rng=np.random.default_rng(3))
    from grasp_nodes.core.flexure_kinematics import (
        constant_rate_pose,
        euler_xyz_to_matrix,
        matrix_to_rotvec,
    )

    th = np.radians([[30.0, 3.0, -8.0]])
    R, p = constant_rate_pose(matrix_to_rotvec(euler_xyz_to_matrix(th)), m.joint_length_m)
    np.testing.assert_allclose(m.expected_from_pose(R, p), m.expected_batch(th))
    # the sensor sees translation too: same orientation, distal end shifted -> other voltages
    shifted = m.expected_from_pose(R, p + np.array([0.0, 0.001, 0.0]))
    assert np.max(np.abs(shifted - m.expected_batch(th))) > 0.01


def test_fibre_segment_helper():
    seg = np.radians(np.tile([5.0, 0.0, 2.0], (4, 1)))
    d = FibreFlexureModel.deformation_from_segments(seg)
    np.testing.assert_allclose(d, np.radians([20.0, 8.0, 20.0, 8.0]))
    m = FibreFlexureModel(rng=np.random.default_rng(0))
    assert m.sample(d).shape == (8,)
