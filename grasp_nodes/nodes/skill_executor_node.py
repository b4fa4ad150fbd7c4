"""`skill_executor` node: the grasping skills (grasp_nodes.core.skills) as ROS services and
actions, and the hand as a control_msgs GripperCommand action.

- One service per registered skill at `/skills/<name>` (grasp_interfaces/RunSkill). A request
  with no target and no object estimate means "use perception" (the latest overhead camera
  image of the current scene → segmentation → ellipse fit, §5.4.1, plus the configured
  perception error model).
- `/skills/cancel` (std_srvs/Trigger) aborts the running skill safely and answers once the
  executor is idle again: after the safe stop (SAFE_OPEN_S of ticks), or, if the ticks have
  stopped, when the watchdog ends the skill.
- `/skills/scene_change` (grasp_interfaces/SceneChange): the simulator asks before and tells
  after a scene load or reset. BEGIN is refused ("busy: ...") while a skill runs unless the
  request says abort_running; then the skill is aborted through the safe stop first. From BEGIN
  to END no skill is accepted; after END skills start on ticks of the new epoch only.
- `/skills/state` (grasp_interfaces/SkillFeedback): every tick while a skill runs, 1 Hz idle.
- `/diagnostics` (diagnostic_msgs/DiagnosticArray, every INTAKE_PERIOD_S of wall time): the tick
  intake since start ("skill_executor: tick intake"): ticks announced (SimTicks received, each
  tick once), assembled (all their messages came; the rest lost one or were left incomplete),
  answered, passed over, and the wall wait for /contacts (median, 95th percentile).
- One skill at a time: a request while busy is refused with a reason (accepted = false).
- The same skills as actions `/skills/<name>/run` (grasp_interfaces/action/RunSkill) and the
  hand as `/gripper_controller/gripper_cmd` (control_msgs/action/GripperCommand, a
  core.skills.gripper_motion run): nodes/skill_actions.py. Services and actions start, cancel
  and end a run through the same methods (`start_skill`, `start_gripper`, `abort`,
  `wait_done`), so the busy rule, the safe stop and the watchdog are one code path. Action
  feedback is the tick's SkillFeedback every `action_feedback_every` control ticks.

Every control tick (one `/sim/tick` plus its sensor messages, rebuilt with TickAssembler, and
the contact detector's `/contacts` of the same (epoch, tick)) is answered with one
ControlCommand on `/control/command` — a hold command when idle — so the simulator's lockstep
goes on. While no skill runs those holds are paced (`idle_real_time_factor`, default 0.1: one
lockstep tick per 0.1 s of wall time; docs/design.md "Idle pacing"): a tick waits, held, until
it is due (the 50 Hz watchdog timer releases it), so an idle graph costs a fraction of a core
instead of stepping its world as fast as the machine goes. A skill started meanwhile starts at
once on the held tick; a source that moves on without our answer (a bag played into the graph,
a real-time simulator) is not paced. If `/contacts` does not arrive within
`contacts_timeout_s` (wall) the tick is answered without it: a running skill is aborted
("contact_detector silent") and the arm stopped / hand opened, exactly as the in-process runner
does on a stale sensor. Until the first `/contacts` of this node's life that wait is
`detector_start_timeout_s` instead: on a freshly launched graph under load, DDS discovery
between a new detector and a new executor took longer than 2 s once (CI emulation ci11, session
11: the first skill of a fresh trial graph aborted "no /contacts for tick 0 within 2.0 s", 0.16 s
after the executor came up), and a detector that has not yet been heard from is not a dead one.

Epochs (docs/design.md "Epochs and ticks"): a tick of a newer epoch means the scene was
replaced; ticks, contact states and images of older epochs are dropped, the hand follows
SimTick.hand, and a skill still running on the old scene (a scene change nobody asked us
about) ends "aborted" at once. Watchdog: a running skill that gets no tick for
`tick_timeout_s` of wall time ends with outcome "stalled" (its sim-time limit cannot fire
without ticks) and the executor is idle again; a tick that came and waits for its /contacts
is not a stall (contacts_timeout_s bounds that wait).

Service calls block until the skill ends, while the ticks must keep flowing (~1,000 messages
per second under real-time pacing). The services therefore live on a node of their own,
`skill_executor_services`, spun by a MultiThreadedExecutor on a thread of their own
(runtime.BlockingServiceHost); this node (subscriptions, timers, parameters) spins on the
EventsExecutor like every other node. On rclpy's MultiThreadedExecutor with the ticks in one
mutually exclusive group it took ~15 % of a real-time tick stream on this machine and answered
7 % of the ticks (bench/executor_intake.py; docs/status.md, issue 16).
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_interfaces.msg import ContactState, ControlCommand, SkillFeedback
from grasp_interfaces.msg import ObjectEstimate as ObjectEstimateMsg
from grasp_interfaces.msg import SkillResult as SkillResultMsg
from grasp_interfaces.srv import RunSkill, SceneChange
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from grasp_nodes import ros_conversions as rc
from grasp_nodes.core.errors import ConfigError, GraspNodesError, SkillError
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd, SensorBatch
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec
from grasp_nodes.core.perception import ObjectEstimate, PerceptionErrorModel, estimate_object
from grasp_nodes.core.pinhole import make_pixel_to_world, straight_down_camera_xyz, world_to_pixel
from grasp_nodes.core.planar_orientation import planar_yaw
from grasp_nodes.core.ros_names import frame_prefix
from grasp_nodes.core.skills import SKILLS, SkillRequest, SkillResult, make_skill
from grasp_nodes.core.skills.gripper_motion import GripperGoal, GripperMotion
from grasp_nodes.core.skills.runner import RunnerCancel, SkillRun
from grasp_nodes.core.skills.safe_stop import safe_stop_cmd
from grasp_nodes.nodes.contact_msgs import contact_state_from_msg
from grasp_nodes.nodes.estimate_msgs import (
    ESTIMATE_FRAME,
    estimate_from_msg,
    estimate_msg,
    estimate_transform,
)
from grasp_nodes.nodes.param_declare import declare_schema
from grasp_nodes.nodes.robot_frames import LATCHED_QOS, TF_QOS
from grasp_nodes.nodes.runtime import BlockingServiceHost, node_main, wall_timer
from grasp_nodes.nodes.scene_change import SERVICE as SCENE_CHANGE_SERVICE
from grasp_nodes.nodes.skill_actions import SkillActions
from grasp_nodes.nodes.static_frames import StaticFrames

QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
MAX_PARAM_TEXT = 256  # characters of one RunSkill.param_values entry
# END may name an epoch this far past the newest tick seen: the simulator announces the new
# epoch's first tick before END, and this node's tick handling may lag a change behind under load
EPOCH_LEAD = 2
WAIT_POLL_S = 0.05  # service threads poll their condition this often (ticks run meanwhile)
MAX_WAITING = 500  # assembled ticks held for their /contacts (bounded: a real-time simulator)
INTAKE_PERIOD_S = 5.0  # /diagnostics period (wall)
# the service host's worker threads: a running action's execute callback, a goal waiting for
# perception, /skills/cancel and /skills/scene_change each hold one while they wait, and an
# action cancel must still find a free one (it is acknowledged at once)
HOST_WORKERS = 8
# idle pacing (idle_real_time_factor): the slowest allowed idle rate keeps one idle tick within
# 0.2 s of wall time at 10 ms ticks, well inside the simulator's lockstep_resend_s (0.5 s: a
# longer hold would make it re-publish the whole tick) and the contact detector's 2 s
# staleness report; after a stop (a skill, a machine busy elsewhere) the idle ticks catch up
# at most this many ticks at once, then the schedule restarts from now
IDLE_MIN_FACTOR = 0.05
IDLE_MAX_DEBT_TICKS = 5


def _idle_factor_rule(value: float) -> None:
    if 0.0 < value < IDLE_MIN_FACTOR:
        raise ConfigError(f"parameter 'idle_real_time_factor' must be 0 (unpaced) or "
                          f">= {IDLE_MIN_FACTOR:g}, got {value!r}")


# The node's parameters (config/skill_executor.yaml documents them; test/test_param_schema.py
# holds the file to this table). Skill parameters are per skill (core.skills, per request).
PARAMS = ParamSchema("skill_executor", (
    ParamSpec("hand", "ihy", "hand the skills drive (as sim_bridge); follows SimTick.hand"),
    ParamSpec("answer_when_idle", True,
              "answer ticks with hold commands while no skill runs; false keeps a lockstep "
              "simulator at its current tick until a skill starts (trial scripts: the skill "
              "then sees exactly the ticks an in-process run sees)"),
    ParamSpec("idle_real_time_factor", 0.1,
              "while no skill runs, answer a lockstep simulator's ticks no faster than this "
              "many sim s per wall s: 0.1 = 10 idle ticks per wall s at 10 ms ticks (sensors, "
              "/clock and /tf keep flowing for viewers and watchdogs; nothing acts on an idle "
              "world); 0 = every idle tick at once, as fast as the graph goes. A skill starts "
              "at once on the tick held for it and runs lockstep as fast as it can",
              lo=0.0, hi=100.0, rule=_idle_factor_rule,
              rule_text=f"0 (unpaced) or >= {IDLE_MIN_FACTOR:g}",
              source="measured: an unpaced idle default graph ran 0.23-0.47x real time at "
                     "0.5-1.2 cores on the 2-core machine (bench/idle_graph_cost.py, session 12)"),
    ParamSpec("contacts_timeout_s", 2.0, "wall s to wait for /contacts of a tick",
              lo=0.05, hi=60.0),
    ParamSpec("detector_start_timeout_s", 30.0,
              "wall s a running skill waits for the first /contacts this node ever gets "
              "(a freshly launched detector still being discovered), instead of "
              "contacts_timeout_s; after the first, contacts_timeout_s", lo=0.05, hi=600.0),
    ParamSpec("tick_timeout_s", 5.0,
              "watchdog: a running skill that gets no control tick for this many wall s ends "
              "'stalled' (its own time limit counts sim time, which stops with the ticks)",
              lo=0.1, hi=600.0),
    ParamSpec("scene_change_timeout_s", 60.0,
              "wall s after /skills/scene_change BEGIN without END at which skills are "
              "accepted again (a simulator that died mid-change must not lock the executor); "
              "also how long a request waits for the first tick of the current scene",
              lo=1.0, hi=3600.0),
    ParamSpec("action_feedback_every", 10,
              "action feedback (RunSkill, GripperCommand) every this many control ticks of the "
              "running skill (10 ms ticks: 10 = 10 Hz); /skills/state stays at every tick",
              lo=1, hi=1000),
    ParamSpec("frame_prefix", "", "the simulator's frame_prefix ('left/'): the camera's pose "
              "is looked up in <prefix>world", read_only=True),
    *(ParamSpec(f"gripper.{key}", spec.default, f"GripperCommand: {spec.doc}", lo=spec.lo,
                hi=spec.hi, source="core.skills.gripper_motion.GripperMotion.PARAMS")
      for key, spec in GripperMotion.all_params().items()),
    ParamSpec("perception.centroid_sigma_m", 0.0, "perception error: centroid sigma",
              lo=0.0, hi=0.2, source="§6.2 variation budget"),
    ParamSpec("perception.axis_sigma_rad", 0.0, "perception error: axis sigma",
              lo=0.0, hi=1.6, source="§6.2 variation budget"),
    ParamSpec("perception.bias_x_m", 0.0, "perception error: centroid bias x",
              lo=-0.2, hi=0.2, source="§6.2 variation budget"),
    ParamSpec("perception.bias_y_m", 0.0, "perception error: centroid bias y",
              lo=-0.2, hi=0.2, source="§6.2 variation budget"),
    ParamSpec("perception.bias_yaw_rad", 0.0, "perception error: axis bias",
              lo=-1.6, hi=1.6, source="§6.2 variation budget"),
    ParamSpec("perception.self_filter_radius_m", 0.15,
              "mask this radius around the measured palm position out of the camera image "
              "(the hand is not the object); 0 = off", lo=0.0, hi=1.0),
    ParamSpec("perception.seed", 0, "perception error seed"),
    ParamSpec("perception.image_wait_s", 30.0,
              "wall s an empty request waits for an overhead image of the current scene (the "
              "camera runs at a low sim-time rate; the simulator renders one at every scene "
              "start, which may precede our subscription)", lo=0.0, hi=600.0),
))


class _IntakeStats:
    """How much of the tick stream reached the skills (/diagnostics; issue 16)."""

    def __init__(self) -> None:
        self.announced = 0  # SimTicks received with a tick number new in their epoch
        self.assembled = self.answered = self.passed_over = 0
        self._newest: tuple[int, int] = (-1, -1)  # (epoch, tick) of the newest SimTick
        self.contacts_wait: deque[float] = deque(maxlen=2000)  # wall s, latest ticks

    def on_sim_tick(self, msg) -> None:
        key = (int(getattr(msg, "epoch", 0)), int(msg.tick))
        if key > self._newest:  # not a re-announcement (lockstep) nor an older epoch's
            self.announced += 1
            self._newest = key

    def status(self, node: str = "skill_executor") -> DiagnosticStatus:
        """`node`: the status name's node part (its namespace included: /diagnostics is one
        global topic for every graph on the domain)."""
        waits = np.asarray(self.contacts_wait, dtype=float)

        def pct(q: float) -> str:
            return f"{1000 * np.percentile(waits, 100 * q, method='lower'):.1f}" if waits.size \
                else "nan"

        # a few may still be assembling; more: a message lost, the tick left incomplete
        incomplete = self.announced - self.assembled
        values = {"ticks_announced": self.announced, "ticks_assembled": self.assembled,
                  "ticks_answered": self.answered, "ticks_passed_over": self.passed_over,
                  "contacts_wait_ms_p50": pct(0.5), "contacts_wait_ms_p95": pct(0.95)}
        return DiagnosticStatus(
            level=DiagnosticStatus.OK if incomplete <= 2 else DiagnosticStatus.WARN,
            name=f"{node}: tick intake",
            message=f"{self.assembled} of {self.announced} announced ticks assembled",
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


class _Run:
    """The running skill and its bookkeeping (owned by the tick callback)."""

    def __init__(self, skill, request: SkillRequest, min_epoch: int) -> None:
        self.skill = skill
        self.request = request
        self.min_epoch = min_epoch  # starts on a tick of this epoch or later
        self.epoch: int | None = None  # the epoch it started in
        self.started = False
        # the runner's per-tick step (core.skills.runner): abort rules, skill tick, safe stop
        self.cancel = RunnerCancel()  # set by abort() from a service thread (tick lock held)
        self.steps = SkillRun(skill, self.cancel)
        self.done = threading.Event()
        self.result: SkillResult | None = None
        self.started_wall = time.monotonic()
        self.last_tick_wall = self.started_wall  # watchdog: wall time of its latest tick
        self.last_t = 0.0  # sim time of its latest tick
        self.last_cmd: ControlCmd | None = None  # its latest command (from a tick with contacts)
        self.last_contacts_wall = self.started_wall  # wall time of its latest tick with contacts
        self.passed_over = 0  # ticks answered without it: the detector skipped their /contacts
        self.ticks = 0  # control ticks it was ticked on (action feedback decimation)
        # action feedback: called from the tick callback with the tick's SkillFeedback
        self.on_feedback: Callable[[SkillFeedback], None] | None = None


class SkillExecutorNode(Node):
    """Grasping skills as services /skills/<name>; one at a time; safe abort; watchdog."""

    def __init__(self, **kwargs) -> None:
        super().__init__("skill_executor", **kwargs)
        declare_schema(self, PARAMS, self._on_set_parameters)
        self._frame_prefix = frame_prefix(str(self.get_parameter("frame_prefix").value))
        self._world_frame = self._frame_prefix + "world"
        self._hand_name = ""
        self._hand = None
        self._set_hand(self.get_parameter("hand").value)
        self._lock = threading.Lock()  # _run, the scene gate, _min_epoch
        self._run: _Run | None = None
        self._gate_since: float | None = None  # wall time a scene change began (None: open)
        self._min_epoch = 0
        self._asm = rc.TickAssembler()
        self._scene_epoch: int | None = None  # the epoch whose start is fully handled
        self._contacts: OrderedDict[tuple[int, int], ContactState] = OrderedDict()
        self._heard_detector = False  # any /contacts yet (detector_start_timeout_s until then)
        self._waiting: OrderedDict[tuple[int, int], tuple[SensorBatch, float]] = OrderedDict()
        self._image: Image | None = None
        self._camera_info: CameraInfo | None = None
        self._last_arm_pose: np.ndarray | None = None  # of the current epoch
        self._held_tick: tuple[SensorBatch, ContactState | None] | None = None
        self._idle_next: float | None = None  # wall time the next idle tick is due (paced)
        self._lockstep = True  # the latest SimTick's: idle pacing holds lockstep ticks only
        self._tick_lock = threading.RLock()
        self._last_cmd: ControlCommand | None = None
        self._last_batch_wall = -math.inf  # wall time the newest tick was assembled
        # one group: on a multi-threaded executor (a composed graph) ticks stay in order
        ticks = MutuallyExclusiveCallbackGroup()
        # relative names (the node's namespace); /diagnostics is global by ROS convention
        self._cmd_pub = self.create_publisher(ControlCommand, rc.wire("command"), QOS)
        self._state_pub = self.create_publisher(SkillFeedback, "skills/state", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # what the last skill started from perception (or a caller's estimate) believed
        self._estimate_pub = self.create_publisher(ObjectEstimateMsg, "perception/object_estimate",
                                                   LATCHED_QOS)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", TF_QOS)
        self._intake = _IntakeStats()
        self._subscribe_inputs(ticks)
        # steady clock, not the node's ROS clock: with use_sim_time:=true that stops with the
        # simulator, and the watchdog exists to see it stop (issue #16); the idle heartbeat
        # and the intake report go on too
        wall_timer(self, 0.02, self._on_watchdog, callback_group=ticks)
        wall_timer(self, 1.0, self._publish_idle_state, callback_group=ticks)
        wall_timer(self, INTAKE_PERIOD_S, self._publish_intake, callback_group=ticks)
        self._service_host = BlockingServiceHost(self, workers=HOST_WORKERS,
                                                 ros_args=kwargs.get("cli_args"))
        self._create_services(self._service_host.node)
        self._actions = SkillActions(self, self._service_host.node, sorted(SKILLS), result_msg,
                                    ros_args=kwargs.get("cli_args"))
        self._service_host.start()
        self.get_logger().info(f"skill_executor up: hand={self._hand_name}, skills: "
                               f"{', '.join(sorted(SKILLS))}")

    # ---- set-up ---------------------------------------------------------------------------
    def _create_services(self, host: Node) -> None:
        """The skill services on the host node (their own thread: they block until done)."""
        services = ReentrantCallbackGroup()
        for name in sorted(SKILLS):
            host.create_service(RunSkill, f"skills/{name}",
                                lambda req, resp, n=name: self._on_run(n, req, resp),
                                callback_group=services)
        host.create_service(Trigger, "skills/cancel", self._on_cancel, callback_group=services)
        host.create_service(SceneChange, SCENE_CHANGE_SERVICE, self._on_scene_change,
                            callback_group=services)

    def destroy_node(self) -> None:
        self._service_host.close()  # first: its callbacks use this node
        self._actions.destroy()
        super().destroy_node()

    def _subscribe_inputs(self, group) -> None:
        types = rc.message_types()
        for kind, msg_type in types.items():
            self.create_subscription(msg_type, rc.wire(kind),
                                     lambda m, k=kind: self._on_input(k, m), QOS,
                                     callback_group=group)
        self.create_subscription(ContactState, rc.wire("contacts"), self._on_contacts, QOS,
                                 callback_group=group)
        self.create_subscription(Image, "camera/overhead/image_raw", self._on_image, 2,
                                 callback_group=group)
        self.create_subscription(CameraInfo, "camera/overhead/camera_info",
                                 self._on_camera_info, 2, callback_group=group)
        self._frames = StaticFrames(self, callback_group=group)  # the camera's pose

    def _set_hand(self, name: str) -> None:
        self._hand = hand_info(name)
        self._hand_name = name

    def _on_set_parameters(self, params):
        """After PARAMS' validator: the rules that need the node's state."""
        for p in params:
            if p.name == "hand":
                if self._run is not None:
                    return SetParametersResult(successful=False,
                                               reason="cannot change hand while a skill runs")
                try:
                    self._set_hand(str(p.value))
                except GraspNodesError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # ---- inputs and ticks -----------------------------------------------------------------
    def _on_input(self, kind: str, msg) -> None:
        try:
            epoch = self._asm.epoch
            self._asm.add(kind, msg)
            if kind == "tick":
                self._intake.on_sim_tick(msg)
                self._lockstep = bool(msg.lockstep)
            if self._asm.epoch != epoch:
                self._start_epoch(epoch)
            for tick in self._asm.pop_repeats():
                last = self._last_cmd
                if last is not None and (last.epoch, last.tick) == (self._asm.epoch, tick):
                    self._cmd_pub.publish(last)  # our answer was lost: repeat it
            for batch in self._asm.pop_complete():
                self._intake.assembled += 1
                self._last_batch_wall = time.monotonic()
                self._waiting[(batch.epoch, batch.tick)] = (batch, self._last_batch_wall)
                if batch.arm_pose is not None:
                    self._last_arm_pose = batch.arm_pose
        except (ValueError, KeyError, IndexError, AttributeError) as exc:
            self.get_logger().warning(f"bad {kind} message skipped: {exc}",
                                      throttle_duration_sec=2.0)
            return
        self._answer_ready_ticks()

    def _start_epoch(self, old: int | None) -> None:
        """A new scene (docs/design.md "Epochs and ticks"): forget the old scene's ticks, end
        a skill that ran on it, follow the new scene's hand."""
        epoch = self._asm.epoch
        with self._tick_lock:
            self._waiting.clear()  # older epochs only: no tick of this one is assembled yet
            self._held_tick = None
            self._last_arm_pose = None
            for key in [k for k in self._contacts if k[0] < epoch]:
                del self._contacts[key]
            run = self._run
            if run is not None and (run.started or run.min_epoch < epoch):
                self._end_without_ticks(run, "aborted", f"the scene changed under the skill "
                                        f"(epoch {old} -> {epoch}) without asking "
                                        "/skills/scene_change; no safe stop on the new scene")
        hand = self._asm.hand
        if hand and hand != self._hand_name:
            result = self.set_parameters([Parameter("hand", Parameter.Type.STRING, hand)])[0]
            if result.successful:
                self.get_logger().info(f"epoch {epoch}: hand {hand}")
            else:
                self.get_logger().error(f"epoch {epoch}: cannot follow hand {hand!r}: "
                                        f"{result.reason}")
        self._scene_epoch = epoch  # only now may a request be prepared for this scene

    def _on_contacts(self, msg: ContactState) -> None:
        key = (int(msg.epoch), int(msg.tick))
        self._heard_detector = True
        if self._asm.epoch is not None and key[0] < self._asm.epoch:
            return  # of a scene that is gone
        self._contacts[key] = msg
        while len(self._contacts) > 100:
            self._contacts.popitem(last=False)
        self._answer_ready_ticks()

    def _on_image(self, msg: Image) -> None:
        self._image = msg

    def _on_camera_info(self, msg: CameraInfo) -> None:
        self._camera_info = msg

    def _contacts_limit(self) -> float:
        """Wall s a running skill waits for a tick's /contacts (module doc)."""
        name = "contacts_timeout_s" if self._heard_detector else "detector_start_timeout_s"
        return float(self.get_parameter(name).value)

    def _answer_ready_ticks(self, timed_out: bool = False) -> None:
        """Answer the assembled ticks in order, each with its /contacts once they came."""
        timeout = self._contacts_limit()
        while len(self._waiting) > MAX_WAITING:  # a real-time simulator does not wait for us
            self._waiting.popitem(last=False)
        while self._waiting:
            key, (batch, since) = next(iter(self._waiting.items()))
            msg = self._contacts.pop(key, None)
            if msg is None and not self._safe_stopping():
                skipped = self._contacts_skipped(key)
                if skipped and self._pass_over(batch):
                    del self._waiting[key]
                    continue
                if not skipped and not self._contacts_overdue(since, timed_out, timeout):
                    return
            del self._waiting[key]
            if msg is not None:
                self._intake.contacts_wait.append(time.monotonic() - since)
            self._answer(batch, msg)

    def _contacts_overdue(self, since: float, timed_out: bool, timeout: float) -> bool:
        """Idle: never (nothing is at stake; wait for the detector as long as it takes, it
        stays in the lockstep loop). Running: after contacts_timeout_s (then it aborts)."""
        run = self._run
        if run is None:
            return False
        return timed_out and time.monotonic() - max(since, run.started_wall) > timeout

    def _contacts_skipped(self, key: tuple[int, int]) -> bool:
        """The detector has answered a later tick: it skipped this one (it answers in tick
        order), which therefore gets no /contacts, ever. Without this an idle executor behind
        a real-time simulator waited on that tick for good."""
        return any(k[0] == key[0] and k[1] > key[1] for k in self._contacts)

    def _pass_over(self, batch: SensorBatch) -> bool:
        """Answer a skipped tick (`_contacts_skipped`) of a running skill without ticking the
        skill: with its latest command, which a real-time simulator keeps anyway when no
        command comes (hold before its first tick). Seen under real-time pacing when the
        detector lost an input message; one skipped /contacts cost a contacts_timeout_s stall
        and an abort before. Only while the skill had a tick with contacts within
        contacts_timeout_s, else (and idle, and once cancelled) False: the tick is answered
        without contacts, which aborts a running skill ("contact_detector silent")."""
        limit = float(self.get_parameter("contacts_timeout_s").value)
        with self._tick_lock:
            run = self._run
            if (run is None or batch.epoch != self._asm.epoch or batch.epoch < run.min_epoch
                    or run.skill.done or run.cancel.requested
                    or time.monotonic() - run.last_contacts_wall > limit):
                return False
            cmd = (dataclasses.replace(run.last_cmd, tick=batch.tick) if run.last_cmd
                   else ControlCmd(batch.tick, ArmCmd("hold"), HandCmd("hold")))
            run.passed_over += 1
            self._intake.passed_over += 1
            self._intake.answered += 1
            run.last_tick_wall = time.monotonic()  # ticks come: not a stalled simulator
            self._last_cmd = rc.command_msg(cmd, batch.t, batch.epoch,
                                            self._asm.epoch_start_sec)
            self._cmd_pub.publish(self._last_cmd)
        self.get_logger().warning(f"tick {batch.tick}: no /contacts (the detector answered a "
                                  "later tick); answered with the skill's latest command",
                                  throttle_duration_sec=2.0)
        return True

    def _safe_stopping(self) -> bool:
        """The running skill has ended (stop + open, or its last tick): no decision depends on
        /contacts any more, so a dead detector must not stretch the safe stop by a timeout per
        tick."""
        run = self._run
        return run is not None and run.started and run.skill.done

    def _on_watchdog(self) -> None:
        self._answer_ready_ticks(timed_out=True)
        self._release_idle_tick()
        run = self._run
        limit = float(self.get_parameter("tick_timeout_s").value)
        if run is not None and self._tick_silence(run) > limit:
            with self._tick_lock:
                if self._run is run and self._tick_silence(run) > limit:
                    self._stall(run, limit)

    def _tick_silence(self, run: _Run) -> float:
        """Wall s since a tick last reached `run` or was assembled; 0 while an assembled tick
        waits for its /contacts. That tick came: the simulator waits on our answer, so its
        wait is the contacts timeout's business (which aborts the run), not a stalled
        simulator. Also when the tick came before the run: a skill started right after the
        graph was up, on a tick 0 the detector had not answered yet (its subscriptions still
        matching under load), ended "stalled" 1 s later while the simulator re-announced
        that tick every lockstep_resend_s."""
        if self._waiting:
            return 0.0
        return time.monotonic() - max(run.last_tick_wall, self._last_batch_wall)

    def _stall(self, run: _Run, limit: float) -> None:
        """No tick for `limit` wall s: the skill ends "stalled" (the robot keeps its last
        command: without ticks nothing more can be sent)."""
        reason = f"no control tick for {limit:g} s of wall time (the simulator stalled)"
        if run.skill.done:  # it was already stopping: its outcome stands
            run.skill.result.reason += f"; safe stop cut short: {reason}"
            self._end_without_ticks(run, run.skill.result.outcome, run.skill.result.reason)
        else:
            self._end_without_ticks(run, "stalled", reason)
        self.get_logger().error(f"skill {run.skill.name}: {reason}")

    def _end_without_ticks(self, run: _Run, outcome: str, reason: str) -> None:
        """End a run from outside its ticks (watchdog, cancel before its first tick, a scene
        change): the result says why; no command is sent."""
        skill = run.skill
        if not skill.done:
            if run.started:
                skill.finish(outcome, reason, run.last_t)
            else:
                skill.result = SkillResult(skill.name, False, outcome, reason)
        self._finish(run, run.last_t)

    def _answer(self, batch: SensorBatch, contacts_msg: ContactState | None) -> None:
        with self._tick_lock:  # ticks and a service thread releasing a held tick
            self._answer_locked(batch, contacts_msg)

    def _answer_locked(self, batch: SensorBatch, contacts_msg: ContactState | None) -> None:
        if batch.epoch != self._asm.epoch:
            return  # a scene that is gone: the simulator no longer waits on it
        e0 = self._asm.epoch_start_sec
        contacts = (contact_state_from_msg(contacts_msg, self._hand, e0) if contacts_msg
                    else None)
        run = self._run
        if run is None or (not run.started and batch.epoch < run.min_epoch):
            if not self.get_parameter("answer_when_idle").value or not self._idle_due(batch):
                self._held_tick = (batch, contacts_msg)  # a skill starts on it (_launch)
                return
            cmd = ControlCmd(batch.tick, ArmCmd("hold"), HandCmd("hold"))
        else:
            cmd = self._tick_skill(run, batch, contacts)
        self._send(cmd, batch)

    def _send(self, cmd: ControlCmd, batch: SensorBatch) -> None:
        """Publish the answer to `batch`'s tick (kept for a re-announced tick's repeat)."""
        self._last_cmd = rc.command_msg(cmd, batch.t, batch.epoch, self._asm.epoch_start_sec)
        self._cmd_pub.publish(self._last_cmd)
        self._intake.answered += 1

    def _idle_due(self, batch: SensorBatch) -> bool:
        """May idle tick `batch` be answered now (idle_real_time_factor)? Lockstep ticks are
        due one per control period / factor of wall time; a real-time simulator paces itself.
        Consumes the slot when it says yes."""
        factor = float(self.get_parameter("idle_real_time_factor").value)
        if factor <= 0.0 or not self._lockstep:
            return True
        held = self._held_tick
        if held is not None and (held[0].epoch, held[0].tick) < (batch.epoch, batch.tick):
            # a newer tick while one is held: its source went on without our answer (a bag
            # played into the graph, not a lockstep simulator waiting on us), so pacing would
            # only drop answers: the held tick is answered now, and this one at once
            self._held_tick = None
            self._send(ControlCmd(held[0].tick, ArmCmd("hold"), HandCmd("hold")), held[0])
            return True
        interval = self._asm.period_s / factor
        now = time.monotonic()
        if self._idle_next is None or now - self._idle_next > IDLE_MAX_DEBT_TICKS * interval:
            self._idle_next = now  # first idle tick, or far behind: no burst to catch up
        if now < self._idle_next:
            return False
        self._idle_next += interval
        return True

    def _release_idle_tick(self) -> None:
        """Answer the tick held by idle pacing once it is due (from the 50 Hz watchdog; a
        tick held for answer_when_idle false waits for a skill instead)."""
        if self._held_tick is None or not self.get_parameter("answer_when_idle").value:
            return
        with self._tick_lock:
            held, self._held_tick = self._held_tick, None
            if held is not None:
                self._answer_locked(*held)  # answered if due, else held again

    def _tick_skill(self, run: _Run, batch: SensorBatch, contacts) -> ControlCmd:
        """One control tick of the running skill: the runner's step (the same abort rules
        and safe stop as run_skill), then, once the run is over, its last tick (_end)."""
        skill = run.skill
        run.last_tick_wall, run.last_t = time.monotonic(), float(batch.t)
        if not run.started:
            run.started, run.epoch = True, batch.epoch
            try:
                run.steps.begin(run.request, self._hand, self._asm.period_s, batch.t)
            except GraspNodesError as exc:
                skill.result = SkillResult(skill.name, False, "rejected", str(exc))
                return self._end(run, batch)
        never = "" if self._heard_detector else " (none since this executor started)"
        cmd = run.steps.step(batch, contacts, missing_contacts=(
            f"contact_detector silent: no /contacts for tick {batch.tick} within "
            f"{self._contacts_limit():g} s{never}"))
        if run.steps.ticked:
            run.last_cmd, run.last_contacts_wall = cmd, run.last_tick_wall
            self._feedback(run, self._publish_state(skill, batch.t, busy=True))
        if cmd is not None:
            return cmd
        return self._end(run, batch)

    def _end(self, run: _Run, batch: SensorBatch) -> ControlCmd:
        """The run's last tick: finish it and answer the tick."""
        self._finish(run, batch.t)
        if run.result.outcome == "aborted":  # keep the safe command: arm stopped, hand open
            return safe_stop_cmd(batch.tick, self._hand)
        return ControlCmd(batch.tick, ArmCmd("hold"), HandCmd("hold"))

    def _finish(self, run: _Run, t: float) -> None:
        result = run.steps.finish_result()
        if run.passed_over:
            result.extra["ticks_passed_over"] = run.passed_over  # see _pass_over
        run.result = result
        self._publish_state(run.skill, t, busy=False)
        with self._lock:
            if self._run is run:
                self._run = None
        run.done.set()

    def _publish_state(self, skill, t: float, busy: bool) -> SkillFeedback:
        msg = SkillFeedback(skill=skill.name, state=skill.state, busy=busy,
                            elapsed_s=float(t - skill.t_start))
        msg.header.stamp = rc.to_time(t, self._asm.epoch_start_sec)
        if skill.result is not None:
            msg.detail = f"{skill.result.outcome}: {skill.result.reason}"
        self._state_pub.publish(msg)
        return msg

    def _feedback(self, run: _Run, msg: SkillFeedback) -> None:
        """Every `action_feedback_every`-th tick of an action's run: its feedback (from the
        tick callback; a failing sink is logged, the tick goes on)."""
        run.ticks += 1
        every = int(self.get_parameter("action_feedback_every").value)
        if run.on_feedback is None or (run.ticks - 1) % every:
            return
        try:
            run.on_feedback(msg)
        except Exception as exc:  # the action's transport must never break the control tick
            self.get_logger().warning(f"action feedback failed: {exc!r}",
                                      throttle_duration_sec=2.0)

    def _publish_intake(self) -> None:
        msg = DiagnosticArray(status=[self._intake.status(
            self.get_fully_qualified_name().lstrip("/"))])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def _publish_idle_state(self) -> None:
        if self._run is None:
            msg = SkillFeedback(skill="", state="idle", busy=False)
            msg.header.stamp = self.get_clock().now().to_msg()  # ROS time: /clock if sim time
            self._state_pub.publish(msg)

    # ---- services -------------------------------------------------------------------------
    def _on_run(self, name: str, request: RunSkill.Request, response: RunSkill.Response):
        try:
            run = self.start_skill(name, request)
        except (GraspNodesError, ValueError) as exc:
            return self._refuse(response, name, str(exc))
        if not self.wait_done(run):
            return self._refuse(response, name, "skill_executor is shutting down")
        response.accepted = True
        response.result = result_msg(run.result)
        return response

    # ---- runs: one code path for the services and the actions ------------------------------
    def start_skill(self, name: str, request) -> _Run:
        """Start skill `name` for a RunSkill request or goal (the same fields): the scene gate,
        the current scene's first tick, validation (perception for an empty request), the
        busy rule. GraspNodesError/ValueError with the reason if it cannot start."""
        self._check_gate()
        self._wait_for_scene()
        skill, skill_request = self._prepare(name, request)
        run = self._launch(skill, skill_request)
        if skill_request.estimate is not None:
            self._publish_estimate(skill_request.estimate)
        return run

    def _publish_estimate(self, estimate: ObjectEstimate) -> None:
        """The estimate a started skill aims at: a message in the world frame and the frame
        <prefix>object_estimate on /tf (nodes/estimate_msgs)."""
        stamp = self.get_clock().now().to_msg()
        self._estimate_pub.publish(estimate_msg(estimate, self._world_frame, stamp))
        child = self._frame_prefix + ESTIMATE_FRAME
        tf = TFMessage(transforms=[estimate_transform(estimate, self._world_frame, child, stamp)])
        self._tf_pub.publish(tf)

    def start_gripper(self, goal: GripperGoal) -> _Run:
        """Start a GripperCommand motion (core.skills.gripper_motion) like a skill, with the
        node's gripper.* parameters; GraspNodesError with the reason if it cannot start."""
        self._check_gate()
        self._wait_for_scene()
        params = {key: self.get_parameter(f"gripper.{key}").value
                  for key in GripperMotion.all_params()}
        motion = GripperMotion(goal, params)
        motion.check(self._hand)
        return self._launch(motion, SkillRequest())

    def _launch(self, skill, skill_request: SkillRequest) -> _Run:
        """Make `skill` the running skill unless busy (SkillError); it starts on the next tick
        (or the tick the simulator holds for us)."""
        with self._lock:
            busy = self._busy_reason()
            if busy:
                raise SkillError(busy)
            run = self._run = _Run(skill, skill_request, self._min_epoch)
        self.get_logger().info(f"skill {skill.name} started")
        # under the tick lock: a tick callback that read `_run` as None just before we set it
        # has finished holding its tick by now (or sees the run), so no tick is left held
        # while a skill waits for it (a lockstep stall)
        with self._tick_lock:
            held, self._held_tick = self._held_tick, None
            if held is not None:  # the simulator waits on this tick: start the skill on it
                self._answer_locked(*held)
        return run

    def wait_done(self, run: _Run) -> bool:
        """Block (a service thread) until `run` ended; False on shutdown. Logs the outcome."""
        while not run.done.wait(WAIT_POLL_S):
            if not self.context.ok() or self._service_host.closing():
                return False
        self.get_logger().info(f"skill {run.skill.name}: {run.result.outcome} "
                               f"({run.result.reason})")
        return True

    def abort(self, run: _Run | None, reason: str) -> _Run | None:
        """The safe abort of /skills/cancel (arm stopped, hand opened) for `run`; see _abort."""
        return self._abort(run, reason)

    def _busy_reason(self) -> str:
        """Why no skill can start now ("" = it can); call with self._lock held."""
        if self._run is not None:
            return (f"busy: {self._run.skill.name} is running (one skill at a time; call "
                    "/skills/cancel to stop it)")
        if self._gate_since is not None:
            return "busy: the scene is being changed (/sim/load_scene or /sim/reset)"
        return ""

    def _check_gate(self) -> None:
        """SkillError while a scene change is under way (opening a gate left by a simulator
        that never said END, after scene_change_timeout_s)."""
        limit = float(self.get_parameter("scene_change_timeout_s").value)
        with self._lock:
            since = self._gate_since
            if since is not None and time.monotonic() - since > limit:
                self._gate_since = None
                self.get_logger().warning(f"no END of the scene change within {limit:g} s: "
                                          "accepting skills again")
            busy = "" if self._run is not None else self._busy_reason()
        if busy:
            raise SkillError(busy)

    def _wait_for_scene(self) -> None:
        """Wait (scene_change_timeout_s at most) until the ticks of the scene the last change
        made arrive (at start-up: the first tick): hand, image and arm pose must be that
        scene's, not the one before."""
        limit = float(self.get_parameter("scene_change_timeout_s").value)
        if not self._wait(self._scene_current, limit):
            raise SkillError(f"no control tick of the current scene (epoch {self._min_epoch}) "
                             f"within {limit:g} s: is the simulator running?")

    def _scene_current(self) -> bool:
        epoch = self._scene_epoch
        return epoch is not None and epoch >= self._min_epoch

    def _wait(self, done: Callable[[], bool], timeout_s: float = math.inf) -> bool:
        """Poll `done` from a service thread until true, the timeout or shutdown."""
        deadline = time.monotonic() + timeout_s
        while not done():
            if (time.monotonic() > deadline or not self.context.ok()
                    or self._service_host.closing()):
                return False
            time.sleep(WAIT_POLL_S)  # a service thread: the ticks group runs meanwhile
        return True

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
        timeout = _timeout(request.timeout_s)
        if request.has_target:
            p, q = request.target.position, request.target.orientation
            yaw = planar_yaw(q.x, q.y, q.z, q.w, "target orientation")  # refuses a zero quaternion
            target = (p.x, p.y, p.z, yaw)
            if not all(math.isfinite(v) for v in target):
                raise SkillError(f"target pose must be finite, got {target}")
            skill_request = SkillRequest(target=target, params=overrides, timeout_s=timeout)
        else:
            if request.has_object_estimate:
                estimate = estimate_from_msg(request.object_estimate)
            else:
                estimate = self._perceive()
            skill_request = SkillRequest(estimate=estimate, params=overrides, timeout_s=timeout)
        # validate now (workspace, timeout, estimate), so a bad request is refused with
        # accepted = false instead of failing at the first tick (which would cost a sim tick)
        make_skill(name, overrides).start(skill_request, self._hand, 0.0)
        return skill, skill_request

    def _perceive(self):
        wait_s = float(self.get_parameter("perception.image_wait_s").value)
        if not self._wait(self._view_current, wait_s):
            raise SkillError("empty request (use perception) but no overhead camera image of "
                             "the current scene (and arm pose, and the camera frame on /tf_static) "
                             "has arrived on "
                             f"/camera/overhead/image_raw within {wait_s} s")
        image = rc.image_from_msg(self._image)
        info = self._camera_info
        # where the camera is: its optical frame in the world, from /tf_static
        camera_xyz = straight_down_camera_xyz(self._frames.lookup(self._world_frame,
                                                                  info.header.frame_id))
        intrinsics = rc.intrinsics_from_camera_info(info, camera_xyz)
        image = self._self_filter(image, intrinsics)
        estimate = estimate_object(image, make_pixel_to_world(intrinsics))
        g = self.get_parameter
        model = PerceptionErrorModel(
            g("perception.centroid_sigma_m").value, g("perception.axis_sigma_rad").value,
            (g("perception.bias_x_m").value, g("perception.bias_y_m").value),
            g("perception.bias_yaw_rad").value,
            rng=np.random.default_rng(int(g("perception.seed").value)))
        return model.apply(estimate)

    def _view_current(self) -> bool:
        """An image and camera info rendered in the current epoch, the camera's pose (TF), and
        the arm pose (the self-filter's hand position): an image of the scene before a
        load/reset is stale."""
        image, info, start = self._image, self._camera_info, self._asm.epoch_start_sec
        return (image is not None and info is not None and self._last_arm_pose is not None
                and rc.from_time(image.header.stamp) >= start
                and rc.from_time(info.header.stamp) >= start
                and self._frames.lookup(self._world_frame, info.header.frame_id) is not None)

    def _self_filter(self, image: np.ndarray, intrinsics: dict) -> np.ndarray:
        """Paint the robot's own hand out of the image (robot self-filtering): the camera sees
        the hand too, and the thesis' segmentation (§5.4.1) would take it for the object. The
        hand's place comes from the arm's own measured pose, never from ground truth."""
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
        """Abort the running skill; answer once it has ended (the safe stop's ticks, or the
        watchdog when the ticks are gone)."""
        run = self._abort(self._run, "cancelled by /skills/cancel")
        if run is None:
            response.success, response.message = False, "no skill is running"
            return response
        if not self._wait(run.done.is_set):
            response.success, response.message = False, "skill_executor is shutting down"
            return response
        response.success = True
        response.message = f"{run.skill.name} ended: {run.result.outcome} ({run.result.reason})"
        return response

    def _abort(self, run: _Run | None, reason: str) -> _Run | None:
        """Start aborting `run` (None: nothing runs): through the safe stop from its next
        tick, or at once if it has not had a tick yet (nothing to stop)."""
        if run is None:
            return None
        with self._tick_lock:
            if run.done.is_set():
                return run
            if run.started:
                run.cancel.cancel(reason)  # its next tick's step aborts it (the first reason)
            else:
                self._end_without_ticks(run, "aborted", f"{reason} (before its first tick)")
        return run

    def _on_scene_change(self, request: SceneChange.Request, response: SceneChange.Response):
        if request.phase == SceneChange.Request.BEGIN:
            return self._begin_scene_change(bool(request.abort_running), response)
        if request.phase == SceneChange.Request.END:
            seen = self._asm.epoch or 0
            if int(request.epoch) > seen + EPOCH_LEAD:  # else every later skill would wait
                response.success = False  # for ticks of an epoch that never comes
                response.message = (f"epoch {request.epoch} is ahead of the simulator's ticks "
                                    f"(epoch {seen}); skills still start on epoch "
                                    f"{self._min_epoch}")
                return response
            with self._lock:
                self._gate_since = None
                self._min_epoch = max(self._min_epoch, int(request.epoch))
            response.success, response.message = True, f"skills start on epoch {self._min_epoch}"
            return response
        response.success, response.message = False, f"unknown phase {request.phase}"
        return response

    def _begin_scene_change(self, abort_running: bool, response: SceneChange.Response):
        """Refuse while a skill runs, unless asked to abort it; then hold new skills off."""
        with self._lock:
            run = self._run
            if run is not None and not abort_running:
                response.success = False
                response.message = (f"busy: {run.skill.name} is running (cancel it first, or "
                                    "ask for abort_running)")
                return response
            self._gate_since = time.monotonic()
        if run is not None:
            self._abort(run, "aborted for a scene change (abort_running)")
            if not self._wait(run.done.is_set):
                response.success, response.message = False, "skill_executor is shutting down"
                return response
        response.success = True
        response.message = "no skill running" if run is None else (
            f"{run.skill.name} ended: {run.result.outcome} ({run.result.reason})")
        return response


def _timeout(value: float) -> float | None:
    """RunSkill.timeout_s: 0 = the skill's default; negative, NaN or inf are refused."""
    t = float(value)
    if not math.isfinite(t) or t < 0.0:
        raise SkillError(f"timeout_s must be a finite number >= 0 (0 = the skill's default), "
                         f"got {value!r}")
    return t if t > 0.0 else None


def _parse_overrides(names, values) -> dict:
    """Parameter overrides from the request's YAML scalars; SkillError on malformed YAML."""
    out = {}
    for key, text in zip(names, values, strict=True):
        if len(text) > MAX_PARAM_TEXT:  # a number is short; kilobytes are not a parameter
            raise SkillError(f"parameter {key!r}: value is {len(text)} characters long "
                             f"(at most {MAX_PARAM_TEXT})")
        try:
            out[key] = yaml.safe_load(text)
        except (yaml.YAMLError, RecursionError, ValueError) as exc:  # deep nesting, huge int
            raise SkillError(f"parameter {key!r}: value {text[:40]!r} is not a YAML scalar "
                             f"({type(exc).__name__})") from None
    return out


def result_msg(result: SkillResult) -> SkillResultMsg:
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
