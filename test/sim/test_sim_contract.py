"""Unit tests of the hand plug-in contract helpers, URDF inertias, and the in-process port."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.errors import CommandError, SpecError
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd
from sim_bridge.hands.base import create_hand, quantize, quantize_floats, split_hand_name
from sim_bridge.urdf_builder import box_inertia, capsule_inertia, cylinder_inertia


@pytest.mark.unit
def test_inertias_of_solids():
    ixx, iyy, izz = box_inertia(12.0, (1.0, 2.0, 3.0))
    assert (ixx, iyy, izz) == pytest.approx((13.0, 10.0, 5.0))
    side, _, axial = cylinder_inertia(2.0, 0.5, 1.0)
    assert axial == pytest.approx(0.25) and side == pytest.approx(2.0 * (0.75 + 1.0) / 12)
    # a capsule with no cylinder part is a sphere: 2/5 m r^2 about every axis
    s, _, a = capsule_inertia(1.0, 0.1, 0.0)
    assert s == pytest.approx(0.4 * 0.01) and a == pytest.approx(0.4 * 0.01)


@pytest.mark.unit
def test_hand_names_and_registry():
    assert split_hand_name("sdm_stiff") == ("sdm", True)
    assert split_hand_name("test_finger") == ("test_finger", False)
    hand = create_hand("sdm_stiff")
    assert hand.stiff and hand.info().name == "sdm_stiff"
    assert len([lk for lk in hand.info().links if lk.piezo_pad]) == 8
    assert hand.info().actuator_mode == "tension"
    with pytest.raises(SpecError):
        create_hand("robotiq")
    with pytest.raises(SpecError):
        create_hand("")
    np.testing.assert_allclose(quantize([0.26, -0.24], 0.1), [0.3, -0.2])
    # the scalar form the sensor samples use (issue #17): the same numbers, bit for bit
    values = np.concatenate([np.arange(-40, 41) * 0.05, [-0.04, 0.04, -0.0, 0.0, 1e-300]])
    assert np.array(quantize_floats(values.tolist(), 0.1)).tobytes() == quantize(
        values, 0.1).tobytes()
    assert quantize_floats([0.1, float("nan")], 0.1) is None


@pytest.mark.unit
def test_hand_command_validation_leaves_state():
    hand = create_hand("sdm")
    hand.set_command(HandCmd("tension", {"tendon": 12.0}))
    for bad in (HandCmd("tension", {"tendon": math.nan}), HandCmd("squeeze", {}),
                HandCmd("tension", {"thumb": 1.0}), HandCmd("tension", {}),
                HandCmd("tension", {"tendon": -2.0}),
                HandCmd("hold", preshape_rad=math.inf)):
        with pytest.raises(CommandError):
            hand.set_command(bad)
        assert hand.setpoint == 12.0 and hand.mode == "tension"
    hand.set_command(HandCmd("tension", {"tendon": 1e6}))  # clamped to the motor limit
    assert hand.setpoint == hand.k["max_tension_n"]


@pytest.mark.integration
def test_sim_port_round_trip():
    from sim_bridge.sim_port import SimHandPort
    from sim_bridge.world import SimConfig, SimWorld

    w = SimWorld(SimConfig.from_yaml())
    try:
        w.load_scene("sdm", "none", "fixed", seed=0, arm_start=(0.0, -0.2, 0.075, 0.0))
        port = SimHandPort(w)
        assert port.hand.name == "sdm" and port.control_period == pytest.approx(0.01)
        assert port.read().tick == 0 and port.now() == 0.0
        port.send(ControlCmd(0, ArmCmd("position", np.array([0.0, -0.19, 0.075, 0.0]), 0.05)))
        for _ in range(5):
            port.advance()
        batch = port.read()
        assert batch.tick == 5 and port.now() == pytest.approx(0.05)
        assert batch.arm_pose[1] > -0.2  # moving towards the target
        with pytest.raises(CommandError):
            port.send(ControlCmd(5, ArmCmd("position", np.array([0.0, math.nan, 0.0, 0.0]))))
        assert w.arm.goal[1] == pytest.approx(-0.19)
    finally:
        w.close()
