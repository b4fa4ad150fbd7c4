"""The URDF (`grasp_nodes.core.urdf`) is the simulated robot (issue #14 part 3).

The URDF is parsed by a parser this package did not write (yourdfpy), its joints compared
with the joints pybullet built, and the link frames of three kinematics - yourdfpy's, core's
`forward_kinematics` (what /tf publishes) and pybullet's - compared at random joint positions.
"""

from __future__ import annotations

import io

import numpy as np
import pybullet as p
import pytest
import yourdfpy

from grasp_nodes.core.urdf import forward_kinematics
from sim_bridge.world import SimConfig, SimWorld

VARIANTS = [("ihy", None, None), ("ihy_stiff", None, None), ("ihy", {"mounting": "side"}, None),
            ("sdm", None, None), ("sdm_stiff", None, None), ("test_finger", None, None),
            ("test_finger_stiff", None, None), ("ihy", None, "ideal")]
PYBULLET_KIND = {p.JOINT_REVOLUTE: "revolute", p.JOINT_PRISMATIC: "prismatic",
                 p.JOINT_FIXED: "fixed"}


@pytest.fixture(scope="module", params=VARIANTS, ids=lambda v: "-".join(str(x) for x in v))
def world(request):
    hand, params, arm = request.param
    with SimWorld(SimConfig.from_yaml()) as w:
        w.load_scene(hand, "none", hand_params=params, arm=arm)
        yield w


def _parsed(world: SimWorld) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(world.robot.to_xml()), build_scene_graph=True,
                              load_meshes=False, build_collision_scene_graph=False)


def _link_frames(world: SimWorld) -> dict[str, np.ndarray]:
    """World 4x4 pose of every URDF link frame of the pybullet multibody."""
    kw = {"physicsClientId": world.client}
    pos, orn = p.getBasePositionAndOrientation(world.body, **kw)
    frames = {world.robot.root: _pose(pos, orn)}
    for j in range(p.getNumJoints(world.body, **kw)):
        name = p.getJointInfo(world.body, j, **kw)[12].decode()
        st = p.getLinkState(world.body, j, computeForwardKinematics=True, **kw)
        frames[name] = _pose(st[4], st[5])
    return frames


def _pose(pos, orn) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
    out[:3, 3] = pos
    return out


@pytest.mark.integration
def test_urdf_parses_and_names_every_link_and_joint(world):
    urdf = _parsed(world)
    model = world.robot
    assert set(urdf.link_map) == {lk.name for lk in model.links}
    assert set(urdf.joint_map) == {j.name for j in model.joints}
    assert urdf.base_link == "arm_base"
    assert set(urdf.actuated_joint_names) == {j.name for j in model.movable_joints}


@pytest.mark.integration
def test_every_urdf_joint_is_the_pybullet_joint(world):
    urdf = _parsed(world)
    kw = {"physicsClientId": world.client}
    seen = set()
    for j in range(p.getNumJoints(world.body, **kw)):
        info = p.getJointInfo(world.body, j, **kw)
        name, kind = info[1].decode(), PYBULLET_KIND[info[2]]
        ours = urdf.joint_map[name]
        seen.add(name)
        assert ours.type == kind, name
        assert ours.child == info[12].decode(), name
        parent = "arm_base" if info[16] < 0 else p.getJointInfo(world.body, info[16],
                                                                **kw)[12].decode()
        assert ours.parent == parent, name
        if kind != "fixed":
            # pybullet gives the axis in the child's inertial frame, the URDF in its link frame
            inertial = p.getDynamicsInfo(world.body, j, **kw)[4]
            axis = np.asarray(p.getMatrixFromQuaternion(inertial)).reshape(3, 3) @ info[13]
            assert np.allclose(ours.axis, axis, atol=1e-6), name
            assert ours.limit.lower == pytest.approx(info[8], abs=1e-9), name
            assert ours.limit.upper == pytest.approx(info[9], abs=1e-9), name
    assert seen == set(urdf.joint_map)  # nothing in the URDF the simulator lacks


@pytest.mark.integration
def test_link_frames_of_three_kinematics_agree(world):
    """yourdfpy FK, core FK (the /tf transforms) and pybullet's link frames: within 1 um."""
    urdf = _parsed(world)
    kw = {"physicsClientId": world.client}
    rng = np.random.default_rng(7)
    index = {p.getJointInfo(world.body, j, **kw)[1].decode(): j
             for j in range(p.getNumJoints(world.body, **kw))}
    for _ in range(3):
        q = {}
        for joint in world.robot.movable_joints:
            q[joint.name] = float(rng.uniform(joint.lower, joint.upper))
            p.resetJointState(world.body, index[joint.name], q[joint.name], 0.0, **kw)
        urdf.update_cfg(q)
        ours = forward_kinematics(world.robot, q)
        sim = _link_frames(world)
        assert set(ours) == set(sim) == set(urdf.link_map)
        for link, pose in sim.items():
            theirs = urdf.get_transform(link, urdf.base_link)
            assert np.allclose(theirs, pose, atol=1e-6), link
            assert np.allclose(ours[link], pose, atol=1e-6), link
