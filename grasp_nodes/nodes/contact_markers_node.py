"""`contact_markers` node: the hand's contacts and taxel loads as visualization_msgs/MarkerArray.

Subscribes /contacts (grasp_interfaces/ContactState, the contact detector's output) and
/hand/taxels (TaxelArray); publishes /contacts/markers (one sphere per link in contact, in the
link's frame, coloured by source - piezo red, tactile green, deflection blue, mixed when several
report - and sized by the force estimate) and /hand/taxels/markers (one sphere per taxel at its
place on its link, blue at no load to red at `taxel_full_scale_n`). Frames are the URDF links
(/robot_description, /tf), so RViz or Foxglove draw them on the hand. The drawing rules are
`grasp_nodes.core.contact_display`.

Why a node of its own and not the detector: the detector answers every lockstep tick and
already lags in real time (docs/status.md); drawing is optional, runs at
`publish_every`-th message (default 5: 20 Hz of 100 Hz ticks) and never holds a tick.
It follows the scene's hand (SimTick.hand) and zeroes the taxels at every new epoch.
"""

from __future__ import annotations

import math

from grasp_interfaces.msg import ContactState, SimTick, TaxelArray
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker, MarkerArray

from grasp_nodes.core.contact_display import (
    DisplayScale,
    TaxelZero,
    contact_point,
    contact_size,
    load_colour,
    pad_surface,
    point_on_link,
    source_colour,
)
from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.core.hand_description import hand_info, load_hand_description, split_hand_name
from grasp_nodes.core.hand_port import HandInfo
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec
from grasp_nodes.core.ros_names import frame_prefix
from grasp_nodes.nodes.contact_msgs import sources_from_mask
from grasp_nodes.nodes.param_declare import declare_schema
from grasp_nodes.nodes.runtime import node_main

INPUT_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
SCALE_PARAMS = ("min_size_m", "max_size_m", "metres_per_newton", "taxel_size_m",
                "taxel_full_scale_n")


_SCALE = DisplayScale()  # the drawing defaults live with the drawing rules
# The node's parameters (config/contact_markers.yaml documents them; test/test_param_schema.py
# holds the file to this table).
PARAMS = ParamSchema("contact_markers", (
    ParamSpec("hand", "ihy", "hand at start (sdm | ihy | test_finger, + _stiff); then "
              "SimTick.hand"),
    ParamSpec("frame_prefix", "", "put before every link frame ('left/', robot_state_publisher's "
              "frame_prefix): the same as the simulator's", read_only=True),
    ParamSpec("publish_every", 5, "draw every N-th /contacts and /hand/taxels message",
              lo=1, hi=1000),
    ParamSpec("min_size_m", _SCALE.min_size_m, "contact sphere at no/unknown force, m",
              lo=1e-4, hi=1.0, source="core.contact_display.DisplayScale"),
    ParamSpec("max_size_m", _SCALE.max_size_m, "largest contact sphere, m", lo=1e-4, hi=1.0,
              source="core.contact_display.DisplayScale"),
    ParamSpec("metres_per_newton", _SCALE.metres_per_newton,
              "contact sphere growth per newton of force, m/N", lo=1e-5, hi=1.0,
              source="core.contact_display.DisplayScale"),
    ParamSpec("taxel_size_m", _SCALE.taxel_size_m, "taxel sphere, m", lo=1e-4, hi=1.0,
              source="core.contact_display.DisplayScale"),
    ParamSpec("taxel_full_scale_n", _SCALE.taxel_full_scale_n, "taxel load drawn fully red, N",
              lo=1e-3, hi=100.0, source="core.contact_display.DisplayScale; the simulated "
              "MPL115A2 taxel saturates near 0.9 N"),
))


class ContactMarkersNode(Node):
    """Contacts and taxel loads of the hand as MarkerArrays in the URDF link frames."""

    def __init__(self, **kwargs) -> None:
        super().__init__("contact_markers", **kwargs)
        declare_schema(self, PARAMS)
        self._hand: HandInfo | None = None
        self._model = ""
        self._set_hand(str(self.get_parameter("hand").value))
        self._epoch: int | None = None
        self._zero = TaxelZero()
        self._seen = {"contacts": 0, "taxels": 0}
        self.dropped = 0  # messages that could not be drawn (unknown hand, bad numbers)
        self._prefix = frame_prefix(str(self.get_parameter("frame_prefix").value))
        # relative names: they resolve in the node's namespace (design.md "Names")
        self._contact_pub = self.create_publisher(MarkerArray, "contacts/markers", 5)
        self._taxel_pub = self.create_publisher(MarkerArray, "hand/taxels/markers", 5)
        self.create_subscription(ContactState, "contacts", self._on_contacts, INPUT_QOS)
        self.create_subscription(TaxelArray, "hand/taxels", self._on_taxels, INPUT_QOS)
        self.create_subscription(SimTick, "sim/tick", self._on_tick, INPUT_QOS)

    # ---- inputs ----------------------------------------------------------------------------
    def _set_hand(self, name: str) -> None:
        try:
            info = hand_info(name)
            model = load_hand_description(split_hand_name(name)[0]).model
        except GraspNodesError as exc:
            self.get_logger().warning(f"hand {name!r} unknown, not drawing it: {exc}",
                                      throttle_duration_sec=5.0)
            return
        self._hand, self._model = info, model

    def _on_tick(self, msg: SimTick) -> None:
        if msg.hand and (self._hand is None or msg.hand != self._hand.name):
            self._set_hand(msg.hand)
        if self._epoch is None or msg.epoch > self._epoch:  # a new scene: new taxel zeros
            self._epoch = int(msg.epoch)
            self._zero.reset()

    def _due(self, kind: str) -> bool:
        self._seen[kind] += 1
        return (self._seen[kind] - 1) % int(self.get_parameter("publish_every").value) == 0

    def _scale(self) -> DisplayScale | None:
        try:
            return DisplayScale(**{k: float(self.get_parameter(k).value) for k in SCALE_PARAMS})
        except GraspNodesError as exc:  # min > max after a parameter change
            self.get_logger().warning(f"not drawing: {exc}", throttle_duration_sec=5.0)
            return None

    # ---- contacts --------------------------------------------------------------------------
    def _on_contacts(self, msg: ContactState) -> None:
        if not self._due("contacts"):
            return
        scale, hand = self._scale(), self._hand
        if scale is None or hand is None:
            self.dropped += 1
            return
        lengths = {lk.name: lk.length_m for lk in hand.links}
        out = MarkerArray(markers=[Marker(action=Marker.DELETEALL, ns="contacts")])
        for k, lk in enumerate(msg.links):
            if not lk.in_contact or lk.link_name not in lengths:
                continue
            m = self._marker("contacts", k, self._prefix + lk.link_name, msg.header.stamp)
            x, y, z = contact_point(self._model, lk.link_name, lk.location_along_link,
                                    lengths[lk.link_name],
                                    pad_surface(self._model, lk.link_name, hand))
            m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
            size = contact_size(lk.force_n, scale)
            m.scale.x = m.scale.y = m.scale.z = size
            r, g, b, a = source_colour(sources_from_mask(lk.sources))
            m.color.r, m.color.g, m.color.b, m.color.a = r, g, b, a
            out.markers.append(m)
        self._contact_pub.publish(out)

    # ---- taxels ----------------------------------------------------------------------------
    def _on_taxels(self, msg: TaxelArray) -> None:
        n = len(msg.taxel_names)
        if n == 0 or msg.n_samples == 0 or len(msg.pressure) != n * msg.n_samples \
                or len(msg.link_names) != n or len(msg.position_along_link) != n:
            self.dropped += 1
            return
        last = msg.pressure[(msg.n_samples - 1) * n:]
        # the zero is taken from the first message, drawn or not
        loads = self._zero.loads(dict(zip(msg.taxel_names, (float(v) for v in last),
                                          strict=True)), float(msg.newton_per_pa))
        if not self._due("taxels"):
            return
        scale = self._scale()
        if scale is None or self._hand is None:
            self.dropped += 1
            return
        known = {lk.name for lk in self._hand.links}
        out = MarkerArray(markers=[Marker(action=Marker.DELETEALL, ns="taxels")])
        for k, (name, link, along) in enumerate(zip(msg.taxel_names, msg.link_names,
                                                    msg.position_along_link, strict=True)):
            if link not in known or not math.isfinite(along):
                continue
            m = self._marker("taxels", k, self._prefix + link, msg.header.stamp)
            x, y, z = point_on_link(self._model, link, float(along),
                                    pad_surface(self._model, link, self._hand))
            m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
            m.scale.x = m.scale.y = m.scale.z = scale.taxel_size_m
            r, g, b, a = load_colour(loads[name], scale.taxel_full_scale_n)
            m.color.r, m.color.g, m.color.b, m.color.a = r, g, b, a
            m.text = name
            out.markers.append(m)
        self._taxel_pub.publish(out)

    @staticmethod
    def _marker(ns: str, marker_id: int, frame: str, stamp) -> Marker:
        m = Marker(ns=ns, id=marker_id, type=Marker.SPHERE, action=Marker.ADD)
        m.header.frame_id = frame
        m.header.stamp = stamp
        m.pose.orientation.w = 1.0
        return m


main = node_main(ContactMarkersNode)


if __name__ == "__main__":
    import sys

    sys.exit(main())
