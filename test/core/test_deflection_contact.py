"""Compliant-joint contact (§4.2, Fig. 4.1) and the i-HY tendon deflection model (§6.3)."""

import numpy as np
import pytest

from grasp_nodes.core.deflection_contact import (
    DeflectionContactDetector,
    IhyFingerModel,
    contact_force_from_deflection,
    planar_contact_force,
)
from grasp_nodes.core.errors import ConfigError

pytestmark = pytest.mark.unit

# toy finger joint: distal link inertia and flexure stiffness (not from the thesis)
INERTIA, STIFF, ZETA = 2e-5, 0.1, 0.1
DAMP = 2 * ZETA * np.sqrt(STIFF * INERTIA)
ENC_Q = 2 * np.pi / 2**14  # 14-bit encoder (§6.3)
IHY = {"r_spool_m": 0.01, "r_prox_m": 0.008, "r_dist_m": 0.005, "k_prox_nm_per_rad": 0.1,
       "k_dist_nm_per_rad": 0.3, "prox_length_m": 0.05}


def edge_stream(t_slip, rate=0.5, t_touch=0.5, duration=2.0, physics_dt=1e-4, sample_dt=5e-3):
    """Fig. 4.1: an edge pushes the finger (deflection grows at `rate` rad/s), then it slips
    off at t_slip and the spring-mass joint swings back through free space. Returns the
    200 Hz encoder samples (quantised) of the deflection."""
    th, om = 0.0, 0.0
    times, out = [], []
    every = round(sample_dt / physics_dt)
    for k in range(int(duration / physics_dt)):
        t = k * physics_dt
        acc = (-STIFF * th - DAMP * om) / INERTIA
        om += acc * physics_dt
        th += om * physics_dt
        if t_touch <= t < t_slip:  # the rigid edge is a one-sided constraint
            edge = rate * (t - t_touch)
            if th < edge:
                th, om = edge, rate
        if k % every == 0:
            times.append(t)
            out.append(np.round(th / ENC_Q) * ENC_Q)
    return np.array(times), np.array(out)[:, None]


def run(times, defl, det, block=2):
    states = []
    for k in range(0, len(times), block):
        states.append((times[min(k + block, len(times)) - 1],
                       det.process(times[k:k + block], defl[k:k + block])))
    return states


def test_pressing_contact_detected_by_angle_threshold():
    times, defl = edge_stream(t_slip=10.0, duration=1.5)
    states = run(times, defl, DeflectionContactDetector(["d"]))
    first = next(t for t, s in states if s.in_contact[0])
    print(f"contact from {first:.3f} s (deflection crosses 0.05 rad at 0.600 s)")
    assert first == pytest.approx(0.6, abs=0.011)
    assert all(s.in_contact[0] for t, s in states if t > first)  # quantisation noise tolerated


def test_snap_back_suppressed_by_acceleration_threshold_not_without():
    times, defl = edge_stream(t_slip=1.1)
    with_acc = run(times, defl, DeflectionContactDetector(["d"]))
    without = run(times, defl, DeflectionContactDetector(["d"], use_accel_threshold=False))
    late = 1.1 + 0.01  # allow one 10 ms block for the slip itself
    fp_with = sum(s.in_contact[0] for t, s in with_acc if t > late)
    fp_without = sum(s.in_contact[0] for t, s in without if t > late)
    print(f"after the slip: {fp_with} blocks in contact with the accel threshold, "
          f"{fp_without} without (Fig. 4.1b false positive)")
    assert any(s.in_contact[0] for t, s in with_acc if 0.7 < t < 1.1)
    assert fp_with == 0
    assert fp_without >= 2
    # once settled, a new contact is detected again
    det = DeflectionContactDetector(["d"])
    run(times, defl, det)
    t2, d2 = edge_stream(t_slip=10.0, duration=1.0)
    later = run(t2 + 3.0, d2, det)
    assert any(s.in_contact[0] for _, s in later)


def test_quick_press_that_stops_is_not_taken_for_a_snap_back():
    det = DeflectionContactDetector(["d"])
    times = np.arange(0, 0.5, 0.005)
    defl = np.where(times >= 0.2, 0.1, 0.0)[:, None]  # deflects within one sample, then holds
    states = run(times, defl, det)
    assert all(s.in_contact[0] for t, s in states if t >= 0.21)
    assert not any(s.snapback[0] for _, s in states)


def test_ihy_free_space_has_no_deflection_and_proximal_block_gives_force():
    m = IhyFingerModel.from_params(IHY)
    for tension in np.linspace(0.0, 20.0, 9):  # free space: springs balance the tendon
        tp = tension * IHY["r_prox_m"] / IHY["k_prox_nm_per_rad"]
        td = tension * IHY["r_dist_m"] / IHY["k_dist_nm_per_rad"]
        s = IHY["r_prox_m"] * tp + IHY["r_dist_m"] * td
        assert m.measured_distal(s / IHY["r_spool_m"] * IHY["r_spool_m"], tp) == pytest.approx(td)
        assert m.distal_deflection(s, tp) == pytest.approx(0.0, abs=1e-12)
    # proximal link blocked by an object at x = 30 mm with F = 0.8 N
    F, x, tp = 0.8, 0.03, 0.4
    tension = (IHY["k_prox_nm_per_rad"] * tp + F * x) / IHY["r_prox_m"]
    td = tension * IHY["r_dist_m"] / IHY["k_dist_nm_per_rad"]
    s = IHY["r_prox_m"] * tp + IHY["r_dist_m"] * td
    servo_rad = s / IHY["r_spool_m"]
    delta = m.distal_deflection(m.spool_travel(servo_rad), tp)
    assert delta > 0
    assert m.contact_force(delta, 0, x) == pytest.approx(F, rel=1e-9)


def test_ihy_distal_contact_force_from_statics():
    m = IhyFingerModel.from_params(IHY)
    F, x, tp = 0.5, 0.02, 0.4
    td = 0.0
    for _ in range(100):  # fixed point: moment arm about the proximal joint depends on θd
        hp = x + IHY["prox_length_m"] * np.cos(td)
        tension = (IHY["k_prox_nm_per_rad"] * tp + F * hp) / IHY["r_prox_m"]
        td = (tension * IHY["r_dist_m"] - F * x) / IHY["k_dist_nm_per_rad"]
    s = IHY["r_prox_m"] * tp + IHY["r_dist_m"] * td
    delta = float(m.distal_deflection(s, tp))
    print(f"distal contact 0.5 N at 20 mm: deflection {delta:.4f} rad")
    # here h_p/r_prox > x/r_dist: the proximal joint is pushed back more, the distal curls
    assert delta > 0
    assert m.contact_force(delta, 1, x, td) == pytest.approx(F, rel=1e-6)


def test_slack_tendon_reads_distal_at_rest():
    m = IhyFingerModel.from_params(IHY)
    assert m.measured_distal(0.0, 0.3) == 0.0


def test_force_helpers_solve_jt_f_equals_k_dtheta():
    assert contact_force_from_deflection(0.2, 0.1, 0.04) == pytest.approx(0.5)
    # two joints, contact at (80, 10) mm with F = (0.3, 0.5) N: torques 0.037 and 0.012 N*m
    f = planar_contact_force([[0, 0], [0.05, 0]], [0.37, 0.12], [0.1, 0.1], [0.08, 0.01])
    assert f == pytest.approx([0.3, 0.5], rel=1e-9)
    g = planar_contact_force([[0, 0]], [0.2], [0.1], [0.04, 0.0])  # one joint: min-norm
    assert np.hypot(*g) == pytest.approx(0.5)


def test_bad_parameters_rejected():
    det = DeflectionContactDetector(["d"])
    for bad in (float("nan"), -0.1, 0.0):
        with pytest.raises(ConfigError):
            det.set_param("angle_threshold_rad", bad)
    assert det.angle_threshold_rad == 0.05
    with pytest.raises(ConfigError):
        IhyFingerModel.from_params({"r_prox_m": 0.01})
    with pytest.raises(ConfigError):
        IhyFingerModel.from_params({**IHY, "k_dist_nm_per_rad": -1.0})


# The simulated i-HY finger (sim_bridge/hands/ihy_hand.py, config/hands/ihy.yaml, §6.3): preloaded
# proximal spring on an open stop at q_p = 0, closing stop, extensible tendon zeroed at q_p = 0.
SIM = {"r_spool_m": 0.010, "r_prox_m": 0.010, "r_dist_m": 0.006, "k_prox_nm_per_rad": 0.05,
       "k_dist_nm_per_rad": 0.60, "prox_rest_rad": -0.03 / 0.05, "dist_rest_rad": 0.0,
       "k_tendon_n_per_m": 30000.0, "tendon_zero_prox_rad": 0.0, "prox_open_rad": 0.0,
       "proximal_max": 1.75, "servo_position_unit": "m", "prox_length_m": 0.071}
PRELOAD = 0.03


def sim_statics(s, tip_force=0.0, h_d=0.0, h_p=0.0):
    """Static equilibrium of the simulated finger at spool travel s with an opening force on the
    distal link (moment arms h_p, h_d): returns (q_p, q_d, T), solved for T (monotone)."""
    from scipy.optimize import brentq

    k_t, r_p, r_d = SIM["k_tendon_n_per_m"], SIM["r_prox_m"], SIM["r_dist_m"]

    def joints(t):
        qp = np.clip((r_p * t - PRELOAD - tip_force * h_p) / SIM["k_prox_nm_per_rad"], 0.0,
                     SIM["proximal_max"])
        return qp, (r_d * t - tip_force * h_d) / SIM["k_dist_nm_per_rad"]

    def residual(t):
        qp, qd = joints(t)
        return t - k_t * max(s - r_p * qp - r_d * qd, 0.0)

    t = brentq(residual, 0.0, 1e4, xtol=1e-12) if residual(0.0) < 0 else 0.0
    return (*joints(t), t)


def test_sim_finger_free_close_has_no_deflection_over_the_whole_travel():
    """Free close 0..45 mm of spool (both stops, tendon stretch up to several mm): the
    deflection stays ~0 with the servo load and without it (tension from the proximal spring,
    bounded on the stops). The old model (tendon zero at the spring rest angle, no stretch)
    read more than the 0.05 rad contact threshold here."""
    m = IhyFingerModel.from_params(SIM)
    worst_load = worst_free = 0.0
    for s in np.linspace(0.0, 0.045, 91):
        qp, qd, t = sim_statics(s)
        worst_load = max(worst_load, abs(float(m.distal_deflection(s, qp, t * SIM["r_spool_m"]))))
        worst_free = max(worst_free, abs(float(m.distal_deflection(s, qp))))
        assert float(m.measured_distal(s, qp, t * SIM["r_spool_m"])) == pytest.approx(qd, abs=1e-9)
    print(f"free close: max |deflection| {worst_load:.2e} rad (load), {worst_free:.2e} (no load)")
    assert worst_load < 1e-9 and worst_free < 1e-9


@pytest.mark.parametrize("force,x", [(0.5, 0.02), (2.0, 0.03)])
def test_sim_finger_fingertip_press_deflects_and_force_follows_from_jt_f(force, x):
    """A force on the distal link at x from the flexure, proximal link off its stops: the
    no-load reading passes the 0.05 rad threshold (§4.2) from 0.5 N; both readings give F
    back (J^T F = K Δθ)."""
    m = IhyFingerModel.from_params(SIM)
    h_p = x + SIM["prox_length_m"]  # θd small: cos ~ 1, iterate for the exact moment arm
    for _ in range(50):
        qp, qd, t = sim_statics(0.012, force, x, h_p)
        h_p = x + SIM["prox_length_m"] * np.cos(qd)
    assert 0.0 < qp < SIM["proximal_max"]
    d_load = float(m.distal_deflection(0.012, qp, t * SIM["r_spool_m"]))
    d_free = float(m.distal_deflection(0.012, qp))
    print(f"{force} N at {x * 1000:.0f} mm: deflection {d_load:.3f} rad (load), "
          f"{d_free:.3f} rad (no load)")
    assert d_load == pytest.approx(-force * x / SIM["k_dist_nm_per_rad"], rel=1e-6)
    assert abs(d_free) >= 0.05  # the fusion path (no load) detects it
    assert m.contact_force(d_load, 1, x, qd, load_known=True) == pytest.approx(force, rel=1e-6)
    assert m.contact_force(d_free, 1, x, qd) == pytest.approx(force, rel=1e-6)


def test_on_the_closing_stop_without_load_a_press_is_hidden_but_with_load_it_shows():
    """At the proximal closing stop the stop's reaction is unknown: without the servo load
    the model reads the deflection nearest zero (blind), with the load it sees the press."""
    m = IhyFingerModel.from_params(SIM)
    s, force, x = 0.030, 1.0, 0.03
    qp, _qd, t = sim_statics(s, force, x, x + SIM["prox_length_m"])
    assert qp == SIM["proximal_max"]
    assert float(m.distal_deflection(s, qp)) == pytest.approx(0.0, abs=1e-9)
    d = float(m.distal_deflection(s, qp, t * SIM["r_spool_m"]))
    assert d == pytest.approx(-force * x / SIM["k_dist_nm_per_rad"], rel=1e-6)


@pytest.mark.parametrize("k_tendon", [float("inf"), 2000.0])
def test_scalar_forms_equal_the_array_methods_bit_for_bit(k_tendon):
    """The *_scalar forms (the estimator's per-sample path, issue #17) give the bits of
    spool_travel, tension_bounds and distal_reading: random readings on and off both stops,
    with and without load, slack and taut tendons."""
    params = {**IHY, "k_tendon_n_per_m": k_tendon, "prox_open_rad": -0.1, "proximal_max": 1.2,
              "prox_rest_rad": -0.3, "dist_rest_rad": 0.05, "servo_zero_rad": 0.2}
    m = IhyFingerModel.from_params(params)
    rng = np.random.default_rng(int(min(k_tendon, 99.0)))

    def bits(x):
        return np.asarray(x, dtype=float).tobytes()

    for _ in range(3000):
        tp = float(rng.choice([-0.1, -0.09, 1.2, 1.19, 0.0])) if rng.random() < 0.2 \
            else float(rng.uniform(-0.2, 1.3))
        pos = float(rng.uniform(-1.0, 6.0))
        load = None if rng.random() < 0.5 else float(rng.choice([0.0, -0.0, -0.01,
                                                                  rng.uniform(0, 0.2)]))
        spool = m.spool_travel_scalar(pos)
        assert bits(spool) == bits(m.spool_travel(pos))
        if rng.random() < 0.1:  # exactly taut or slack at zero tension
            spool = m.r_prox_m * (tp - m.tendon_zero_prox_rad)
        lo, hi = m.tension_bounds_scalar(tp, load)
        want_lo, want_hi = m.tension_bounds(tp, load)
        assert bits(lo) == bits(want_lo) and bits(hi) == bits(want_hi)
        got = m.distal_reading_scalar(spool, tp, load)
        want = m.distal_reading(spool, tp, load)
        assert bits(got[0]) == bits(want[0]) and bits(got[1]) == bits(want[1])
