"""sim_bridge.judge's record of what holds a success: the distance of the object's centre of
mass from the contacts' convex hull (plan view), which tells an enclosing grasp from an edge
pinch (§5.4.3, Fig. 5.9 b, d)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim_bridge.judge import hull_distance

pytestmark = pytest.mark.unit

ROLL_CORE_M, ROLL_OUTER_M = 0.038, 0.0575  # config/objects.yaml tape_roll


def _polar(r: float, deg: float) -> list[float]:
    return [r * math.cos(math.radians(deg)), r * math.sin(math.radians(deg))]


def test_three_fingers_round_the_roll_enclose_its_centre():
    pts = np.array([_polar(ROLL_OUTER_M, a) for a in (0, 120, 240)])
    assert hull_distance(pts, np.zeros(2)) == 0.0


def test_an_edge_pinch_of_the_wall_is_a_core_radius_away():
    """A finger on the core and one on the outside, on one radius: the COM is the core radius
    from the segment between them, whatever the radius' direction."""
    for deg in (0, 37, 200):
        pts = np.array([_polar(ROLL_CORE_M, deg), _polar(ROLL_OUTER_M, deg)])
        assert hull_distance(pts, np.zeros(2)) == pytest.approx(ROLL_CORE_M)


def test_two_antipodal_contacts_pass_through_the_centre_and_collinear_ones_are_a_segment():
    pts = np.array([_polar(0.03, 10), _polar(0.03, 190)])
    assert hull_distance(pts, np.zeros(2)) == pytest.approx(0.0, abs=1e-12)
    line = np.array([[0.0, 0.01], [0.01, 0.01], [0.02, 0.01], [0.03, 0.01]])
    assert hull_distance(line, np.array([0.015, 0.0])) == pytest.approx(0.01)
    assert hull_distance(line, np.array([0.04, 0.01])) == pytest.approx(0.01)
    assert hull_distance(np.array([[0.01, 0.0]]), np.zeros(2)) == pytest.approx(0.01)


@given(st.lists(st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1)), min_size=3, max_size=8),
       st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)))
def test_the_distance_is_never_more_than_to_the_nearest_contact(points, q):
    pts, q = np.array(points), np.array(q)
    d = hull_distance(pts, q)
    assert 0.0 <= d <= np.min(np.linalg.norm(pts - q, axis=1)) + 1e-12
    assert hull_distance(pts, pts.mean(axis=0)) == pytest.approx(0.0, abs=1e-9)
