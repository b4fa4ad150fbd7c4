"""IhyDeflectionEstimator: which hands it serves, and readings only once both streams exist."""

import numpy as np
import pytest

from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import JointSample, SensorBatch
from grasp_nodes.core.ihy_deflection import IhyDeflectionEstimator

pytestmark = pytest.mark.unit


def _sample(names, t, pos, effort=None):
    return JointSample(tuple(names), t, np.asarray(pos, float),
                       None if effort is None else np.asarray(effort, float))


def test_serves_the_tendon_hand_only():
    assert IhyDeflectionEstimator.applies_to(hand_info("ihy"))
    assert not IhyDeflectionEstimator.applies_to(hand_info("sdm"))


def test_no_reading_until_servo_and_encoder_both_report_then_finite():
    hand = hand_info("ihy")
    est = IhyDeflectionEstimator(hand)
    assert est.fingers == tuple(hand.fingers)
    enc = _sample(hand.encoder_joints, 0.005, np.zeros(len(hand.encoder_joints)))
    times, names, d = est.deflections(SensorBatch(tick=0, t=0.005, encoders=[enc]))
    assert times.tolist() == [0.005]
    assert names == est.fingers and d.shape == (1, len(names)) and np.isnan(d).all()
    servo = _sample(hand.actuators, 0.01, np.zeros(len(hand.actuators)))
    enc2 = _sample(hand.encoder_joints, 0.01, np.zeros(len(hand.encoder_joints)))
    _, _, d = est.deflections(SensorBatch(tick=1, t=0.01, encoders=[enc2], servos=[servo]))
    assert np.isfinite(d).all()


def test_a_nan_encoder_value_gives_nan_for_that_finger_only():
    hand = hand_info("ihy")
    est = IhyDeflectionEstimator(hand)
    servo = _sample(hand.actuators, 0.0, np.zeros(len(hand.actuators)))
    pos = np.zeros(len(hand.encoder_joints))
    pos[0] = np.nan
    enc = _sample(hand.encoder_joints, 0.005, pos)
    _, names, d = est.deflections(SensorBatch(tick=0, t=0.005, encoders=[enc], servos=[servo]))
    bad = [i for i, f in enumerate(names) if hand.encoder_joints[0].startswith(f)]
    assert bad and np.isnan(d[0, bad]).all()
    assert np.isfinite(np.delete(d[0], bad)).all()


def test_a_free_close_starting_from_rest_reads_no_deflection_between_servo_samples():
    """Servo (20 Hz) and encoder (200 Hz) are taken at one instant: at the start of a close the
    last two servo samples have no slope yet while the encoder already moves, and a servo
    position extrapolated to the encoder time read -0.05 rad (session 10: 8 of 60 pinch closes
    stopped on it)."""
    from grasp_nodes.core.deflection_contact import IhyFingerModel

    hand = hand_info("ihy")
    prox = {lk.finger: lk for lk in hand.links if lk.index == 0}
    models = {f: IhyFingerModel.from_params(hand.params, prox[f].length_m) for f in hand.fingers}

    def free_servo(m: IhyFingerModel, theta: float) -> float:
        """Servo position of a free finger (off its stops) at proximal angle theta."""
        tension = m.k_prox_nm_per_rad * (theta - m.prox_rest_rad) / m.r_prox_m
        spool = (m.r_prox_m * (theta - m.tendon_zero_prox_rad) + tension / m.k_tendon_n_per_m
                 + m.r_dist_m ** 2 * tension / m.k_dist_nm_per_rad)
        if m.servo_position_unit == "m":
            return spool
        return spool / m.r_spool_m + m.servo_zero_rad

    theta0, rate, t_go = 0.3, 1.8, 0.05  # rad, rad/s (0.036 rad per 20 ms), close starts (s)

    def theta(t: float) -> float:
        return theta0 + rate * max(0.0, t - t_go)

    est = IhyDeflectionEstimator(hand)
    worst = 0.0
    for k in range(1, 31):  # 5 ms encoder ticks up to 0.15 s; servo samples every 50 ms
        t = 0.005 * k
        enc = _sample(hand.encoder_joints, t, [theta(t)] * len(hand.encoder_joints))
        servos = []
        if k % 10 == 0 or k == 1:
            ts = 0.0 if k == 1 else t
            servos = [_sample(hand.actuators, ts,
                              [free_servo(models[f], theta(ts)) for f in hand.fingers])]
        _, _, d = est.deflections(SensorBatch(tick=k, t=t, encoders=[enc], servos=servos))
        if t > 0.05 + 1e-9:
            worst = max(worst, float(np.nanmax(np.abs(d))))
    assert worst < 0.011  # the free-close bound of ihy_common's module doc (threshold 0.05)
