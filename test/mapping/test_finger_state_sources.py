"""The mapper's finger pose reads the ch. 3 flexure sensors where a hand has them (§4.3.2 "joint
sensors and a kinematic model"; §3.4; Fig. 3.13), the proximal encoder first, and §4.3.4's
test finger keeps its tracker stand-in (the encoder). No simulation, no ROS graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import JointSample, SensorBatch
from grasp_nodes.core.space_sweeper.finger_state import finger_pose_from_batch, kinematics_for

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("hand, sources", [
    ("test_finger", (None, "tf_joint")),
    ("sdm", ("f0_proximal_joint", "f0_distal_joint")),  # §3.2 phototransistor on every joint
    ("sdm_stiff", ("f0_proximal_joint", None)),  # the locked distal joint has no sensor
    ("ihy", ("f0_proximal", "f0_distal_flex")),  # 14-bit encoder (§6.3), fibre (§3.3)
    ("ihy_stiff", ("f0_proximal", None)),
])
def test_joint_sources(hand, sources):
    assert kinematics_for(hand_info(hand)).joint_sources == sources


def _batch(samples) -> SensorBatch:
    return SensorBatch(0, 0.0, encoders=list(samples), arm_pose=np.array([0.0, 0.0, 0.05, 0.0]))


def test_calibrated_flexure_angle_moves_the_mapped_distal_link():
    """An SDM tick with calibrated angles (as /hand/joint_angles, merged by map_tick) turns the
    mapped links by those angles from rest, in the closing sense; without them the links stay
    at rest."""
    kin = kinematics_for(hand_info("sdm"))
    rest_pose, q0 = finger_pose_from_batch(_batch([]), kin)
    assert np.allclose(q0, kin.rest_angles)
    cal = JointSample(("f0_proximal_joint", "f0_distal_joint"), 0.0, np.array([0.1, 0.4]))
    pose, q = finger_pose_from_batch(_batch([cal]), kin)
    assert q == pytest.approx(np.add(kin.rest_angles, (-0.1, -0.4)))
    # the distal box's axis turned by the sum of both joints' flexions, clockwise: f0 sits on
    # the palm's -x side, where closing turns the tip towards x = 0 (the URDF's axis -z)
    a0, a1 = rest_pose.links[1].rotation[:2, 0], pose.links[1].rotation[:2, 0]
    turned = math.atan2(a0[0] * a1[1] - a0[1] * a1[0], float(a0 @ a1))
    assert turned == pytest.approx(-0.5, abs=1e-9)


@pytest.mark.integration
def test_sdm_mapped_links_lie_where_the_simulated_links_are():
    """The mapped f0 links (joint-axis signs and rest angles per palm side, from the URDF)
    coincide in the plane with the simulator's links at the same joint angles."""
    import pybullet as p

    from sim_bridge.world import SimConfig, SimWorld

    world = SimWorld(SimConfig.from_yaml(arm="wam"))
    try:
        world.load_scene("sdm", None, "fixed", seed=1)
        hand, kw = world.hand, {"physicsClientId": world.client}
        kin = kinematics_for(hand.info())
        for qp, qd in ((0.0, 0.0), (0.3, 0.4), (-0.2, 0.6)):
            p.resetJointState(world.body, hand.joint_index["f0_proximal_joint"], qp, **kw)
            p.resetJointState(world.body, hand.joint_index["f0_distal_joint"], qd, **kw)
            palm = p.getLinkState(world.body, hand.link_index["palm"], **kw)
            yaw = p.getEulerFromQuaternion(palm[5])[2]
            cal = JointSample(("f0_proximal_joint", "f0_distal_joint"), 0.0, np.array([qp, qd]))
            batch = SensorBatch(0, 0.0, encoders=[cal],
                                arm_pose=np.array([palm[4][0], palm[4][1], palm[4][2], yaw]))
            pose, _ = finger_pose_from_batch(batch, kin)
            for box in pose.links:
                st = p.getLinkState(world.body, hand.link_index[box.name],
                                    computeForwardKinematics=1, **kw)
                along = np.array(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)[:2, 1]
                assert box.origin == pytest.approx(np.array(st[4][:2]), abs=1e-4), box.name
                assert box.rotation[:, 0] == pytest.approx(along, abs=1e-4), (box.name, qp, qd)
    finally:
        world.close()
