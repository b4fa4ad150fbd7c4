"""The simulated bodies agree with the hand description the nodes read (issue #12 part 1).

`grasp_nodes.core.hand_description` derives links, pads, taxels and lengths from
config/hands/<hand>.yaml without the simulator; `sim_bridge.hands` builds the pybullet bodies
from the same file with its own URDF code. Here the built multibody is measured (link frames,
collision boxes, the channels the world publishes) and compared with the description.
"""

from __future__ import annotations

import itertools

import numpy as np
import pybullet as p
import pytest

from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import ControlCmd
from sim_bridge.world import SimConfig, SimWorld

HANDS = ("sdm", "sdm_stiff", "ihy", "ihy_stiff", "test_finger", "test_finger_stiff")
TOL = 1e-9


def _frame(world: SimWorld, link: str) -> tuple[np.ndarray, np.ndarray]:
    """URDF link frame of ``link``: world position and rotation matrix."""
    st = p.getLinkState(world.body, world.hand.link_index[link], computeForwardKinematics=True,
                        physicsClientId=world.client)
    return np.asarray(st[4]), np.asarray(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)


def _box_extents(world: SimWorld, link: str, axis: np.ndarray) -> list[tuple[float, float]]:
    """[(start, end)] of each collision box of ``link`` along ``axis`` in its URDF link frame."""
    li = world.hand.link_index[link]
    inertial = np.asarray(p.getLinkState(world.body, li, physicsClientId=world.client)[2])
    spans = []
    for shape in p.getCollisionShapeData(world.body, li, physicsClientId=world.client):
        assert shape[2] == p.GEOM_BOX
        centre = (inertial + np.asarray(shape[5])) @ axis
        half = (np.asarray(shape[3]) @ np.abs(axis)) / 2.0
        spans.append((float(centre - half), float(centre + half)))
    return spans


@pytest.fixture(scope="module", params=HANDS)
def built(request):
    with SimWorld(SimConfig()) as world:
        world.load_scene(request.param, "none")
        batch = world.step_control_tick(ControlCmd(tick=0))
        yield request.param, world, batch


@pytest.mark.integration
def test_links_pads_and_taxels_of_the_bodies_are_the_description(built):
    name, world, batch = built
    info = hand_info(name)
    assert world.hand.info() == info
    by_finger: dict[str, list] = {}
    for lk in info.links:
        assert lk.name in world.hand.link_index, f"{lk.name} is not a body of {name}"
        if lk.finger:
            by_finger.setdefault(lk.finger, []).append(lk)
        axis = world.hand.link_axis(lk.name)
        spans = _box_extents(world, lk.name, axis)
        if lk.length_m > 0:  # the link's far end along its axis is its length
            assert max(end for _, end in spans) == pytest.approx(lk.length_m, abs=TOL), lk.name
        if lk.taxels:  # the taxel strip covers one box of the link exactly
            pos = np.asarray(lk.taxel_positions_m)
            pitch = pos[1] - pos[0]
            strip = (pos[0] - pitch / 2, pos[-1] + pitch / 2)
            assert any(strip == pytest.approx(span, abs=TOL) for span in spans), lk.name
    for finger, links in by_finger.items():  # a link ends where the next one's joint sits
        links.sort(key=lambda lk: lk.index)
        for lk, nxt in itertools.pairwise(links):
            (a, _), (b, _) = _frame(world, lk.name), _frame(world, nxt.name)
            assert np.linalg.norm(b - a) == pytest.approx(lk.length_m, abs=1e-6), finger
    pads = tuple(lk.piezo_pad for lk in info.links if lk.piezo_pad)
    assert (batch.piezo.names if batch.piezo else ()) == pads
    taxels = tuple(t for lk in info.links for t in lk.taxels)
    assert (batch.taxels.names if batch.taxels else ()) == taxels
    encoders = {e.names for e in batch.encoders}
    assert encoders == ({info.encoder_joints} if info.encoder_joints else set())
    flex = tuple(dict.fromkeys(c.split("/")[0] for c in world.hand.flexure_channels()))
    assert flex == info.flexure_joints
    assert world.hand.palm_normal() == info.params["palm_normal"]
