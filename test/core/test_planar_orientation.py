"""Requested orientations: a finite unit quaternion about z gives its yaw; anything else is
refused with the reason (core.planar_orientation)."""

from __future__ import annotations

import math

import pytest

from grasp_nodes.core.errors import CommandError
from grasp_nodes.core.planar_orientation import planar_yaw

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, math.pi - 1e-9, 3.0])
def test_yaw_quaternions_give_their_yaw(yaw):
    q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    assert planar_yaw(*q, "target") == pytest.approx(yaw)
    assert planar_yaw(*(-v for v in q), "target") == pytest.approx(yaw)  # same rotation


def test_identity_and_hand_typed_values_are_accepted():
    assert planar_yaw(0.0, 0.0, 0.0, 1.0, "target") == 0.0
    assert planar_yaw(0.0, 0.0, 0.7071, 0.7071, "target") == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("q, needle", [
    ((0.0, 0.0, 0.0, 0.0), "norm 0"),
    ((0.0, 0.0, 0.0, 2.0), "norm 2"),
    ((0.0, 0.0, 0.1, 0.9), "not 1"),
    ((math.nan, 0.0, 0.0, 1.0), "finite"),
    ((0.0, 0.0, math.inf, 1.0), "finite"),
    ((math.sin(0.25), 0.0, 0.0, math.cos(0.25)), "tilts 28.6 deg"),  # roll 0.5 rad
    ((0.0, 1.0, 0.0, 0.0), "tilts 180"),  # upside down
])
def test_bad_quaternions_are_refused(q, needle):
    with pytest.raises(CommandError, match=needle):
        planar_yaw(*q, "target orientation")
