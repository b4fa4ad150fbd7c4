"""space_sweeper node: the §4.3 space-sweeping map of what the finger has swept and touched.

Inputs: /hand/joint_states (encoders), /hand/joint_angles (calibrated angles; preferred when
present), /arm/pose (measured palm pose), /contacts (grasp_interfaces/ContactState) and
/sim/tick: a tick's sensors are assembled with `TickAssembler` and paired with the
ContactState of the same tick (a tick whose ContactState has not come within
`contact_wait_ticks` later ticks is mapped as "no contact"). The finger pose comes from the
hand's own state only (`finger_state`, §4.3.2); a distal-link contact onset opens a contact set
(Alg. 1 l.3).

A new scene epoch (a /sim/load_scene or /sim/reset, docs/design.md "Epochs and ticks") starts
the map over, as a freshly launched mapper would: the map, the pending ticks and contact
states, the finger state. A scene whose hand (SimTick.hand) is not this node's `hand` is not
mapped (warned once per epoch): the kinematics are this hand's.

Outputs (at `publish_rate_hz`, also before any data: launch readiness waits for the snapshot):
/map/snapshot (MapSnapshot, leaves), /map/markers (MarkerArray, one CUBE_LIST per state),
/map/contacts (PoseArray, contact-location centroids).
Services: ~/reset (Trigger), ~/set_target_volume (SetTargetVolume), ~/save_map and ~/load_map
(MapFile). Bad input (zero/negative extent, resolution <= 0, NaN, a map file of another
version or truncated) is refused with a clear message; the current map is kept.
Map files live in `maps_dir` (read-only parameter, default runs/maps under the working
directory, created at start): a request names an .npz file relative to it; absolute paths,
`..` and symlinks leading out are refused (core.confined_paths), and a save never replaces a
file that is not a space-sweeper map.

Hands: "test_finger" maps its two links; for other hands (i-HY, SDM) the hand's first finger is
mapped if it has two links, with the approximations documented in `finger_state` (each joint
from its encoder, else from its calibrated ch. 3 flexure angle on /hand/joint_angles, else at
its rest angle: SDM both joints by flexure sensor, i-HY proximal by encoder, distal by fibre).
"""

from __future__ import annotations

import math

import rclpy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from grasp_interfaces.msg import ContactState, MapSnapshot, SimTick
from grasp_interfaces.srv import MapFile, SetTargetVolume
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.confined_paths import ConfinedDir
from grasp_nodes.core.errors import GraspNodesError, MapError
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec
from grasp_nodes.core.ros_names import frame_prefix
from grasp_nodes.core.space_sweeper import SpaceSweeper
from grasp_nodes.core.space_sweeper.finger_state import kinematics_for
from grasp_nodes.core.space_sweeper.map_io import is_map_file, load_map, save_map
from grasp_nodes.core.space_sweeper.spatial_tree import STATE_NAMES
from grasp_nodes.nodes.param_declare import declare_schema
from grasp_nodes.nodes.runtime import node_main
from grasp_nodes.nodes.space_sweeper_tick import map_tick, point_msg, ready_ticks, snapshot_msg
from grasp_nodes.ros_conversions import TickAssembler, joint_sample_from_msg, to_time, wire

CONFIG = CONFIG_DIR / "space_sweeper.yaml"
COLOURS = {0: (0.7, 0.7, 0.7, 0.15), 1: (1.0, 1.0, 1.0, 0.05), 2: (0.96, 0.64, 0.38, 0.8),
           3: (0.84, 0.16, 0.16, 1.0)}


# The node's parameters (config/space_sweeper.yaml documents them; test/test_param_schema.py
# holds the file to this table).
PARAMS = ParamSchema("space_sweeper", (
    ParamSpec("hand", "test_finger", "hand whose first two-link finger is mapped",
              read_only=True, source="§4.3.4 two-link compliant finger"),
    ParamSpec("dims", 2, "2 (quadtree) or 3 (octree)", lo=2, hi=3, read_only=True,
              source="§4.3.4 quadtree"),
    ParamSpec("volume_min", [-0.1, -0.1, 0.0], "target volume min corner, m (x, y[, z])",
              length=(2, 3), source="Alg. 1 l.1; z used in 3D only"),
    ParamSpec("volume_max", [0.1, 0.1, 0.15], "target volume max corner, m", length=(2, 3)),
    # 3D: >= 1 mm (MIN_NODE_SIZE_M), checked by the sweeper
    ParamSpec("min_node_size", 0.002, "smallest node edge, m (§4.3.4: 1 mm)", lo=1e-4, hi=0.1,
              source="§4.3.4 used 1 mm, the tracker resolution"),
    ParamSpec("contact_extent_threshold", 0.040,
              "span below which a contact set is a contact location, m (§4.3.4 40 mm)",
              lo=1e-4, hi=1.0, read_only=True,
              source="§4.3.4: contact sets thresholded at a span of 40 mm"),
    ParamSpec("link_radius", 0.0075, "finger link half thickness, m", lo=1e-4, hi=0.05,
              read_only=True, source="half the 15 mm test-finger link "
              "(config/hands/test_finger.yaml)"),
    ParamSpec("publish_rate_hz", 2.0, "rate of /map/snapshot, /map/markers, /map/contacts",
              lo=0.1, hi=50.0, read_only=True),
    ParamSpec("contact_wait_ticks", 5,
              "ticks to wait for a tick's ContactState before mapping it without",
              lo=0, hi=100, read_only=True),
    ParamSpec("frame_id", "world", "map frame", read_only=True),
    ParamSpec("frame_prefix", "", "put before frame_id ('left/', robot_state_publisher's "
              "frame_prefix): the graph's namespace, so two hands' maps differ", read_only=True),
    ParamSpec("maps_dir", "runs/maps", "directory of the map files save_map/load_map name "
              "(relative to the working directory; created at start)", read_only=True),
))


class SpaceSweeperNode(Node):
    """Space-sweeping mapper (thesis §4.3) over the hand's own finger state."""

    def __init__(self, **kwargs) -> None:
        super().__init__("space_sweeper", **kwargs)
        declare_schema(self, PARAMS)
        g = self.get_parameter
        self.dims = int(g("dims").value)
        self.frame_id = frame_prefix(str(g("frame_prefix").value)) + str(g("frame_id").value)
        self.wait_ticks = int(g("contact_wait_ticks").value)
        self.maps = ConfinedDir.at(str(g("maps_dir").value), "maps_dir", create=True)
        self.hand = hand_info(str(g("hand").value))
        self.kin = kinematics_for(self.hand, float(g("link_radius").value))
        vmin, vmax = (list(g(n).value)[: self.dims] for n in ("volume_min", "volume_max"))
        self.sweeper = SpaceSweeper(self.dims, vmin, vmax, float(g("min_node_size").value),
                                    float(g("contact_extent_threshold").value))
        self.assembler = TickAssembler({"encoders", "arm_pose"})
        self.batches: dict[int, object] = {}
        self.contacts: dict[int, ContactState] = {}  # of the current epoch, by tick
        self._contacts_ahead: dict[int, dict[int, ContactState]] = {}  # newer epochs
        self.angles: list[tuple[float, object]] = []  # (t, JointSample) calibrated
        self.q = None
        self.updates = 0
        self.errors = 0
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        # relative names: they resolve in the node's namespace (design.md "Names")
        self.create_subscription(JointState, wire("encoders"),
                                 lambda m: self._sensor("encoders", m), qos)
        self.create_subscription(PoseStamped, wire("arm_pose"),
                                 lambda m: self._sensor("arm_pose", m), qos)
        self.create_subscription(SimTick, wire("tick"), lambda m: self._sensor("tick", m), qos)
        self.create_subscription(JointState, "hand/joint_angles", self._on_angles, qos)
        self.create_subscription(ContactState, wire("contacts"), self._on_contacts, qos)
        self.pub_snapshot = self.create_publisher(MapSnapshot, "map/snapshot", 10)
        self.pub_markers = self.create_publisher(MarkerArray, "map/markers", 10)
        self.pub_contacts = self.create_publisher(PoseArray, "map/contacts", 10)
        self.create_service(Trigger, "~/reset", self._srv_reset)
        self.create_service(SetTargetVolume, "~/set_target_volume", self._srv_volume)
        self.create_service(MapFile, "~/save_map", self._srv_save)
        self.create_service(MapFile, "~/load_map", self._srv_load)
        self.create_timer(1.0 / float(g("publish_rate_hz").value), self.publish)

    # ------------------------------------------------------------------ inputs
    def _sensor(self, kind: str, msg) -> None:
        epoch = self.assembler.epoch
        self.assembler.add(kind, msg)
        if self.assembler.epoch != epoch:
            self._start_epoch()
        for batch in self.assembler.pop_complete():
            if self._maps_this_hand():
                self.batches[batch.tick] = batch
        self._process()

    def _start_epoch(self) -> None:
        """A new scene: the mapper starts over as if freshly launched (module docstring)."""
        epoch = self.assembler.epoch
        self.batches.clear()
        self.contacts = self._contacts_ahead.pop(epoch, {})
        self._contacts_ahead = {e: c for e, c in self._contacts_ahead.items() if e > epoch}
        self.angles.clear()
        self.q = None
        self.sweeper.reset()
        if not self._maps_this_hand():
            self.get_logger().warning(f"epoch {epoch}: the scene's hand is "
                                      f"{self.assembler.hand!r}, this mapper maps "
                                      f"{self.hand.name!r}: not mapping this scene")

    def _maps_this_hand(self) -> bool:
        return self.assembler.hand in ("", self.hand.name)

    def _on_angles(self, msg: JointState) -> None:
        s = joint_sample_from_msg(msg, self.assembler.epoch_start_sec)  # epoch time, as ticks
        self.angles.append((s.t, s))
        del self.angles[:-20]

    def _on_contacts(self, msg: ContactState) -> None:
        epoch, current = int(msg.epoch), self.assembler.epoch
        if current is None or epoch == current:
            self.contacts[int(msg.tick)] = msg
        elif epoch > current:  # the detector saw the new scene's /sim/tick before we did
            ahead = self._contacts_ahead.setdefault(epoch, {})
            ahead[int(msg.tick)] = msg
            while len(ahead) > 100:  # bounded: the epoch's /sim/tick is late, not missing
                del ahead[min(ahead)]
            while len(self._contacts_ahead) > 3:
                del self._contacts_ahead[min(self._contacts_ahead)]
        self._process()

    def _process(self) -> None:
        """Map the assembled ticks in order, each with its ContactState when it has come."""
        for batch, contact in ready_ticks(self.batches, self.contacts, self.wait_ticks):
            self._update(batch, contact)

    def _update(self, batch, contact: ContactState | None) -> None:
        try:
            self.q = map_tick(self.sweeper, self.kin, self.dims, self.q, batch, contact,
                              self.angles)
            self.updates += 1
        except GraspNodesError as exc:
            self.errors += 1
            self.get_logger().warning(f"tick {batch.tick} not mapped: {exc}",
                                      throttle_duration_sec=5.0)

    # ------------------------------------------------------------------ outputs
    def snapshot(self) -> MapSnapshot:
        return snapshot_msg(self.sweeper, self.frame_id, self.get_clock().now().to_msg())

    def markers(self) -> MarkerArray:
        centres, sizes, states = self.sweeper.leaves()
        out = MarkerArray()
        stamp = self.get_clock().now().to_msg()
        for st, name in enumerate(STATE_NAMES):
            m = Marker()
            m.header.stamp, m.header.frame_id = stamp, self.frame_id
            m.ns, m.id, m.type = name.lower(), st, Marker.CUBE_LIST
            sel = states == st
            if st == 1 or not sel.any():  # EMPTY is most of the map: not drawn
                m.action = Marker.DELETE
                out.markers.append(m)
                continue
            m.action = Marker.ADD
            m.pose.orientation.w = 1.0
            size = float(sizes[sel].min())
            m.scale.x = m.scale.y = m.scale.z = size
            m.color = ColorRGBA(r=COLOURS[st][0], g=COLOURS[st][1], b=COLOURS[st][2],
                                a=COLOURS[st][3])
            m.points = [point_msg(c) for c in centres[sel]]
            out.markers.append(m)
        return out

    def contact_poses(self) -> PoseArray:
        msg = PoseArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame_id
        for loc in self.sweeper.contact_locations():
            pose = Pose()
            pose.position = point_msg(loc.centroid)
            pose.orientation.w = 1.0
            msg.poses.append(pose)
        return msg

    def publish(self) -> None:
        self.pub_snapshot.publish(self.snapshot())
        self.pub_markers.publish(self.markers())
        self.pub_contacts.publish(self.contact_poses())

    # ------------------------------------------------------------------ services
    def _srv_reset(self, request, response):
        self.sweeper.reset()
        self.q = None
        response.success, response.message = True, "map cleared"
        return response

    def _srv_volume(self, request, response):
        vmin = [request.volume_min.x, request.volume_min.y, request.volume_min.z][: self.dims]
        vmax = [request.volume_max.x, request.volume_max.y, request.volume_max.z][: self.dims]
        size = float(request.min_node_size_m)
        try:
            if math.isnan(size) or size < 0:
                raise MapError(f"min_node_size_m must be > 0 (0 = keep), got {size}")
            self.sweeper.set_volume(vmin, vmax, None if size == 0.0 else size)
        except GraspNodesError as exc:
            response.success, response.message = False, f"volume refused: {exc}"
            return response
        response.success = True
        response.message = (f"target volume {vmin} .. {vmax}, min node "
                            f"{self.sweeper.min_node_size} m; map cleared")
        return response

    def _srv_save(self, request, response):
        try:
            path = self.maps.resolve(request.path, suffixes=(".npz",))
            if path.exists() and not is_map_file(path):
                raise MapError(f"{request.path!r} exists and is not a space-sweeper map: "
                               "not replaced")
            if not path.parent.is_dir():
                raise MapError(f"no directory {path.parent.relative_to(self.maps.root)} in "
                               f"maps_dir {self.maps.root}")
            save_map(self.sweeper, path)
        except (GraspNodesError, OSError) as exc:
            response.success, response.message = False, f"save failed: {exc}"
            return response
        response.success = True
        response.message = f"saved {self.sweeper.n_nodes()} nodes to {path}"
        return response

    def _srv_load(self, request, response):
        try:
            path = self.maps.resolve(request.path, suffixes=(".npz",), must_exist=True)
            candidate = SpaceSweeper(self.dims, self.sweeper.tree.volume_min,
                                     self.sweeper.tree.volume_max, self.sweeper.min_node_size)
            load_map(candidate, path)
            if candidate.dims != self.dims:
                raise MapError(f"{request.path} is a {candidate.dims}D map, node is "
                               f"{self.dims}D")
        except GraspNodesError as exc:
            response.success, response.message = False, f"load failed: {exc}"
            return response
        self.sweeper = candidate
        response.success, response.message = True, f"loaded {candidate.n_nodes()} nodes"
        return response


main = node_main(SpaceSweeperNode)

__all__ = ["SpaceSweeperNode", "main", "rclpy", "to_time"]


if __name__ == "__main__":
    import sys

    sys.exit(main())
