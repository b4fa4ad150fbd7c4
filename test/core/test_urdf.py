"""grasp_nodes.core.urdf without the simulator: the robot of every described hand, its
checks, and the per-tick pose path (/tf) against the matrix kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_description import known_hands, load_hand_description
from grasp_nodes.core.urdf import (
    ArmGeometry,
    Joint,
    Link,
    RobotModel,
    forward_kinematics,
    quaternion_xyzw,
    robot_model,
    rpy_matrix,
)

pytestmark = pytest.mark.unit
ARM = ArmGeometry("test", (2.0, 1.5, 0.5, 0.5), (-0.6, -0.6, 0.0, -math.pi),
                  (0.6, 0.6, 0.6, math.pi))


def _matrix(xyz, quat) -> np.ndarray:
    x, y, z, w = quat
    out = np.eye(4)
    out[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                   [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                   [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    out[:3, 3] = xyz
    return out


@pytest.mark.parametrize("hand", known_hands())
@pytest.mark.parametrize("stiff", [False, True])
def test_every_hand_is_one_tree_named_as_documented(hand, stiff):
    d = load_hand_description(hand)
    model = robot_model(d, stiff, ARM)
    assert model.root == "arm_base"
    names = {lk.name for lk in model.links}
    assert {"arm_base", "carriage_x", "carriage_y", "carriage_z", "flange"} <= names
    assert ("palm" in names) == (d.model != "test_finger")  # the test finger has no palm
    # every link the nodes know (pads, taxels) is a link of the robot
    assert {lk.name for lk in d.info(stiff).links} <= names
    movable = {j.name for j in model.movable_joints}
    assert {"arm_x", "arm_y", "arm_z", "arm_yaw"} <= movable
    if hand == "ihy":
        flex = {f"{f}_distal_flex" for f in d.fingers} | {f"{f}_distal_twist" for f in d.fingers}
        assert (flex & movable) == (set() if stiff else flex)
    assert model.to_xml().startswith('<?xml version="1.0"?>\n<robot name="')


def test_joint_pose_is_the_matrix_transform():
    """Joint.pose (the per-tick /tf path, plain floats) = Joint.transform (4x4 matrices)."""
    rng = np.random.default_rng(3)
    for kind in ("revolute", "prismatic", "fixed"):
        for _ in range(50):
            axis = tuple(rng.normal(size=3))
            j = Joint("j", kind, "a", "b", xyz=tuple(rng.normal(size=3)),
                      rpy=tuple(rng.uniform(-3, 3, size=3)), axis=axis)
            q = float(rng.uniform(-2, 2))
            xyz, quat = j.pose(q)
            assert np.allclose(_matrix(xyz, quat), j.transform(q), atol=1e-12)


def test_quaternion_of_a_rotation_round_trips():
    rng = np.random.default_rng(4)
    for _ in range(200):
        rot = rpy_matrix(rng.uniform(-3.2, 3.2, size=3))
        quat = quaternion_xyzw(rot)
        assert quat[3] >= 0.0 and math.isclose(np.linalg.norm(quat), 1.0)
        assert np.allclose(_matrix((0, 0, 0), quat)[:3, :3], rot, atol=1e-12)


def test_forward_kinematics_moves_the_flange_with_the_arm_joints():
    model = robot_model(load_hand_description("sdm"), False, ARM)
    q = {j.name: 0.0 for j in model.movable_joints}
    q.update(arm_x=0.1, arm_y=-0.2, arm_z=0.3, arm_yaw=math.pi / 2)
    flange = forward_kinematics(model, q)["flange"]
    assert np.allclose(flange[:3, 3], [0.1, -0.2, 0.3])
    assert np.allclose(flange[:3, :3] @ [1, 0, 0], [0, 1, 0])
    with pytest.raises(KeyError):
        forward_kinematics(model, {"arm_x": 0.0})


def test_malformed_models_are_refused():
    a, b = Link("a", 0.0), Link("b", 1.0)
    with pytest.raises(ConfigError, match="duplicate link"):
        RobotModel("r", (a, a)).validate()
    with pytest.raises(ConfigError, match="unknown links"):
        RobotModel("r", (a, b, Joint("j", "fixed", "a", "c"))).validate()
    with pytest.raises(ConfigError, match="one root"):
        RobotModel("r", (a, b)).validate()
