"""Fig. 4.3(a): a sharp corner the finger pad rolls over narrows to the node holding it (§4.3.3:
"sharp points can be narrowed to a single voxel"); nothing the finger passed is CONTACT."""

from __future__ import annotations

import numpy as np
import pytest

from core.sweep_harness import Trial, box_sdf, touch_and_roll
from grasp_nodes.core.space_sweeper import (
    CONTACT,
    LOCATED,
    POSSIBLE_CONTACT,
    FingerModel,
    SpaceSweeper,
)
from grasp_nodes.core.space_sweeper.finger_geometry import classify_cells

pytestmark = pytest.mark.unit

FINGER = FingerModel()  # proximal 60 mm, distal 50 mm, 5 mm radius capsules
Q_REST = (0.0, np.radians(40.0))
CENTRE, HALF = np.array([0.0003, 0.0007]), np.array([0.030, 0.020])  # off the 1 mm grid
BLOCK = box_sdf(CENTRE, HALF)  # the 60 x 40 mm block of §4.3.4
SIGNS = ((1, 1), (-1, 1), (-1, -1), (1, -1))
# finger leaning so that the distal pad, not the tip, meets the corner and rolls over it
PAD_TILTS = np.radians([-90.0, -110.0, -130.0])


def nodes_meeting_at(point, sweeper) -> int:
    """Minimum cells whose closed box contains the point: 2 per axis on a grid line, else 1."""
    rel = (np.asarray(point) - sweeper.tree.volume_min) / sweeper.min_node_size
    on_line = np.abs(rel - np.round(rel)) < 1e-9
    return int(np.prod(np.where(on_line, 2, 1)))


@pytest.fixture(scope="module")
def corner_run():
    """Pad touches rolled over each corner of the block, at 1 mm; the sets each corner opened."""
    sw = SpaceSweeper(2, [-0.12, -0.12], [0.12, 0.12], min_node_size=0.001)
    trial = Trial(sw, FINGER, BLOCK, Q_REST)
    opened = {}
    for sign in SIGNS:
        corner = CENTRE + np.array(sign) * HALF
        first = len(sw.contact_sets())
        for tilt in PAD_TILTS:
            touch_and_roll(trial, corner, np.array(sign, float), tilt)
        opened[sign] = [s for s in sw.contact_sets()[first:] if s.n_nodes]
    return trial, opened


@pytest.mark.parametrize("sign", SIGNS)
def test_corner_narrows_to_the_nodes_holding_it(corner_run, sign):
    trial, opened = corner_run
    sw = trial.sweeper
    corner = CENTRE + np.array(sign) * HALF
    sets = opened[sign]
    assert sets  # every pad touch on the corner registered a contact
    for s in sets:
        cells = sw._member_centres(s.id)
        gap = np.max(np.abs(cells - corner), axis=1) - sw.min_node_size / 2  # > 0: misses it
        print(f"\ncorner {sign}: set {s.id} {s.status}, {s.n_nodes} node(s), farthest "
              f"{np.max(np.linalg.norm(cells - corner, axis=1)) * 1e3:.2f} mm from the corner")
        assert s.status == LOCATED
        assert np.all(gap <= 1e-12)  # every node contains or touches the true corner
        assert s.n_nodes <= nodes_meeting_at(corner, sw)


def test_nothing_the_finger_passed_is_contact(corner_run):
    trial, _ = corner_run
    centres, sizes, states = trial.sweeper.leaves()
    for st in (CONTACT, POSSIBLE_CONTACT):
        m = np.flatnonzero(states == st)
        for pose in trial.true_poses:
            assert not classify_cells(pose, centres[m], sizes[m] / 2)[0].any()
    m = states == CONTACT
    assert m.any() and np.all(BLOCK(centres[m]) >= -sizes[m])  # not deeper inside than a node
