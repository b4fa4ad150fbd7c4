"""sim_bridge.judge's record of what holds a success: the sides of the grasp from the hand
description, and an edge pinch (one side only) told from a hold across the palm."""

import pytest

from grasp_nodes.core.hand_description import hand_info
from sim_bridge.judge import grasp_sides, holds_across_palm

pytestmark = pytest.mark.unit


def test_the_ihy_grasp_has_the_preshape_pair_opposite_the_thumb():
    info = hand_info("ihy")
    pair = frozenset(info.params["preshape_fingers"])
    assert grasp_sides(info) == (pair, frozenset(info.fingers) - pair)


def test_an_edge_pinch_is_not_across_the_palm_and_a_thumb_hold_is():
    info = hand_info("ihy")
    a, b = sorted(info.params["preshape_fingers"])
    (thumb,) = sorted(set(info.fingers) - {a, b})
    assert holds_across_palm(info, (f"{a}_distal", f"{b}_distal")) is False
    assert holds_across_palm(info, (f"{a}_distal", f"{thumb}_proximal")) is True
    assert holds_across_palm(info, (f"{thumb}_distal",)) is False


def test_a_hand_without_preshape_fingers_names_no_sides():
    info = hand_info("sdm")
    assert grasp_sides(info) is None and holds_across_palm(info, ("f0_distal",)) is None
