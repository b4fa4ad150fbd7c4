"""Space-sweeping mapper (thesis §4.3): tree, Algorithm 1, Fig. 4.3 behaviour, errors, I/O."""

from __future__ import annotations

import numpy as np
import pytest

from core.sweep_harness import (
    CONTACT_THRESHOLD_RAD,
    Trial,
    box_sdf,
    circle_sdf,
    normal,
    polygon_sdf,
    touch_and_roll,
    trace_outline,
    yaw_base,
)
from grasp_nodes.core.errors import MapError
from grasp_nodes.core.space_sweeper import (
    BOUNDING,
    CONTACT,
    EMPTY,
    LOCATED,
    OPEN,
    POSSIBLE_CONTACT,
    UNEXPLORED,
    FingerModel,
    SpaceSweeper,
)
from grasp_nodes.core.space_sweeper.finger_geometry import classify_cells
from grasp_nodes.core.space_sweeper.metrics import contact_error, state_counts

pytestmark = [pytest.mark.unit, pytest.mark.long(65)]  # the two 2-D thesis runs

VMIN, VMAX = [-0.12, -0.12], [0.12, 0.12]
FINGER = FingerModel()  # proximal 60 mm, distal 50 mm, 5 mm radius capsules
Q_REST = (0.0, np.radians(40.0))
TILT = np.radians(-50.0)
# objects slightly off the grid so that faces do not coincide with node boundaries
BLOCK = box_sdf([0.0003, 0.0007], [0.030, 0.020])  # 60 x 40 mm block
CYLINDER = circle_sdf([0.0003, 0.0007], 0.025)  # 50 mm diameter cylinder
THESIS_ERROR_M = {"block": 0.0009, "cylinder": 0.0005}  # §4.3.4
THESIS_NODES = 3000  # §4.3.4 "approximately 3000 nodes in each experiment"


def run_2d(obj, n_touches=16, noise=False, seed=0) -> Trial:
    trial = Trial(SpaceSweeper(2, VMIN, VMAX), FINGER, obj, Q_REST, noise=noise, seed=seed)
    trace_outline(trial, [0.0, 0.0], n_touches, [TILT])
    return trial


@pytest.fixture(scope="module")
def block_run():
    return run_2d(BLOCK)


@pytest.fixture(scope="module")
def cylinder_run():
    return run_2d(CYLINDER)


def swept_by_any(poses, centres, sizes) -> np.ndarray:
    """Brute force: cells lying inside some finger pose the finger really occupied."""
    hit = np.zeros(len(centres), bool)
    for pose in poses:
        hit |= classify_cells(pose, centres, sizes / 2)[0]
    return hit


# ---- the thesis experiment (§4.3.4, Fig. 4.5) ----------------------------------------------
@pytest.mark.parametrize("name", ["block", "cylinder"])
def test_2d_thesis_experiment_error_and_nodes(name, block_run, cylinder_run):
    trial = block_run if name == "block" else cylinder_run
    obj = BLOCK if name == "block" else CYLINDER
    sw = trial.sweeper
    assert trial.events >= 16  # at least one contact per touch
    sw.finalize()
    err = contact_error(sw, obj)
    counts = state_counts(sw)
    print(f"\n{name}: max error {err.max_m * 1e3:.2f} mm (thesis {THESIS_ERROR_M[name] * 1e3} mm),"
          f" mean {err.mean_m * 1e3:.2f} mm, {err.n_nodes} contact nodes, {counts['nodes']} nodes"
          f" (thesis ~{THESIS_NODES}), {len(sw.contact_locations())} contact sets, counts {counts}")
    assert err.n_nodes > 0
    assert err.max_m <= THESIS_ERROR_M[name]
    assert THESIS_NODES / 10 < counts["nodes"] < THESIS_NODES * 10
    # contact nodes lie all around the outline, not only on one side
    centres, _, states = sw.leaves()
    ang = np.arctan2(*centres[states == CONTACT].T[::-1])
    assert len(np.unique(np.floor((ang + np.pi) / (np.pi / 4)))) == 8


@pytest.mark.parametrize("name", ["block", "cylinder"])
def test_nothing_swept_is_contact_and_contacts_not_inside(name, block_run, cylinder_run):
    trial = block_run if name == "block" else cylinder_run
    obj = BLOCK if name == "block" else CYLINDER
    centres, sizes, states = trial.sweeper.leaves()
    for st in (CONTACT, POSSIBLE_CONTACT):
        m = states == st
        assert not swept_by_any(trial.true_poses, centres[m], sizes[m]).any()
    m = states == CONTACT
    assert np.all(obj(centres[m]) >= -sizes[m])  # never deeper inside than one node
    # and everything EMPTY really is outside the object (its centre at least half a cell out)
    e = states == EMPTY
    assert np.all(obj(centres[e]) > -1e-12)


def test_free_space_query_matches_swept_space(block_run):
    sw = block_run.sweeper
    rng = np.random.default_rng(1)
    pts = rng.uniform(VMIN, VMAX, (4000, 2))
    free = sw.is_free(pts)
    inside_some = np.zeros(len(pts), bool)
    for pose in block_run.true_poses[::7]:
        inside_some |= pose.sdf(pts) < -0.0015  # well inside (deeper than a node diagonal)
    assert free[inside_some].all()
    assert not free[BLOCK(pts) < 0].any()
    assert not sw.is_free([[1.0, 1.0]])[0]  # outside the target volume


# ---- Fig. 4.3: sharp corners vs flat faces with the pad ------------------------------------
def smallest_set(obj, point, n):
    trial = Trial(SpaceSweeper(2, VMIN, VMAX), FINGER, obj, Q_REST)
    touch_and_roll(trial, np.asarray(point), n, TILT)
    sets = [s for s in trial.sweeper.contact_sets() if s.n_nodes]
    return min(sets, key=lambda s: s.n_nodes), sets


def test_sharp_point_narrows_more_closely_than_gentle_curve():
    """Fig. 4.3(a, b): sharp points are narrowed more closely than gentler curves."""
    apex = np.array([0.0003, 0.0207])
    h, half = 0.04, np.radians(15)
    wedge = polygon_sdf([apex + h * np.array([-np.sin(half), -np.cos(half)]),
                         apex + h * np.array([np.sin(half), -np.cos(half)]), apex])
    a = np.radians(-40)  # approach from the side, so the pad crosses the wedge steeply
    point, _ = smallest_set(wedge, apex, [-np.sin(a), np.cos(a)])
    corner, _ = smallest_set(BLOCK, [0.0303, 0.0207], [1.0, 1.0])
    curve, _ = smallest_set(CYLINDER, [0.0003, 0.0257], [0.0, 1.0])
    print(f"\nnodes in the narrowest set: point {point.n_nodes}, 90° corner {corner.n_nodes}, "
          f"r=25 mm curve {curve.n_nodes}")
    assert point.status == LOCATED
    assert point.n_nodes <= corner.n_nodes < curve.n_nodes
    sw = SpaceSweeper(2, VMIN, VMAX)
    assert sw.state_at([apex])[0] == UNEXPLORED  # sanity: the apex node is in the set below
    trial = Trial(sw, FINGER, wedge, Q_REST)
    touch_and_roll(trial, apex, [-np.sin(a), np.cos(a)], TILT)
    assert sw.state_at([apex - [0.0, 1e-5]])[0] == CONTACT
    c = sw._member_centres(point.id)
    assert np.all(np.abs(wedge(c)) - 0.0005 <= 0.001)  # §4.3.4 error within one node


def test_flat_face_traced_with_pad_gives_only_a_bounding_patch():
    """Fig. 4.3(c): the pad lies flush on the face; the finger cannot sweep below it."""
    sw = SpaceSweeper(2, VMIN, VMAX)
    trial = Trial(sw, FINGER, BLOCK, Q_REST)
    top = 0.0207
    heading = -np.pi / 2 + TILT  # finger pointing down, leaning; pad faces the top face
    joint_offset = FINGER.pose([0, 0, heading], Q_REST).links[0].tip
    for x in np.arange(0.02, -0.02, -0.001):  # joint just above the face, stroking along it
        base = np.array([x, top + FINGER.link_radii[1] + 0.0002]) - joint_offset
        assert trial.step(yaw_base(base, heading)) > CONTACT_THRESHOLD_RAD
    assert trial.events == 1
    (s,) = sw.contact_sets()
    assert s.status == OPEN and s.extent > sw.contact_extent_threshold  # never narrowed enough
    assert sw.finalize() == [s.id]
    assert s.status == BOUNDING
    c = sw._member_centres(s.id)
    err = np.abs(BLOCK(c)) - sw.min_node_size / 2
    print(f"\npad on face: {s.n_nodes} nodes, span {s.extent * 1e3:.1f} mm, "
          f"max err {err.max() * 1e3:.2f} mm")
    assert s.n_nodes > 20 and np.median(err) <= 0.0  # a patch along the true face ...
    assert np.all(BLOCK(c) > -sw.min_node_size)  # ... bounding it from outside,
    assert err.max() < 2 * FINGER.link_radii[1]  # within the pad's reach


# ---- Algorithm 1 mechanics -----------------------------------------------------------------
def test_single_pose_refines_only_at_finger_surface():
    sw = SpaceSweeper(2, VMIN, VMAX, merge=False)  # merging would re-coarsen UNEXPLORED cells
    pose = FINGER.pose([0.0, 0.08, -np.pi / 2], Q_REST)
    res = sw.update(pose)
    centres, sizes, states = sw.leaves()
    assert res.new_set is None and res.cells_emptied > 0
    d = pose.sdf(centres)
    u = (np.arange(6) + 0.5) / 6 - 0.5  # 6 x 6 samples per leaf
    offs = np.stack(np.meshgrid(u, u), -1).reshape(-1, 2)
    samples = centres[:, None] + offs[None] * sizes[:, None, None]
    sd = pose.sdf(samples.reshape(-1, 2)).reshape(len(centres), -1)
    straddles = (sd.min(axis=1) < 0) & (sd.max(axis=1) > 0)
    assert np.all(sizes[straddles & (states != EMPTY)] == pytest.approx(0.001))
    assert sizes.max() >= 0.06  # far from the finger the tree stays coarse
    assert np.all(states[d < -sizes] == EMPTY)  # deep inside the finger: swept
    assert np.all(states[d > sizes] == UNEXPLORED)
    # the emptied area equals the finger area to within one node along its outline
    area = np.sum(sizes[states == EMPTY] ** 2)
    l1, l2 = FINGER.link_lengths
    r = FINGER.link_radii[0]
    true_area = 2 * r * (l1 + l2) + np.pi * r**2  # two capsules sharing a joint disc
    perimeter = 2 * (l1 + l2) + 2 * np.pi * r
    assert true_area - perimeter * 0.0015 < area <= true_area


def test_contact_set_narrows_and_becomes_location():
    """A point obstacle: the contact set shrinks as the finger rolls about it (Fig. 4.2)."""
    post = circle_sdf([0.0003, 0.0004], 0.0008)
    trial = Trial(SpaceSweeper(2, VMIN, VMAX), FINGER, post, Q_REST)
    touch_and_roll(trial, np.array([0.0003, 0.0012]), [0.0, 1.0], TILT)
    sets = trial.sweeper.contact_sets()
    assert sets and sets[0].status == LOCATED
    assert sets[0].n_nodes <= 4
    assert np.linalg.norm(sets[0].centroid - [0.0003, 0.0004]) < 0.002


def test_threshold_and_per_link_contact():
    """§4.3.3 l.6: a set under the span threshold is a contact location at once."""
    short = FingerModel(link_lengths=(0.03, 0.02))  # distal forward surface < 40 mm
    pose = short.pose([0.0, 0.05, -np.pi / 2], Q_REST)
    sw = SpaceSweeper(2, VMIN, VMAX)
    res = sw.update(pose, {"distal": True})
    (s,) = sw.contact_sets()
    assert s.status == LOCATED and res.classified == (s.id,) and s.links == ("distal",)
    long_sw = SpaceSweeper(2, VMIN, VMAX)
    long_sw.update(FINGER.pose([0.0, 0.05, -np.pi / 2], Q_REST), ["distal"])
    assert long_sw.contact_sets()[0].status == OPEN
    # contact on the proximal link only: the set lies along the proximal link
    sw2 = SpaceSweeper(2, VMIN, VMAX)
    pose2 = FINGER.pose([0.0, 0.05, -np.pi / 2], Q_REST)
    sw2.update(pose2, {"proximal": True, "distal": False})
    c = sw2._member_centres(sw2.contact_sets()[0].id)
    prox = pose2.links[0]
    assert np.all(prox.sdf(c) < 0.001)
    with pytest.raises(MapError):
        sw2.update(pose2, {"thumb": True})


def test_merge_back_reduces_nodes_without_changing_the_map():
    rng = np.random.default_rng(3)
    maps = []
    for merge in (True, False):
        sw = SpaceSweeper(2, VMIN, VMAX, merge=merge)
        for k in range(120):
            sw.update(FINGER.pose([-0.06 + 0.001 * k, 0.02 * np.sin(k / 15), -1.2],
                                  [0.0, 0.5 + 0.3 * np.sin(k / 9)]), contact=(k % 40 == 5))
        maps.append(sw)
    merged, raw = maps
    print(f"\nleaves merged {merged.tree.n_leaves} vs unmerged {raw.tree.n_leaves}")
    assert merged.tree.n_leaves < 0.5 * raw.tree.n_leaves
    pts = rng.uniform(VMIN, VMAX, (20000, 2))
    assert np.array_equal(merged.state_at(pts), raw.state_at(pts))
    assert merged.memory_bytes() < raw.memory_bytes()
    assert np.array_equal(merged.counts()[2:], raw.counts()[2:])


# ---- errors --------------------------------------------------------------------------------
@pytest.mark.parametrize("args", [
    (2, [0, 0], [0, 0.1], 0.001),  # zero extent
    (2, [0, 0], [-0.1, 0.1], 0.001),  # negative extent
    (2, [0, 0], [0.1, 0.1], 0.0),  # resolution 0
    (2, [0, 0], [0.1, 0.1], -0.001),
    (2, [0, np.nan], [0.1, 0.1], 0.001),
    (2, [0, 0], [0.1, 0.1], np.nan),
    (3, [0, 0], [0.1, 0.1], 0.001),  # wrong number of coordinates
    (4, [0, 0, 0, 0], [1, 1, 1, 1], 0.1),
    (3, [0, 0, 0], [1e3, 1, 1], 1e-6),  # too deep for 63-bit Morton codes
])
def test_bad_volume_raises_map_error(args):
    with pytest.raises(MapError):
        SpaceSweeper(*args)


def test_bad_input_leaves_map_unchanged():
    sw = SpaceSweeper(2, VMIN, VMAX)
    sw.update(FINGER.pose([0.0, 0.05, -np.pi / 2], Q_REST), True)
    before = (sw.tree.codes.copy(), sw.tree.states.copy(), len(sw.contact_sets()))
    for bad in ([0, 0], [-0.1, 0.1]), ([0, 0], [np.nan, 1]):
        with pytest.raises(MapError):
            sw.set_volume(*bad)
    with pytest.raises(MapError):
        sw.set_volume(VMIN, VMAX, min_node_size=0)
    with pytest.raises(MapError):
        FINGER.pose([0.0, np.nan, 0.0], Q_REST)
    with pytest.raises(MapError):
        FINGER.pose([0.0, 0.0, 0.0], [0.1])
    with pytest.raises(MapError):  # a 3D finger in a 2D map
        sw.update(FINGER.pose(np.eye(4), Q_REST))
    with pytest.raises(MapError):
        SpaceSweeper(2, VMIN, VMAX, contact_extent_threshold=-1)
    assert np.array_equal(sw.tree.codes, before[0]) and np.array_equal(sw.tree.states, before[1])
    assert len(sw.contact_sets()) == before[2]
    sw.set_volume([0, 0], [0.05, 0.05], 0.002)
    assert sw.tree.n_leaves == 1 and sw.min_node_size == 0.002 and not sw.contact_sets()
    sw.reset()
    assert sw.counts()[UNEXPLORED] == 1


def test_normal_helper_points_outwards():
    assert np.allclose(normal(BLOCK, [0.0003, 0.03]), [0, 1], atol=1e-6)
