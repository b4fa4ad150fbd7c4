"""contact_detector: rclpy adapter around `grasp_nodes.core.contact_fusion.HandContactDetector`.

Subscribes the hand's sensor topics (docs/design.md), rebuilds one control tick's SensorBatch
and publishes per tick:

* `/contacts` (grasp_interfaces/ContactState; tick = the SimTick tick, stamp = its sim time),
* `/hand/joint_angles` (sensor_msgs/JointState, calibrated flexion θx per flexure joint, thesis
  ch. 3 / §3.2.1, §3.3.3) when the hand has flexure sensors,
* `/diagnostics` (diagnostic_msgs/DiagnosticArray, one status per input, wall-time timer).

Tick source (`tick_source`, read-only): "sim_tick" (default) assembles tick k with
`TickAssembler` once `/sim/tick`(k) and every message it announced have arrived (lockstep
capable). A tick whose messages never all arrive is processed with what came once a newer tick
is complete or after `tick_timeout_s` of wall time (a lost or rejected message must not stall
the node). "timer" (a real driver without /sim/tick) processes whatever arrived every
`timer_period_s`, with the ROS clock as the tick time.

Parameters (PARAMS, one table): every detector parameter of contact_fusion.DETECTOR_PARAMS
under its dotted name (config/contact_detector.yaml), changeable at run time and validated (a
bad value is rejected with the reason, the old one kept); `hand` (a described hand,
config/hands/; switching rebuilds the detector and keeps the old one on error); node-level ones
beside them in the YAML's one `/**/contact_detector` section (any namespace).
Services: `~/zero_tactile` (std_srvs/Trigger), `~/set_threshold` (grasp_interfaces/SetThreshold,
sets the ROS parameter through the same validation).

Silence is never "no contact": a stream the hand should deliver that stops is reported in
ContactState (error_state = ERROR_SENSOR_STALE, stale_inputs) and on /diagnostics; if
/sim/tick stops, only /diagnostics goes on. A bad message (sizes, unknown names, NaN) is
counted, warned about (throttled) and skipped. Buffers are bounded (deques, TickAssembler).
"""

from __future__ import annotations

import time
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_interfaces.msg import ContactState, SimTick
from grasp_interfaces.srv import SetThreshold
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from grasp_nodes.core.contact_fusion import (
    DEFAULT_PARAMS,
    DETECTOR_PARAMS,
    PARAM_LIMITS,
    STREAM_TOPICS,
    HandContactDetector,
    HandContactState,
    validate_param,
)
from grasp_nodes.core.errors import ConfigError, GraspNodesError
from grasp_nodes.core.hand_port import SensorBatch
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec
from grasp_nodes.core.ros_names import frame_prefix, in_namespace
from grasp_nodes.nodes.contact_detector_tick import (
    DETECTOR_ERRORS,
    INPUT_ERRORS,
    KINDS,
    MSG_TYPES,
    FlexureAngles,
    MessageChecker,
    OverdueTickAssembler,
    batch_from_messages,
    check_input,
    detect_tick,
    expected_inputs,
    joint_angles_msg,
    resolve_hand,
)
from grasp_nodes.nodes.param_declare import declare_schema
from grasp_nodes.nodes.runtime import node_main, wall_timer
from grasp_nodes.ros_conversions import TOPICS, wire

TICK_SOURCES = ("sim_tick", "timer")
TIMER_BUFFER = 200  # messages per kind held between two timer ticks (bounded)

# The node's parameters: the detector's (contact_fusion.DETECTOR_PARAMS) and the node-level
# ones (both in the YAML's one `/**/contact_detector` section); test/test_param_schema.py holds
# config/contact_detector.yaml to this table.
PARAMS = ParamSchema("contact_detector", (
    *DETECTOR_PARAMS,
    ParamSpec("hand", "sdm", "hand whose HandInfo interprets the sensors: sdm, ihy, "
              "test_finger (+ '_stiff'); changing it rebuilds the detector"),
    ParamSpec("tick_source", "sim_tick", "'sim_tick': assemble ticks from /sim/tick (lockstep); "
              "'timer': process what arrived every timer_period_s (hardware)",
              choices=TICK_SOURCES, read_only=True),
    ParamSpec("timer_period_s", 0.01, "tick period in timer mode, s (design.md control tick)",
              lo=1e-3, hi=1.0, read_only=True),
    ParamSpec("tick_timeout_s", 0.2, "wall time after which an announced but incomplete tick "
              "is processed with what arrived, s", lo=1e-3, hi=10.0),
    ParamSpec("stale.wall_timeout_s", 0.5, "wall-time silence of an input before WARN on "
              "/diagnostics (and stale in timer mode), s", lo=1e-3, hi=60.0),
    ParamSpec("stale.wall_error_s", 2.0, "wall-time silence of an input before ERROR on "
              "/diagnostics, s", lo=1e-3, hi=600.0),
    ParamSpec("diagnostics_period_s", 0.5, "period of /diagnostics, s", lo=0.01, hi=10.0,
              read_only=True),
    ParamSpec("frame_id", "palm", "frame_id of /contacts and /hand/joint_angles: the hand's "
              "root link in the URDF / TF tree (each contact names its own link)",
              read_only=True),
    ParamSpec("frame_prefix", "", "put before frame_id ('left/', robot_state_publisher's "
              "frame_prefix): the graph's namespace, so two hands' frames differ", read_only=True),
    ParamSpec("flexure_calibration_file", "", "flexure calibration YAML ('' = config/"
              "flexure_calibration.yaml)", read_only=True),
    ParamSpec("qos_depth", 100, "history depth of the sensor subscriptions", lo=1, hi=10000,
              read_only=True),
    ParamSpec("qos_reliable", True, "reliable sensor subscriptions (false: best effort)",
              read_only=True),
))
NODE_PARAMS = tuple(n for n in PARAMS.names() if n not in DETECTOR_PARAMS)
# SetThreshold accepts the numeric detector parameters (contact_fusion.PARAM_LIMITS)
NUMERIC_PARAMS = tuple(PARAM_LIMITS)


# ------------------------------------------------------------------------ the node
class ContactDetectorNode(Node):
    """Per-link contact state of the hand from piezo, taxels and deflection (thesis ch. 2, 4-6)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("contact_detector", **kwargs)
        declare_schema(self, PARAMS, self._on_set_parameters)  # ConfigError: fail at start
        self.tick_source = str(self._p("tick_source"))
        self._node_values = {k: self._p(k) for k in NODE_PARAMS}
        params = {k: self._p(k) for k in DEFAULT_PARAMS}
        self._flexure_cache: dict[str, FlexureAngles] = {}
        self._build_hand(str(self._p("hand")), params)  # ConfigError/SpecError: fail at start
        self.rejected: dict[str, int] = dict.fromkeys((*KINDS, "tick"), 0)
        self.processed = 0
        self._last_msg = None  # the last ContactState, repeated when its tick is re-announced
        self.failed_updates = 0
        self.last_state: HandContactState | None = None
        self._last_seen: dict[str, float] = {}
        self._counts: dict[str, int] = dict.fromkeys((*KINDS, "tick"), 0)
        self._since = time.monotonic()
        self._timer_tick = 0
        self._buffers = {k: deque(maxlen=TIMER_BUFFER) for k in KINDS}
        self._assembler = OverdueTickAssembler(set(KINDS), accept=self._accept_for_hand)

        frame = frame_prefix(str(self._p("frame_prefix"))) + str(self._p("frame_id"))
        self._frame = frame
        # relative names (the node's namespace); /diagnostics is global by ROS convention
        self._contacts_pub = self.create_publisher(ContactState, wire("contacts"), 10)
        self._angles_pub = self.create_publisher(JointState, "hand/joint_angles", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=int(self._p("qos_depth")),
            reliability=ReliabilityPolicy.RELIABLE if self._p("qos_reliable")
            else ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
        for kind in KINDS:
            self.create_subscription(MSG_TYPES[kind], wire(kind),
                                     lambda msg, k=kind: self._on_sensor(k, msg), qos)
        if self.tick_source == "sim_tick":
            self.create_subscription(SimTick, wire("tick"), self._on_tick, qos)
            # steady clock (tick_timeout_s is wall time): releases a tick a stalled simulator
            # left incomplete, also with use_sim_time:=true and /clock stopped (issue #16)
            wall_timer(self, 0.05, self._release_overdue)
        else:  # the hardware control tick: ROS time (follows /clock under use_sim_time)
            self.create_timer(float(self._p("timer_period_s")), self._on_timer_tick)
        # steady clock: the wall-time staleness report must go on when /clock stops
        wall_timer(self, float(self._p("diagnostics_period_s")), self._publish_diagnostics)
        self.create_service(Trigger, "~/zero_tactile", self._on_zero_tactile)
        self.create_service(SetThreshold, "~/set_threshold", self._on_set_threshold)
        self.get_logger().info(f"contact detector up: hand {self.hand.name}, tick source "
                               f"{self.tick_source}, inputs {list(self.expected)}")

    # -- parameters ------------------------------------------------------------------------
    def _p(self, name: str):
        return self.get_parameter(name).value

    def _build_hand(self, name: str, params: dict) -> None:
        """Resolve the hand and build its detector; raises (state unchanged) on any error."""
        hand = resolve_hand(name)
        detector = HandContactDetector(hand, params)
        angles = None
        if hand.flexure_joints:  # cached: reading the calibrations takes ~0.5 s, and a graph
            angles = self._flexure_cache.get(name) or FlexureAngles(  # may switch per scene
                hand, str(self._p("flexure_calibration_file")))
            self._flexure_cache[name] = angles
        checker = MessageChecker(hand, angles.n_channels if angles else None)
        self.hand, self.detector, self.flexure_angles, self.checker = (
            hand, detector, angles, checker)
        self.expected = expected_inputs(hand)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        updates: dict = {}
        node_updates: dict = {}
        new_hand = None
        try:
            for p in params:
                if p.name in DEFAULT_PARAMS:
                    updates[p.name] = validate_param(p.name, p.value)
                elif p.name == "hand":
                    new_hand = str(p.value)
                elif p.name in NODE_PARAMS:
                    node_updates[p.name] = PARAMS.validate(p.name, p.value)
            if new_hand is not None:
                merged = {**self.detector.get_params(), **updates}
                self._build_hand(new_hand, merged)
                self._reset_inputs()
                self.get_logger().info(f"switched to hand {new_hand}")
            elif updates:
                self._apply_detector_params(updates)
        except (GraspNodesError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._node_values.update(node_updates)
        return SetParametersResult(successful=True)

    def _apply_detector_params(self, updates: dict) -> None:
        old = self.detector.get_params()
        try:
            for name, value in updates.items():
                self.detector.set_param(name, value)
        except ConfigError:
            for name in updates:
                self.detector.set_param(name, old[name])
            raise

    def _reset_inputs(self) -> None:
        self._last_seen.clear()
        self._since = time.monotonic()
        self.last_state = None

    # -- services --------------------------------------------------------------------------
    def _on_zero_tactile(self, request, response):
        has_taxels = any(lk.taxels for lk in self.hand.links)
        self.detector.zero_tactile()
        response.success = has_taxels
        response.message = ("taxel baselines re-taken from the next batch" if has_taxels
                            else f"hand {self.hand.name} has no taxels")
        return response

    def _on_set_threshold(self, request, response):
        name, value = str(request.name), float(request.value)
        if name not in NUMERIC_PARAMS:
            response.success = False
            response.message = (f"{name!r} is not a numeric contact detector parameter; "
                                f"known: {', '.join(NUMERIC_PARAMS)}")
            return response
        result = self.set_parameters([Parameter(name, Parameter.Type.DOUBLE, value)])[0]
        response.success = bool(result.successful)
        response.message = (f"{name} = {value:g}" if result.successful
                            else f"rejected {name}={value!r}: {result.reason}")
        return response

    # -- inputs ----------------------------------------------------------------------------
    def _reject(self, kind: str, exc: Exception) -> None:
        self.rejected[kind] += 1
        self.get_logger().warning(f"skipped bad {kind} message ({self.rejected[kind]} so far): "
                                  f"{exc}", throttle_duration_sec=2.0)

    def _on_sensor(self, kind: str, msg) -> None:
        try:
            check_input(self.checker, kind, msg, hand_part=self.tick_source == "timer")
        except INPUT_ERRORS as exc:
            self._reject(kind, exc)
            return
        self._last_seen[kind] = time.monotonic()
        self._counts[kind] += 1
        if self.tick_source == "timer":
            self._buffers[kind].append(msg)
            return
        self._assembler.add(kind, msg)
        self._process(self._assembler.pop_ready(self._tick_timeout()))

    def _accept_for_hand(self, kind: str, msg) -> bool:
        """The hand part of the checks, once the message's tick (and so its scene's hand) is
        known: a message of a new scene may arrive before the /sim/tick naming its hand."""
        try:
            self.checker.check_hand(kind, msg)
        except INPUT_ERRORS as exc:
            self._reject(kind, exc)
            return False
        return True

    def _on_tick(self, msg: SimTick) -> None:
        try:
            check_input(self.checker, "tick", msg)
        except INPUT_ERRORS as exc:
            self._reject("tick", exc)
            return
        self._last_seen["tick"] = time.monotonic()
        self._counts["tick"] += 1
        epoch = self._assembler.epoch
        self._assembler.add("tick", msg)
        if epoch is not None and self._assembler.epoch != epoch:
            self._start_epoch()
        for tick in self._assembler.pop_repeats():  # the simulator still waits on this tick
            if self._last_msg is not None and self._last_msg.tick == tick:
                self._contacts_pub.publish(self._last_msg)
        self._process(self._assembler.pop_ready(self._tick_timeout()))

    def _start_epoch(self) -> None:
        """A new scene (docs/design.md "Epochs and ticks"): start from a fresh detector, as a
        freshly launched node would (baselines, filters, open windows belong to the old
        scene), for the hand the new scene has."""
        hand = self._assembler.hand or self.hand.name
        if hand != self.hand.name:  # the parameter's own validation rebuilds the detector
            result = self.set_parameters([Parameter("hand", Parameter.Type.STRING, hand)])[0]
            if result.successful:
                self.get_logger().info(f"epoch {self._assembler.epoch}: hand {hand}")
                self._last_msg = None
                return
            self.get_logger().error(f"epoch {self._assembler.epoch}: cannot follow hand "
                                    f"{hand!r} ({result.reason}); keeping {self.hand.name}")
        self.detector = HandContactDetector(self.hand, self.detector.get_params())
        self._last_msg = None
        self.last_state = None

    def _tick_timeout(self) -> float:
        return float(self._node_values["tick_timeout_s"])

    def _release_overdue(self) -> None:
        self._process(self._assembler.pop_ready(self._tick_timeout()))

    def _on_timer_tick(self) -> None:
        items = {k: list(buf) for k, buf in self._buffers.items() if buf}
        for buf in self._buffers.values():
            buf.clear()
        now = self.get_clock().now().nanoseconds * 1e-9
        batch = batch_from_messages(self._timer_tick, now, items)
        self._timer_tick += 1
        self._process([batch], extra_stale=self._wall_stale())

    def _wall_stale(self) -> tuple[str, ...]:
        limit = float(self._node_values["stale.wall_timeout_s"])
        now = time.monotonic()
        return tuple(STREAM_TOPICS[s] for s in self.expected
                     if now - self._last_seen.get(s, self._since) > limit)

    # -- processing ------------------------------------------------------------------------
    def _process(self, batches: list[SensorBatch], extra_stale: tuple[str, ...] = ()) -> None:
        for batch in batches:
            try:
                state, msg = detect_tick(self.detector, batch, extra_stale, self._frame,
                                         self._assembler.epoch_start_sec)
            except DETECTOR_ERRORS as exc:
                self.failed_updates += 1
                self.get_logger().warning(f"tick {batch.tick} skipped: {exc}",
                                          throttle_duration_sec=2.0)
                continue
            self.processed += 1
            self.last_state = state
            self._last_msg = msg  # repeated if the simulator re-announces this tick
            self._contacts_pub.publish(msg)
            try:
                angles = joint_angles_msg(self.flexure_angles, batch, self._frame,
                                          self._assembler.epoch_start_sec)
            except (GraspNodesError, ValueError) as exc:
                self.rejected["flexure"] += 1
                self.get_logger().warning(f"flexure angles skipped: {exc}",
                                          throttle_duration_sec=2.0)
                continue
            if angles is not None:
                self._angles_pub.publish(angles)

    # -- diagnostics -----------------------------------------------------------------------
    def input_statuses(self, now: float | None = None) -> list[DiagnosticStatus]:
        """One status per input the hand needs (+ /sim/tick in sim_tick mode) and one summary."""
        now = time.monotonic() if now is None else now
        warn_s = float(self._node_values["stale.wall_timeout_s"])
        err_s = float(self._node_values["stale.wall_error_s"])
        core_stale = set(self.last_state.stale_inputs) if self.last_state else set()
        inputs = [(s, STREAM_TOPICS[s]) for s in self.expected]
        if self.tick_source == "sim_tick":
            inputs.append(("tick", TOPICS["tick"]))
        # /diagnostics is global: the names carry the node's namespace ('left/contact_detector:
        # /left/hand/piezo'); without one they are 'contact_detector: /hand/piezo'
        me, ns = self.get_fully_qualified_name().lstrip("/"), self.get_namespace()
        out = []
        for kind, topic in inputs:
            st = DiagnosticStatus(name=f"{me}: {in_namespace(topic, ns)}",
                                  hardware_id=self.hand.name)
            last = self._last_seen.get(kind)
            age = now - (self._since if last is None else last)
            if last is None and age > warn_s:
                st.level, st.message = DiagnosticStatus.ERROR, f"no message in {age:.1f} s"
            elif age > err_s:
                st.level, st.message = DiagnosticStatus.ERROR, f"silent for {age:.1f} s"
            elif age > warn_s:
                st.level, st.message = DiagnosticStatus.WARN, f"silent for {age:.1f} s"
            elif topic in core_stale:  # the core's stale_inputs: stream keys
                st.level, st.message = DiagnosticStatus.WARN, "stale in sensor time"
            else:
                st.level, st.message = DiagnosticStatus.OK, "ok"
            st.values = [KeyValue(key="age_s", value=f"{age:.3f}"),
                         KeyValue(key="received", value=str(self._counts.get(kind, 0))),
                         KeyValue(key="rejected", value=str(self.rejected.get(kind, 0)))]
            out.append(st)
        summary = DiagnosticStatus(name=f"{me}: processing",
                                   hardware_id=self.hand.name)
        bad = sum(self.rejected.values()) + self.failed_updates
        summary.level = DiagnosticStatus.WARN if bad else DiagnosticStatus.OK
        summary.message = f"{bad} bad messages/updates skipped" if bad else "ok"
        summary.values = [KeyValue(key="ticks_processed", value=str(self.processed)),
                          KeyValue(key="ticks_dropped", value=str(self._assembler.dropped)),
                          KeyValue(key="ticks_incomplete", value=str(self._assembler.forced)),
                          KeyValue(key="failed_updates", value=str(self.failed_updates))]
        summary.values += [KeyValue(key=f"rejected.{k}", value=str(v))
                           for k, v in self.rejected.items()]
        out.append(summary)
        return out

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = self.input_statuses()
        self._diag_pub.publish(msg)


main = node_main(ContactDetectorNode)
NODE_CLASS = ContactDetectorNode


if __name__ == "__main__":  # `python -m grasp_nodes.nodes.contact_detector_node --ros-args ...`
    import sys

    sys.exit(main())
