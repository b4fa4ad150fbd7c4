"""SDM hand in SimWorld: tendon mechanics, differential, mount F/T, lift, determinism, errors."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_nodes.core.errors import CommandError, SpecError
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd
from sim_bridge.sensors.force_torque import median_filter
from sim_bridge.world import SimConfig, SimWorld

pytestmark = pytest.mark.integration

# §2.4 wood block (38 x 89 mm cross-section, wide face to the palm); height/mass as the catalog.
TUBE = "pvc_tube"
BLOCK = "box:x=0.089,y=0.038,z=0.15,mass=0.28"
HOLD = ArmCmd("hold")


@pytest.fixture
def world():
    w = SimWorld(SimConfig.from_yaml())
    try:
        yield w
    finally:
        w.close()


def _angles(w: SimWorld, finger: str) -> tuple[float, float]:
    ja = w.ground_truth.hand_joint_angles()
    return ja[f"{finger}_proximal_joint"], ja[f"{finger}_distal_joint"]


def test_tendon_pull_closes_proximal_first_then_distal(world):
    """A slow spool pull: the base joint closes until its link touches, then the distal bends."""
    # 48 mm tube between the proximal links (30 mm base spacing, hands/sdm.yaml grasper_width_m)
    world.load_scene("sdm", TUBE, "fixed", seed=1, arm_start=(0.0, -0.06, 0.075, 0.0))
    at_contact = None
    for k in range(150):
        spool = min(1e-4 * k, 0.012)  # 10 mm/s spool travel, up to 12 mm
        world.step_control_tick(ControlCmd(k, HOLD, HandCmd("position", {"tendon": spool})))
        if at_contact is None and world.ground_truth.contact_forces()["f0_proximal"] > 0:
            at_contact = _angles(world, "f0")
    assert at_contact is not None, "proximal link never touched the block"
    q1_c, q2_c = at_contact
    q1_end, q2_end = _angles(world, "f0")
    assert q1_c > 0.2  # the base joint did the closing (>11 deg to reach the tube)
    assert q2_c < 0.25 * q1_c  # distal nearly straight while the finger swung in
    assert abs(q1_end - q1_c) < 0.02  # the object blocks the proximal link
    assert q2_end - q2_c > 2.0 * q2_c  # the continuing pull goes into the distal joint


def test_differential_shares_tension_when_one_side_is_blocked(world):
    """Tension mode: blocked fingers stop, the others close exactly as without the block."""
    cmd = HandCmd("tension", {"tendon": 10.0})
    finals = {}
    blocker = "box:x=0.012,y=0.012,z=0.15,px=-0.04,py=0.02"  # in the path of f0 and f1 only
    for label, spec in (("free", "none"), ("blocked", blocker)):
        world.load_scene("sdm", spec, "fixed", seed=2, arm_start=(0.0, -0.03, 0.075, 0.0))
        for k in range(80):
            world.step_control_tick(ControlCmd(k, HOLD, cmd))
        finals[label] = {f: _angles(world, f)[0] for f in ("f0", "f1", "f2", "f3")}
        if label == "blocked":
            forces = world.ground_truth.contact_forces()
            assert forces["f0_proximal"] + forces["f0_distal"] > 0.0
    free, blocked = finals["free"], finals["blocked"]
    for f in ("f2", "f3"):  # unblocked side: same angle as with no object at all
        assert blocked[f] == pytest.approx(free[f], abs=0.02)
    for f in ("f0", "f1"):  # blocked side stopped well short
        assert blocked[f] < free[f] - 0.1
    # free-space equilibrium is T/4 * r1 / k1 (pulley tree splits the tension equally)
    k = world.hand.k
    expected = 10.0 / 4 * k["proximal_pulley_r_m"] / k["proximal_k_nm_per_rad"]
    assert free["f2"] == pytest.approx(expected, rel=0.05)


def test_mount_ft_equals_hand_contact_force(world):
    # hand 15 mm off-centre: the fingers' forces on the block do not balance (§2.6)
    world.load_scene("sdm", BLOCK, "fixed", seed=3, arm_start=(0.015, -0.06, 0.075, 0.0))
    diffs, mags = [], []
    for k in range(60):
        b = world.step_control_tick(ControlCmd(k, HOLD, HandCmd("tension", {"tendon": 30.0})))
        if k >= 30:  # quasi-static grasp
            hand_f = world.ground_truth.hand_object_wrench_force()[:2]
            ft = b.wrench.data[-1, :2]  # mount frame = world axes (yaw 0)
            diffs.append(np.abs(ft - hand_f).max())
            mags.append(np.linalg.norm(hand_f))
    print(f"net hand force {np.mean(mags):.2f} N, median |F/T - hand| {np.median(diffs):.3f} N")
    assert np.mean(mags) > 1.0
    # F/T model: 0.05 N noise, 0.1 N steps (§2.4); contacts resolved per step
    assert np.median(diffs) < 0.2


def test_guarded_stop_after_contact_costs_force(world):
    """§2.6: contact is sensed at a low force, but stopping the arm inertia takes more.

    On the tube, which first meets the proximal links near their base (a short lever on the
    soft base joint); the 89 mm block passes the open fingertips and meets the links 88 % out,
    where they give way."""
    world.load_scene("sdm", TUBE, "fixed", seed=4, arm_start=(0.0, -0.12, 0.075, 0.0))
    target = np.array([0.0, 0.05, 0.075, 0.0])
    threshold_n, peak, stopped_at, planar = 0.5, 0.0, None, []
    for k in range(400):
        cmd = ArmCmd("position", target, 0.05) if stopped_at is None else ArmCmd("stop")
        b = world.step_control_tick(ControlCmd(k, cmd))
        planar.append(b.wrench.data[:, :2])
        f = np.linalg.norm(b.wrench.data[:, :2], axis=1).max()
        if stopped_at is None and f > threshold_n:
            stopped_at = k
        if stopped_at is not None:
            peak = max(peak, f)
            if k > stopped_at + 50:
                break
    assert stopped_at is not None
    filtered = median_filter(np.vstack(planar))  # §2.4: 20-sample median
    print(f"guarded stop at 0.05 m/s: sensed at > {threshold_n} N, peak {peak:.1f} N raw, "
          f"{np.linalg.norm(filtered, axis=1).max():.1f} N after the 20-sample median")
    assert peak > 5 * threshold_n


def _stop_from_cruise(world, speed: float) -> tuple[float, float, float, int, float]:
    """Cruise along +y at `speed`, command a stop; (speed at the stop, overshoot past the
    pose where the stop was commanded, final offset from it, ticks still moving, drift over
    the last 0.5 s)."""
    world.load_scene("sdm", "none", "fixed", seed=5, arm_start=(0.0, -0.2, 0.075, 0.0))
    target = np.array([0.0, 0.2, 0.075, 0.0])
    for k in range(100):  # 1 s: at cruise speed
        world.step_control_tick(ControlCmd(k, ArmCmd("position", target, speed)))
    y_stop = world.arm.measured_pose()[1]
    v_stop = world.arm.velocity()[1]
    peak, still_moving, late = y_stop, 0, None
    for k in range(150):
        b = world.step_control_tick(ControlCmd(100 + k, ArmCmd("stop")))
        peak = max(peak, b.arm_pose[1])
        still_moving += abs(b.arm_velocity[1]) > 0.01 * v_stop
        if k == 99:
            late = world.arm.measured_pose()[1]
    final = world.arm.measured_pose()[1]
    return v_stop, peak - y_stop, final - y_stop, still_moving, final - late


def test_arm_stopping_takes_distance(world):
    """§2.6: "by the time the manipulator was able to be stopped, the applied force rose
    substantially". The wam stop brakes the trajectory at stop_decel_m_s2 (config/sim.yaml):
    from the §2.4 approach speed it runs on v^2 / (2 a) (1.25 mm at 0.05 m/s, 1 m/s^2), then
    holds. The old stop froze the reference at once: 0.14 mm (session 9 measurement)."""
    a = world.config.arm_params("wam").stop_decel_m_s2
    assert a > 0
    for speed in (0.05, 0.1):
        v_stop, overshoot, final, still_moving, drift = _stop_from_cruise(world, speed)
        expected = v_stop**2 / (2 * a)
        print(f"stop from {v_stop:.3f} m/s: overshoot {overshoot * 1e3:.2f} mm "
              f"(v^2/2a {expected * 1e3:.2f} mm), moving for {still_moving} ticks")
        assert v_stop > 0.9 * speed
        # inertia carries it on: the braking's v^2/2a plus the servo's lag (ideal: ~0.6 mm)
        assert 0.7 * expected < overshoot < expected + 0.001
        assert still_moving * world.config.control_period >= 0.7 * v_stop / a  # ... for v/a
        assert abs(final - expected) < 0.001  # it comes to rest where the braking ends
        assert abs(drift) < 1e-4  # and the PID holds it there


def test_ideal_arm_stops_at_once():
    """The ideal profile (stop_decel 0) freezes the reference: the overshoot is only the
    servo's (~5 kg on kp 2000 N/m, kd 180 N s/m: ~0.6 mm from 0.05 m/s), and it returns."""
    w = SimWorld(SimConfig.from_yaml(arm="ideal"))
    try:
        v_stop, overshoot, final, _, _ = _stop_from_cruise(w, 0.05)
        print(f"ideal stop from {v_stop:.3f} m/s: overshoot {overshoot * 1e3:.2f} mm")
        assert 0.0 <= overshoot < 0.001
        assert abs(final) < 0.0005
    finally:
        w.close()


def _piezo_guarded_approach(world, obj: str, speed: float, start_y: float, ticks: int):
    """Guarded approach along +y that stops on the first piezo onset (the real detector);
    returns (y of the first true pad contact, y where the stop was sensed, max y after it,
    peak 20-sample-median planar F/T force in the 0.2 s after it), None where not reached."""
    from grasp_nodes.core.contact_fusion import HandContactDetector
    from grasp_nodes.core.skills.guarded import GuardedMove, onset_on
    from sim_bridge.sim_port import SimHandPort

    world.load_scene("sdm", obj, "fixed", seed=4, arm_start=(0.0, start_y, 0.075, 0.0))
    port = SimHandPort(world)
    detector = HandContactDetector(port.hand)
    move = GuardedMove(np.array([0.0, 0.06, 0.075, 0.0]), speed, onset_on())
    y_touch = sensed = None
    ys, planar = [], []
    for k in range(ticks):
        batch = port.read()
        port.send(ControlCmd(k, move.command(batch, detector.update(batch))))
        port.advance()
        y = float(world.ground_truth.arm_pose()[1])
        ys.append(y)
        planar.append(world.last_batch.wrench.data[:, :2])
        if y_touch is None and max(world.ground_truth.contact_forces().values()) > 0:
            y_touch = y
        if sensed is None and move.status == "contact":
            sensed = k
        if sensed is not None and k >= sensed + 20:
            break
    if sensed is None:
        return y_touch, None, None, None
    med = np.linalg.norm(median_filter(np.vstack(planar)), axis=1)
    return y_touch, ys[sensed], max(ys[sensed:]), float(med[10 * sensed:].max())


def test_sensed_contact_is_followed_by_braking_travel_and_force(world):
    """§2.6: "Contact was able to be sensed at a very low force threshold, but by the time the
    manipulator was able to be stopped, the applied force rose substantially". Tube, 0.05 m/s,
    stopped on the first piezo onset. Session 9 (H2) before the braking stop: 0.14 mm of travel
    after the sensing tick and 1.4 N (the fingers bounced off); with it 1.1 mm and 3.6 N."""
    y_touch, y_sensed, y_max, f_med = _piezo_guarded_approach(world, TUBE, 0.05, -0.12, 400)
    assert y_sensed is not None
    print(f"touch {y_touch * 1e3:.2f} mm, sensed {(y_sensed - y_touch) * 1e3:.2f} mm later, "
          f"ran on {(y_max - y_sensed) * 1e3:.2f} mm, peak planar force {f_med:.1f} N (median)")
    assert y_sensed - y_touch < 0.001  # a fast contact is sensed at once (a sharp transient)
    assert y_max - y_sensed > 0.0007  # the arm runs on into the object ...
    assert f_med > 2.0  # ... and pushes it: more than the fingers' impact alone (1.4 N)


def test_piezo_misses_the_start_of_a_slow_contact(world):
    """§2.6: the film "only measures the derivative of the force in time", so "the hand has a
    tendency to miss slow contacts". The pad force ramps through the compliant finger (soft
    base flexure + urethane pad contact, config/hands/sdm.yaml), and the touch transient
    scales with the approach speed (film peak -5.8 V at 50 mm/s, -0.13 V at 1 mm/s: about the
    SNR threshold, sensed or not by the noise). At 0.5 mm/s (session 9) the first touch is not
    sensed: the onset came 2.3 mm / 5 s later (0.45 N on the pad); at 0.05 m/s at once."""
    fast = _piezo_guarded_approach(world, TUBE, 0.05, -0.034, 200)
    slow = _piezo_guarded_approach(world, TUBE, 0.0005, -0.034, 800)
    for label, (y_touch, y_sensed, _, _) in (("fast", fast), ("slow", slow)):
        late = None if y_sensed is None else (y_sensed - y_touch) * 1e3
        print(f"{label}: first touch at {y_touch * 1e3:.2f} mm, sensed {late} mm later")
    assert fast[1] is not None and fast[1] - fast[0] < 0.001
    assert slow[0] is not None  # the slow approach did touch
    assert slow[1] is None or slow[1] - slow[0] > 0.001


def test_arm_arrives_within_1mm(world):
    world.load_scene("sdm", "none", "fixed", seed=6, arm_start=(0.0, -0.2, 0.075, 0.0))
    target = np.array([0.05, -0.1, 0.1, 0.3])
    arrived_tick = None
    for k in range(300):
        world.step_control_tick(ControlCmd(k, ArmCmd("position", target, 0.05)))
        if arrived_tick is None and world.arm.arrived():
            arrived_tick = k
    assert arrived_tick is not None
    # 0.112 m at 0.05 m/s takes >= 2.2 s: the arm does not teleport
    assert arrived_tick * world.config.control_period > 2.2
    assert np.abs(world.arm.measured_pose()[:3] - target[:3]).max() < 0.001  # §2.4


def test_feed_forward_grasp_lifts_light_object_out_of_mount(world):
    """§2.4 feed-forward: move to the PVC tube, close, lift it out of the mount."""
    world.load_scene("sdm", "pvc_tube", "fixed", seed=7, arm_start=(0.0, -0.2, 0.075, 0.0))
    # §2.4 "zero position": centred, the open hand just touching the tube without deflection
    from grasp_nodes.experiments.trial import plan_trial

    approach = np.array(plan_trial("feed_forward_grasp", "pvc_tube").target)
    for k in range(400):
        world.step_control_tick(ControlCmd(k, ArmCmd("position", approach, 0.05)))
    assert world.arm.arrived()
    volts = []
    for k in range(80):
        b = world.step_control_tick(ControlCmd(k, HOLD, HandCmd("tension", {"tendon": 40.0})))
        volts.append(b.piezo.data)
    volts = np.vstack(volts)
    touched = [k for k, lk in enumerate(b.piezo.names)
               if world.ground_truth.contact_forces()[lk] > 0]
    assert touched  # some pads are loaded ...
    assert volts[:, touched].min() < -10 * 0.015 * 1.38  # ... and saw the loading transient (§2.2)
    lift = approach + np.array([0.0, 0.0, 0.08, 0.0])
    for k in range(200):
        world.step_control_tick(ControlCmd(k, ArmCmd("position", lift, 0.05)))
    assert world.obj.mount.lifted_out()
    assert world.ground_truth.object_held()
    assert world.ground_truth.object_rise_m() > 0.06


def _run_script(w: SimWorld, seed: int | None) -> tuple[np.ndarray, np.ndarray]:
    if seed is None:
        w.reset()
    else:
        w.load_scene("sdm", BLOCK, "fixed", seed=seed, arm_start=(0.0, -0.06, 0.075, 0.0))
    poses, piezo = [], []
    for k in range(40):
        b = w.step_control_tick(ControlCmd(k, ArmCmd("position", np.array([0.01, 0.0, 0.075, 0]),
                                                     0.05), HandCmd("tension", {"tendon": 20.0})))
        poses.append(b.arm_pose)
        piezo.append(b.piezo.data)
    return np.array(poses), np.vstack(piezo)


def test_same_seed_same_trajectory(world):
    p1, z1 = _run_script(world, 11)
    p2, z2 = _run_script(world, 11)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(z1, z2)
    p_reset, z_reset = _run_script(world, None)  # reset() rebuilds the same scene
    np.testing.assert_array_equal(p1, p_reset)
    np.testing.assert_array_equal(z1, z_reset)
    _, z3 = _run_script(world, 12)
    assert not np.array_equal(z1, z3)  # the seed drives the sensor noise


def test_sensor_batch_shapes_and_rates(world):
    world.load_scene("sdm", BLOCK, "fixed", seed=8, arm_start=(0.0, -0.06, 0.075, 0.0))
    batches = [world.step_control_tick(ControlCmd(k)) for k in range(10)]
    b = batches[-1]
    assert b.piezo.data.shape == (10, 8) and b.piezo.period == pytest.approx(0.001)
    assert set(b.piezo.names) == {f"f{i}_{s}" for i in range(4) for s in ("proximal", "distal")}
    assert b.wrench.data.shape == (10, 6)
    assert b.t == pytest.approx(0.1) and b.piezo.times()[-1] == pytest.approx(b.t)
    n_servo = sum(len(x.servos) for x in batches)
    assert n_servo == 2  # 20 Hz over 0.1 s


def test_nan_command_raises_and_leaves_scene_unchanged(world):
    world.load_scene("sdm", BLOCK, "fixed", seed=9, arm_start=(0.0, -0.06, 0.075, 0.0))
    go = ControlCmd(0, ArmCmd("position", np.array([0.0, -0.05, 0.075, 0.0]), 0.05),
                    HandCmd("tension", {"tendon": 5.0}))
    world.step_control_tick(go)
    goal, steps, tension = world.arm.goal.copy(), world.step_count, world.hand.setpoint
    bad_arm = ControlCmd(1, ArmCmd("position", np.array([np.nan, 0, 0.075, 0])),
                         HandCmd("tension", {"tendon": 50.0}))
    bad_hand = ControlCmd(1, ArmCmd("position", np.array([0.1, 0.1, 0.1, 0.0])),
                          HandCmd("tension", {"tendon": float("inf")}))
    for bad in (bad_arm, bad_hand):
        with pytest.raises(CommandError):
            world.step_control_tick(bad)
        assert world.step_count == steps
        np.testing.assert_array_equal(world.arm.goal, goal)
        assert world.hand.setpoint == tension
    with pytest.raises(CommandError):
        world.step_control_tick(ControlCmd(1, HOLD, HandCmd("tension", {"tendon": -1.0})))
    with pytest.raises(CommandError):
        world.step_control_tick(ControlCmd(1, HOLD, HandCmd("tension", {"bogus": 1.0})))


def test_bad_spec_leaves_scene_unchanged(world):
    world.load_scene("sdm", BLOCK, "fixed", seed=10)
    body, scene = world.body, world.scene
    for args in (("no_such_hand", BLOCK), ("sdm", "no_such_object"), ("sdm", "box:x=-1")):
        with pytest.raises(SpecError):
            world.load_scene(*args, mount="fixed", seed=10)
        assert world.body == body and world.scene is scene
    with pytest.raises(SpecError):
        world.load_scene("sdm", BLOCK, mount="glued")
    world.step_control_tick(ControlCmd(0))  # still runs


def test_stiff_variant_locks_distal_joint(world):
    world.load_scene("sdm_stiff", TUBE, "fixed", seed=11, arm_start=(0.0, -0.05, 0.075, 0.0))
    assert world.hand.info().stiff and world.hand.info().name == "sdm_stiff"
    for k in range(60):
        world.step_control_tick(ControlCmd(k, HOLD, HandCmd("tension", {"tendon": 30.0})))
    ja = world.ground_truth.hand_joint_angles()
    assert "f0_distal_joint" not in ja  # locked (fixed joint), same links
    assert ja["f0_proximal_joint"] > 0.2
    assert len(world.hand.info().links) == 9
