"""contact_markers node and its drawing rules (issue #14 part 4): contacts and taxel loads
as visualization_msgs/MarkerArray in the URDF link frames.

The node runs in this process beside a probe that plays the contact detector and the
simulator (/contacts, /hand/taxels, /sim/tick) and reads the markers like RViz would.
"""

from __future__ import annotations

import math

import launch_fixtures
import numpy as np
import pytest
from grasp_interfaces.msg import ContactState, SimTick, TaxelArray
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker, MarkerArray

from grasp_nodes.core.contact_display import (
    DisplayScale,
    TaxelZero,
    contact_size,
    load_colour,
    source_colour,
)
from grasp_nodes.core.contact_fusion import HandContactState, LinkContactState
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import SampleBatch
from grasp_nodes.nodes.contact_markers_node import ContactMarkersNode
from grasp_nodes.nodes.contact_msgs import contact_state_msg
from grasp_nodes.ros_conversions import taxel_msg

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
IHY = hand_info("ihy")
NPP = 0.01 / 150.0  # §5.3: 0.01 N per 0.15 kPa


@pytest.mark.unit
def test_colours_sizes_and_taxel_zero():
    assert source_colour({"piezo"})[:3] == (1.0, 0.0, 0.0)
    assert source_colour({"tactile", "deflection"})[:3] == (0.0, 1.0, 1.0)
    assert source_colour(set())[:3] == (1.0, 1.0, 1.0)
    s = DisplayScale()
    assert contact_size(math.nan, s) == s.min_size_m
    assert contact_size(1.0, s) == pytest.approx(s.min_size_m + s.metres_per_newton)
    assert contact_size(1e6, s) == s.max_size_m
    assert load_colour(0.0, 1.0)[:3] == (0.0, 0.0, 1.0)
    assert load_colour(5.0, 1.0)[:3] == (1.0, 0.0, 0.0)
    zero = TaxelZero()
    assert zero.loads({"a": 101_000.0}, NPP) == {"a": 0.0}
    assert zero.loads({"a": 101_150.0}, NPP)["a"] == pytest.approx(0.01)
    with pytest.raises(ConfigError):
        DisplayScale(min_size_m=0.1, max_size_m=0.01)


@pytest.fixture
def drawn(ros_probe):
    got: dict[str, list[MarkerArray]] = {"contacts": [], "taxels": []}
    node = ros_probe.node
    node.create_subscription(MarkerArray, "/contacts/markers", got["contacts"].append, 10)
    node.create_subscription(MarkerArray, "/hand/taxels/markers", got["taxels"].append, 10)
    pubs = {"contacts": node.create_publisher(ContactState, "/contacts", 10),
            "taxels": node.create_publisher(TaxelArray, "/hand/taxels", 10),
            "tick": node.create_publisher(SimTick, "/sim/tick", 10)}
    markers = ContactMarkersNode(context=ros_probe.context, parameter_overrides=[
        Parameter("hand", value="sdm"), Parameter("publish_every", value=1)])
    ros_probe.executor.add_node(markers)
    try:
        # the scene's hand is the i-HY: the node follows /sim/tick, not its start parameter
        assert ros_probe.spin_until(lambda: pubs["tick"].get_subscription_count() > 0, 10.0)
        pubs["tick"].publish(SimTick(tick=0, epoch=0, hand="ihy"))
        assert ros_probe.spin_until(lambda: markers._hand.name == "ihy", 10.0)
        yield ros_probe, pubs, got, markers
    finally:
        ros_probe.executor.remove_node(markers)
        markers.destroy_node()


@pytest.mark.integration
def test_contacts_are_drawn_on_their_links_by_source_and_force(drawn):
    probe, pubs, got, _node = drawn
    links = {lk.name: LinkContactState(lk.name) for lk in IHY.links}
    links["f0_distal"] = LinkContactState("f0_distal", True, frozenset({"tactile"}),
                                          location_along_link=0.02, force_n=2.0)
    links["f2_proximal"] = LinkContactState("f2_proximal", True, frozenset({"piezo"}))
    links["palm"] = LinkContactState("palm", True, frozenset({"tactile"}),
                                     location_along_link=0.05, force_n=0.5)
    pubs["contacts"].publish(contact_state_msg(HandContactState(tick=3, t=0.03, links=links),
                                               IHY))
    assert probe.spin_until(lambda: bool(got["contacts"]), 10.0)
    arr = got["contacts"][-1]
    assert arr.markers[0].action == Marker.DELETEALL  # links no longer in contact vanish
    drawn_ = {m.header.frame_id: m for m in arr.markers[1:]}
    assert set(drawn_) == {"f0_distal", "f2_proximal", "palm"}
    tip = drawn_["f0_distal"]
    # along +y, on the taxel strip (the closing side, -x, half a finger thickness out)
    half = IHY.params["finger_thickness_m"] / 2
    assert (tip.pose.position.x, tip.pose.position.y) == (-half, pytest.approx(0.02))
    assert (tip.color.r, tip.color.g, tip.color.b) == (0.0, 1.0, 0.0)
    assert tip.scale.x == pytest.approx(contact_size(2.0, DisplayScale()))
    prox = drawn_["f2_proximal"]  # location unknown: the middle of the link, minimum size
    length = next(lk.length_m for lk in IHY.links if lk.name == "f2_proximal")
    assert prox.pose.position.y == pytest.approx(length / 2)
    assert prox.scale.x == DisplayScale().min_size_m and prox.color.r == 1.0
    palm = drawn_["palm"]  # the i-HY palm's taxel axis is +x (core.urdf.link_axis)
    assert (palm.pose.position.x, palm.pose.position.y) == (pytest.approx(0.05), 0.0)


@pytest.mark.integration
def test_taxel_loads_are_drawn_at_their_places(drawn):
    probe, pubs, got, _node = drawn
    names = tuple(t for lk in IHY.links for t in lk.taxels)
    air = np.full((1, len(names)), 101_325.0)
    pubs["taxels"].publish(taxel_msg(SampleBatch(names, 0.0, 0.01, air), IHY, NPP))
    pressed = air.copy()
    pressed[0, names.index("f1_distal_1")] += 1.0 / NPP  # 1 N
    pubs["taxels"].publish(taxel_msg(SampleBatch(names, 0.01, 0.01, pressed), IHY, NPP))
    assert probe.spin_until(lambda: len(got["taxels"]) >= 2, 10.0)
    markers = {m.text: m for m in got["taxels"][-1].markers[1:]}
    assert set(markers) == set(names)
    hot = markers["f1_distal_1"]
    assert hot.header.frame_id == "f1_distal" and hot.color.r == pytest.approx(1.0)
    place = dict(zip(IHY.links[3].taxels, IHY.links[3].taxel_positions_m, strict=True))
    assert IHY.links[3].name == "f1_distal"
    assert hot.pose.position.y == pytest.approx(place["f1_distal_1"])
    assert markers["f1_distal_0"].color.b == pytest.approx(1.0)  # unloaded: blue
