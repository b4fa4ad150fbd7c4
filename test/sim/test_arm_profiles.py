"""Arm profiles: the §5.4.1 Baxter-like imperfections vs the ideal (WAM-like) arm."""

from __future__ import annotations

import logging

import numpy as np
import pybullet as p
import pytest

from grasp_nodes.core.errors import CommandError, ConfigError
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd
from sim_bridge.arm import ArmParams, validate_arm_cmd
from sim_bridge.world import SimConfig, SimWorld

PAYLOAD_KG = 1.5  # §5.4.2: water bottle, mass approximately 1.5 kg


def _hold_with_payload(arm: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Move to a target, then add an uncompensated payload to the palm; return errors."""
    w = SimWorld(SimConfig.from_yaml(arm=arm))
    try:
        w.load_scene("sdm", "none", "fixed", seed=0, arm_start=(0.0, -0.2, 0.2, 0.0))
        target = np.array([0.05, -0.15, 0.2, 0.0])
        for k in range(150):
            w.step_control_tick(ControlCmd(k, ArmCmd("position", target, 0.05)))
        unloaded = w.ground_truth.arm_pose() - target
        palm = w.hand.link_index["palm"]
        mass = p.getDynamicsInfo(w.body, palm, physicsClientId=w.client)[0]
        p.changeDynamics(w.body, palm, mass=mass + PAYLOAD_KG, physicsClientId=w.client)
        for k in range(200):
            w.step_control_tick(ControlCmd(150 + k, ArmCmd("hold")))
        loaded = w.ground_truth.arm_pose() - target
        belief = w.arm.measured_pose() - target
        return unloaded, loaded, belief
    finally:
        w.close()


@pytest.mark.integration
def test_baxter_errors_are_several_cm_under_load_z_worst():
    _, loaded, belief = _hold_with_payload("baxter")
    print(f"baxter true error under 1.5 kg: {np.round(loaded[:3] * 1e3, 1)} mm")
    assert 0.02 < -loaded[2] < 0.08  # sags several cm (§5.4.1)
    assert abs(loaded[2]) > 3 * max(abs(loaded[0]), abs(loaded[1]))  # z worst
    # the calibration offset: the arm believes it is elsewhere than it is
    assert np.abs(belief[:3] - loaded[:3]).max() > 0.004


@pytest.mark.integration
def test_ideal_arm_holds_position_under_the_same_load():
    unloaded, loaded, belief = _hold_with_payload("wam")
    assert np.abs(unloaded[:3]).max() < 0.001
    assert np.abs(loaded[:3]).max() < 0.001  # integral action + stiff servo (§2.4 PID)
    np.testing.assert_allclose(belief, loaded, atol=1e-12)  # no offset


@pytest.mark.unit
def test_arm_command_validation():
    with pytest.raises(CommandError):
        validate_arm_cmd(ArmCmd("position", np.array([0.0, np.inf, 0.0, 0.0])))
    with pytest.raises(CommandError):
        validate_arm_cmd(ArmCmd("position", None))
    with pytest.raises(CommandError):
        validate_arm_cmd(ArmCmd("position", np.zeros(3)))
    with pytest.raises(CommandError):
        validate_arm_cmd(ArmCmd("fly"))
    with pytest.raises(CommandError):
        validate_arm_cmd(ArmCmd("hold", max_speed=float("nan")))
    validate_arm_cmd(ArmCmd("position", np.zeros(4), 0.1))


@pytest.mark.unit
def test_arm_params_from_config():
    cfg = SimConfig.from_yaml()
    assert set(cfg.arm_profiles) >= {"wam", "baxter"}
    wam = cfg.arm_params()
    assert wam.arrive_tol_m == 0.001  # §2.4
    assert sum(wam.link_masses_kg) >= 3.0  # several kg of moving mass (§2.6)
    with pytest.raises(ConfigError):
        ArmParams.from_dict("x", {"kp": [1.0, 2.0]})
    with pytest.raises(ConfigError):
        ArmParams.from_dict("x", {"no_such_key": 1})
    with pytest.raises(ConfigError):
        SimConfig.from_yaml(arm="no_such_arm").arm_params()


@pytest.mark.integration
def test_target_beyond_workspace_is_clamped_with_warning(caplog):
    w = SimWorld(SimConfig.from_yaml())
    try:
        w.load_scene("sdm", "none", "fixed", seed=0)
        with caplog.at_level(logging.WARNING, logger="sim_bridge.arm"):
            w.step_control_tick(ControlCmd(0, ArmCmd("position", np.array([5.0, 0, 0.1, 0]))))
        assert "clamped" in caplog.text
        assert w.arm.goal[0] == pytest.approx(w.arm.p.workspace_hi[0])
    finally:
        w.close()


@pytest.mark.integration
def test_a_clamp_repeated_every_tick_is_warned_once_per_scene(caplog):
    """Issue 18: a guarded move re-sends a moving goal beyond the workspace every tick (and a
    too-fast speed with it): one line per cause per scene, again after a reset."""
    w = SimWorld(SimConfig.from_yaml())
    try:
        w.load_scene("sdm", "none", "fixed", seed=0)
        fast = 10 * w.arm.p.max_speed
        with caplog.at_level(logging.WARNING, logger="sim_bridge.arm"):
            for tick in range(5):
                target = np.array([5.0 + 0.01 * tick, 0, 0.1, 0])
                w.step_control_tick(ControlCmd(tick, ArmCmd("position", target, max_speed=fast)))
            assert caplog.text.count("beyond workspace") == 1
            assert caplog.text.count("above limit") == 1
            w.reset()
            w.step_control_tick(ControlCmd(0, ArmCmd("position", np.array([5.0, 0, 0.1, 0]))))
            assert caplog.text.count("beyond workspace") == 2
    finally:
        w.close()


@pytest.mark.unit
def test_stop_deceleration_is_validated():
    """stop_decel_m_s2: 0 = ideal freeze, > 0 = braking stop; negative or non-finite refused."""
    assert ArmParams.from_dict("w", {"stop_decel_m_s2": 0.0}).stop_decel_m_s2 == 0.0
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ConfigError):
            ArmParams.from_dict("w", {"stop_decel_m_s2": bad})
