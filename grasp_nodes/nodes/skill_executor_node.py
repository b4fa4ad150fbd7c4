"""`skill_executor` node: the grasping skills (grasp_nodes.core.skills) as ROS services.

- One service per registered skill at `/skills/<name>` (grasp_interfaces/RunSkill). A request
  with no target and no object estimate means "use perception" (the latest overhead camera
  image → segmentation → ellipse fit, §5.4.1, plus the configured perception error model).
- `/skills/cancel` (std_srvs/Trigger) aborts the running skill safely.
- `/skills/state` (grasp_interfaces/SkillFeedback): every tick while a skill runs, 1 Hz idle.
- One skill at a time: a request while busy is refused with a reason (accepted = false).

Every control tick (one `/sim/tick` plus its sensor messages, rebuilt with TickAssembler, and
the contact detector's `/contacts` of the same tick) is answered with one ControlCommand on
`/control/command` — a hold command when idle — so the simulator's lockstep never stalls on us.
If `/contacts` does not arrive within `contacts_timeout_s` (wall) the tick is answered without
it: a running skill is aborted ("contact_detector silent") and the arm stopped / hand opened,
exactly as the in-process runner does on a stale sensor.

Service calls block until the skill ends, so the node needs a multi-threaded executor: the
services run in a reentrant callback group, ticks in their own group. `node_main` spins this
node on rclpy's MultiThreadedExecutor because of NEEDS_MULTI_THREADED_EXECUTOR.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import OrderedDict

import numpy as np
from grasp_interfaces.msg import ContactState, ControlCommand, SkillFeedback
from grasp_interfaces.srv import RunSkill
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger

from grasp_nodes import ros_conversions as rc
from grasp_nodes.core.errors import GraspNodesError, SkillError
from grasp_nodes.core.force_metrics import PlanarForceMonitor
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd, SensorBatch
from grasp_nodes.core.planar_orientation import planar_yaw
from grasp_nodes.core.skills import SKILLS, SkillRequest, SkillResult, make_skill
from grasp_nodes.core.skills.base import open_hand_cmd
from grasp_nodes.launch.component import node_main, stop_requested
from grasp_nodes.nodes.contact_msgs import contact_state_from_msg

QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
SAFE_OPEN_S = 0.5  # as grasp_nodes.core.skills.runner: stop + open for this long on abort


class _Run:
    """The running skill and its bookkeeping (owned by the tick callback)."""

    def __init__(self, skill, request: SkillRequest) -> None:
        self.skill = skill
        self.request = request
        self.started = False
        self.forces = PlanarForceMonitor()
        self.safe_ticks_left = 0
        self.done = threading.Event()
        self.result: SkillResult | None = None
        self.cancel_reason = ""
        self.started_wall = time.monotonic()


class SkillExecutorNode(Node):
    """Grasping skills as services /skills/<name>; one at a time; safe abort."""

    NEEDS_MULTI_THREADED_EXECUTOR = True

    def __init__(self, **kwargs) -> None:
        super().__init__("skill_executor", **kwargs)
        self._declare_parameters()
        self._hand_name = ""
        self._hand = None
        self._set_hand(self.get_parameter("hand").value)
        self._lock = threading.Lock()
        self._run: _Run | None = None
        self._asm = rc.TickAssembler()
        self._contacts: OrderedDict[int, ContactState] = OrderedDict()
        self._waiting: OrderedDict[int, tuple[SensorBatch, float]] = OrderedDict()
        self._image: Image | None = None
        self._camera_info: CameraInfo | None = None
        self._last_input_wall = time.monotonic()
        self._held_tick: tuple[SensorBatch, ContactState | None] | None = None
        self._tick_lock = threading.RLock()
        self._last_cmd: ControlCommand | None = None
        self._last_arm_pose: np.ndarray | None = None
        ticks = MutuallyExclusiveCallbackGroup()
        services = ReentrantCallbackGroup()
        self._cmd_pub = self.create_publisher(ControlCommand, rc.TOPICS["command"], QOS)
        self._state_pub = self.create_publisher(SkillFeedback, "/skills/state", 10)
        self._subscribe_inputs(ticks)
        for name in sorted(SKILLS):
            self.create_service(RunSkill, f"/skills/{name}",
                                lambda req, resp, n=name: self._on_run(n, req, resp),
                                callback_group=services)
        self.create_service(Trigger, "/skills/cancel", self._on_cancel, callback_group=services)
        self.create_timer(0.02, self._on_watchdog, callback_group=ticks)
        self.create_timer(1.0, self._publish_idle_state, callback_group=ticks)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f"skill_executor up: hand={self._hand_name}, skills: "
                               f"{', '.join(sorted(SKILLS))}")

    # ---- set-up ---------------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        def rng(desc: str, lo: float, hi: float) -> ParameterDescriptor:
            return ParameterDescriptor(description=desc, floating_point_range=[
                FloatingPointRange(from_value=lo, to_value=hi)])

        d = self.declare_parameter
        d("hand", "ihy", ParameterDescriptor(description="hand the skills drive (as sim_bridge)"))
        d("answer_when_idle", True, ParameterDescriptor(
            description="answer ticks with hold commands while no skill runs; false keeps a "
            "lockstep simulator at its current tick until a skill starts (trial scripts: "
            "the skill then sees exactly the ticks an in-process run sees)"))
        d("contacts_timeout_s", 2.0, rng("wall s to wait for /contacts of a tick", 0.05, 60.0))
        d("perception.centroid_sigma_m", 0.0, rng("perception error: centroid sigma", 0.0, 0.2))
        d("perception.axis_sigma_rad", 0.0, rng("perception error: axis sigma", 0.0, 1.6))
        d("perception.bias_x_m", 0.0, rng("perception error: centroid bias x", -0.2, 0.2))
        d("perception.bias_y_m", 0.0, rng("perception error: centroid bias y", -0.2, 0.2))
        d("perception.bias_yaw_rad", 0.0, rng("perception error: axis bias", -1.6, 1.6))
        d("perception.self_filter_radius_m", 0.15, rng(
            "mask this radius around the measured palm position out of the camera image "
            "(the hand is not the object); 0 = off", 0.0, 1.0))
        d("perception.seed", 0, ParameterDescriptor(description="perception error seed"))
        d("perception.image_wait_s", 30.0, rng(
            "wall s an empty request waits for the first overhead image (the camera runs at a "
            "low sim-time rate and the one at load time may precede our subscription)",
            0.0, 600.0))

    def _subscribe_inputs(self, group) -> None:
        types = rc.message_types()
        for kind, msg_type in types.items():
            self.create_subscription(msg_type, rc.TOPICS[kind],
                                     lambda m, k=kind: self._on_input(k, m), QOS,
                                     callback_group=group)
        self.create_subscription(ContactState, rc.TOPICS["contacts"], self._on_contacts, QOS,
                                 callback_group=group)
        self.create_subscription(Image, "/camera/overhead/image_raw", self._on_image, 2,
                                 callback_group=group)
        self.create_subscription(CameraInfo, "/camera/overhead/camera_info",
                                 self._on_camera_info, 2, callback_group=group)

    def _set_hand(self, name: str) -> None:
        from sim_bridge.hands.base import create_hand

        self._hand = create_hand(name).info()
        self._hand_name = name

    def _on_set_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult

        for p in params:
            if p.name == "hand":
                if self._run is not None:
                    return SetParametersResult(successful=False,
                                               reason="cannot change hand while a skill runs")
                try:
                    self._set_hand(str(p.value))
                except GraspNodesError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            elif isinstance(p.value, float) and not math.isfinite(p.value):
                return SetParametersResult(successful=False, reason=f"{p.name} must be finite")
        return SetParametersResult(successful=True)

    # ---- inputs and ticks -----------------------------------------------------------------
    def _on_input(self, kind: str, msg) -> None:
        try:
            self._asm.add(kind, msg)
            for tick in self._asm.pop_repeats():
                if self._last_cmd is not None and self._last_cmd.tick == tick:
                    self._cmd_pub.publish(self._last_cmd)  # our answer was lost: repeat it
            for batch in self._asm.pop_complete():
                self._waiting[batch.tick] = (batch, time.monotonic())
                if batch.arm_pose is not None:
                    self._last_arm_pose = batch.arm_pose
        except (ValueError, KeyError, IndexError, AttributeError) as exc:
            self.get_logger().warning(f"bad {kind} message skipped: {exc}",
                                      throttle_duration_sec=2.0)
            return
        self._last_input_wall = time.monotonic()
        self._answer_ready_ticks()

    def _on_contacts(self, msg: ContactState) -> None:
        self._contacts[int(msg.tick)] = msg
        while len(self._contacts) > 100:
            self._contacts.popitem(last=False)
        self._answer_ready_ticks()

    def _on_image(self, msg: Image) -> None:
        self._image = msg

    def _on_camera_info(self, msg: CameraInfo) -> None:
        self._camera_info = msg

    def _answer_ready_ticks(self, timed_out: bool = False) -> None:
        timeout = self.get_parameter("contacts_timeout_s").value
        while self._waiting:
            tick, (batch, since) = next(iter(self._waiting.items()))
            msg = self._contacts.pop(tick, None)
            if msg is None and not self._safe_stopping():
                # nothing is at stake while idle: wait for the detector as long as it takes
                started = self._run.started_wall if self._run is not None else None
                waited_from = since if started is None else max(since, started)
                if started is None or not (timed_out and time.monotonic() - waited_from
                                           > timeout):
                    return
            del self._waiting[tick]
            self._answer(batch, msg)

    def _safe_stopping(self) -> bool:
        """The running skill has ended (stop + open, or its last tick): no decision depends on
        /contacts any more, so a dead detector must not stretch the safe stop by a timeout per
        tick."""
        run = self._run
        return run is not None and run.started and run.skill.done

    def _on_watchdog(self) -> None:
        self._answer_ready_ticks(timed_out=True)

    def _answer(self, batch: SensorBatch, contacts_msg: ContactState | None) -> None:
        with self._tick_lock:  # ticks and a service thread releasing a held tick
            self._answer_locked(batch, contacts_msg)

    def _answer_locked(self, batch: SensorBatch, contacts_msg: ContactState | None) -> None:
        contacts = contact_state_from_msg(contacts_msg, self._hand) if contacts_msg else None
        run = self._run
        if run is None:
            if not self.get_parameter("answer_when_idle").value:
                self._held_tick = (batch, contacts_msg)
                return
            cmd = ControlCmd(batch.tick, ArmCmd("hold"), HandCmd("hold"))
        else:
            cmd = self._tick_skill(run, batch, contacts)
        self._last_cmd = rc.command_msg(cmd, batch.t)
        self._cmd_pub.publish(self._last_cmd)

    def _tick_skill(self, run: _Run, batch: SensorBatch, contacts) -> ControlCmd:
        skill = run.skill
        run.forces.update(batch.wrench)
        if not run.started:
            run.started = True
            try:
                skill.start(run.request, self._hand, batch.t)
            except GraspNodesError as exc:
                skill.result = SkillResult(skill.name, False, "rejected", str(exc))
                return self._end(run, batch)
        if not skill.done:
            reason = run.cancel_reason
            if contacts is None:
                wait = self.get_parameter("contacts_timeout_s").value
                reason = reason or (f"contact_detector silent: no /contacts for tick "
                                    f"{batch.tick} within {wait} s")
            elif contacts.error_state == "sensor_stale":
                reason = reason or f"sensor stale: {contacts.error_detail}"
            if reason:
                skill.cancel(reason, batch.t)
                run.safe_ticks_left = max(1, math.ceil(SAFE_OPEN_S / self._period(batch)))
            else:
                try:
                    cmd = skill.tick(batch, contacts, batch.t)
                    self._publish_state(skill, batch.t, busy=True)
                    return cmd
                except Exception as exc:  # a skill bug must still leave the robot safe
                    self.get_logger().error(f"skill {skill.name} raised: {exc!r}")
                    skill.cancel(f"skill raised {type(exc).__name__}: {exc}", batch.t)
                    run.safe_ticks_left = max(1, math.ceil(SAFE_OPEN_S / self._period(batch)))
        if run.safe_ticks_left > 0:
            run.safe_ticks_left -= 1
            return ControlCmd(batch.tick, ArmCmd("stop"), open_hand_cmd(self._hand))
        return self._end(run, batch)

    def _period(self, batch: SensorBatch) -> float:
        return 0.01 if batch.piezo is None else batch.piezo.period * batch.piezo.n_samples

    def _end(self, run: _Run, batch: SensorBatch) -> ControlCmd:
        result = run.skill.result
        result.max_planar_force_n = (run.forces.max_n if run.forces.n_samples
                                     else float("nan"))
        run.result = result
        self._publish_state(run.skill, batch.t, busy=False)
        with self._lock:
            self._run = None
        run.done.set()
        if result.outcome == "aborted":  # keep the safe command: arm stopped, hand open
            return ControlCmd(batch.tick, ArmCmd("stop"), open_hand_cmd(self._hand))
        return ControlCmd(batch.tick, ArmCmd("hold"), HandCmd("hold"))

    def _publish_state(self, skill, t: float, busy: bool) -> None:
        msg = SkillFeedback(skill=skill.name, state=skill.state, busy=busy,
                            elapsed_s=float(t - skill.t_start))
        msg.header.stamp = rc.to_time(t)
        if skill.result is not None:
            msg.detail = f"{skill.result.outcome}: {skill.result.reason}"
        self._state_pub.publish(msg)

    def _publish_idle_state(self) -> None:
        if self._run is None:
            self._state_pub.publish(SkillFeedback(skill="", state="idle", busy=False))

    # ---- services -------------------------------------------------------------------------
    def _on_run(self, name: str, request: RunSkill.Request, response: RunSkill.Response):
        try:
            skill, skill_request = self._prepare(name, request)
        except (GraspNodesError, ValueError) as exc:
            return self._refuse(response, name, str(exc))
        with self._lock:
            if self._run is not None:
                return self._refuse(response, name,
                                    f"busy: {self._run.skill.name} is running (one skill at a "
                                    "time; call /skills/cancel to stop it)")
            run = self._run = _Run(skill, skill_request)
        self.get_logger().info(f"skill {name} started")
        # under the tick lock: a tick callback that read `_run` as None just before we set it
        # has finished holding its tick by now (or sees the run), so no tick is left held
        # while a skill waits for it (a lockstep stall)
        with self._tick_lock:
            held, self._held_tick = self._held_tick, None
            if held is not None:  # the simulator waits on this tick: start the skill on it
                self._answer_locked(*held)
        while not run.done.wait(0.1):
            if not self.context.ok() or stop_requested():  # no more ticks will run
                return self._refuse(response, name, "skill_executor is shutting down")
        result = run.result
        self.get_logger().info(f"skill {name}: {result.outcome} ({result.reason})")
        response.accepted = True
        response.result = _result_msg(result)
        return response

    def _prepare(self, name: str, request: RunSkill.Request):
        if name not in SKILLS:
            raise SkillError(f"unknown skill {name!r}")
        if len(request.param_names) != len(request.param_values):
            raise SkillError("param_names and param_values differ in length")
        overrides = _parse_overrides(request.param_names, request.param_values)
        skill = make_skill(name, overrides)
        if not skill.supports(self._hand_name):
            raise SkillError(f"skill {name!r} runs on {list(skill.hands)}, the hand here is "
                             f"{self._hand_name!r}")
        timeout = float(request.timeout_s) if request.timeout_s > 0 else None
        if request.has_target:
            p, q = request.target.position, request.target.orientation
            yaw = planar_yaw(q.x, q.y, q.z, q.w, "target orientation")  # refuses a zero quaternion
            target = (p.x, p.y, p.z, yaw)
            if not all(math.isfinite(v) for v in target):
                raise SkillError(f"target pose must be finite, got {target}")
            skill_request = SkillRequest(target=target, params=overrides, timeout_s=timeout)
        else:
            if request.has_object_estimate:
                estimate = _estimate_from_msg(request.object_estimate)
            else:
                estimate = self._perceive()
            skill_request = SkillRequest(estimate=estimate, params=overrides, timeout_s=timeout)
        # validate now (workspace, timeout, estimate), so a bad request is refused with
        # accepted = false instead of failing at the first tick (which would cost a sim tick)
        make_skill(name, overrides).start(skill_request, self._hand, 0.0)
        return skill, skill_request

    def _perceive(self):
        from grasp_nodes.core.perception import PerceptionErrorModel, estimate_object
        from sim_bridge.sensors.camera import make_pixel_to_world

        wait_s = float(self.get_parameter("perception.image_wait_s").value)
        deadline = time.monotonic() + wait_s
        while (self._image is None or self._camera_info is None) and \
                time.monotonic() < deadline and self.context.ok() and not stop_requested():
            time.sleep(0.05)  # a service thread: the ticks group keeps receiving meanwhile
        if self._image is None or self._camera_info is None:
            raise SkillError("empty request (use perception) but no overhead camera image "
                             f"has arrived on /camera/overhead/image_raw within {wait_s} s")
        image = rc.image_from_msg(self._image)
        intrinsics = rc.intrinsics_from_camera_info(self._camera_info)
        image = self._self_filter(image, intrinsics)
        estimate = estimate_object(image, make_pixel_to_world(intrinsics))
        g = self.get_parameter
        model = PerceptionErrorModel(
            g("perception.centroid_sigma_m").value, g("perception.axis_sigma_rad").value,
            (g("perception.bias_x_m").value, g("perception.bias_y_m").value),
            g("perception.bias_yaw_rad").value,
            rng=np.random.default_rng(int(g("perception.seed").value)))
        return model.apply(estimate)

    def _self_filter(self, image: np.ndarray, intrinsics: dict) -> np.ndarray:
        """Paint the robot's own hand out of the image (robot self-filtering): the camera sees
        the hand too, and the thesis' segmentation (§5.4.1) would take it for the object. The
        hand's place comes from the arm's own measured pose, never from ground truth."""
        from sim_bridge.sensors.camera import world_to_pixel

        radius = float(self.get_parameter("perception.self_filter_radius_m").value)
        pose = self._last_arm_pose
        if radius <= 0.0 or pose is None:
            return image
        centre = world_to_pixel(np.array([[pose[0], pose[1], 0.0]]), intrinsics)[0]
        edge = world_to_pixel(np.array([[pose[0] + radius, pose[1], 0.0]]), intrinsics)[0]
        r_px = abs(edge[0] - centre[0])
        v, u = np.mgrid[0:image.shape[0], 0:image.shape[1]]
        inside = (u - centre[0]) ** 2 + (v - centre[1]) ** 2 <= r_px ** 2
        out = image.copy()
        out[inside] = np.median(image.reshape(-1, 3), axis=0).astype(image.dtype)  # table
        return out

    def _refuse(self, response: RunSkill.Response, name: str, reason: str):
        self.get_logger().warning(f"skill {name} refused: {reason}")
        response.accepted = False
        response.result.skill = name
        response.result.outcome = "rejected"
        response.result.reason = reason
        response.result.max_planar_force_n = float("nan")
        return response

    def _on_cancel(self, _request, response: Trigger.Response):
        run = self._run
        if run is None:
            response.success, response.message = False, "no skill is running"
            return response
        run.cancel_reason = "cancelled by /skills/cancel"
        response.success, response.message = True, f"cancelling {run.skill.name}"
        return response


def _parse_overrides(names, values) -> dict:
    """Parameter overrides from the request's YAML scalars; SkillError on malformed YAML."""
    import yaml

    out = {}
    for key, text in zip(names, values, strict=True):
        try:
            out[key] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise SkillError(f"parameter {key!r}: value {text!r} is not a YAML scalar "
                             f"({type(exc).__name__})") from None
    return out


def _estimate_from_msg(msg):
    from grasp_nodes.core.perception import ObjectEstimate

    values = (msg.centroid.x, msg.centroid.y, msg.major_axis_yaw_rad)
    if not all(math.isfinite(v) for v in values):
        raise SkillError(f"object estimate must be finite, got {values}")
    return ObjectEstimate(centroid_xy=(msg.centroid.x, msg.centroid.y),
                          major_axis_yaw=msg.major_axis_yaw_rad,
                          major_axis_length=msg.major_axis_length_m,
                          minor_axis_length=msg.minor_axis_length_m,
                          height_m=msg.height_m)


def _result_msg(result: SkillResult):
    from grasp_interfaces.msg import SkillResult as SkillResultMsg

    msg = SkillResultMsg()
    msg.skill, msg.success, msg.outcome, msg.reason = (result.skill, bool(result.success),
                                                       result.outcome, result.reason)
    msg.max_planar_force_n = float(result.max_planar_force_n)
    msg.duration_s = float(result.duration_s)
    msg.state_trace = [f"{t:.3f}:{s}" for t, s in result.state_trace]
    msg.final_contacts.links = []
    d = result.as_dict()
    msg.extra_json = json.dumps({"final_contacts": d["final_contacts"], **d["extra"]})
    return msg


main = node_main(SkillExecutorNode)


if __name__ == "__main__":
    import sys

    sys.exit(main())
