"""`sim_bridge` node: the pybullet lab behind the same topics a real hand driver publishes.

Steps physics at 1 kHz (SimConfig), samples every sensor at its own rate inside each control
tick and publishes the tick's sensors as batches (docs/design.md, "Topics"), then /sim/tick
with the count of messages per topic, and /clock. Commands arrive on /control/command.

Pacing (parameter `pacing`):
- `lockstep` (default): tick k's sensors are published, then the node waits for the
  ControlCommand with tick == k before stepping again — deterministic on a loaded machine.
  If none arrives within `lockstep_resend_s` (wall), /sim/tick(k) is published again (a late
  subscriber or a lost message must not stall the graph forever).
- `realtime`: one tick every control_period / real_time_factor of wall time, with the latest
  command (hold if none).

Names (docs/design.md "Names"): every topic and service is relative, so `namespace:=left`
moves them all to /left/...; /clock, /tf and /tf_static stay global, and every frame id gets
the `frame_prefix` parameter in front. Below, names are given as they are without a namespace.

Services: /sim/load_scene (grasp_interfaces/LoadScene), /sim/reset (grasp_interfaces/
ResetScene), and the lab's judgement /sim/judge (grasp_interfaces/JudgeTrial: ground truth —
lifted out of the mount, held through 3 s of shaking — for trial scripts only; no node of the
graph reads it). A bad scene or command is refused with a reason and the current scene keeps
running. The scene's object mount (LoadScene's scene.object.mount, the `mount` parameter) is
one of grasp_nodes.core.mounts.MOUNTS: free | fixed (the §2.4 peg) | seated (the F/T plate
without the peg: a push can dislodge the object); empty = free.

Scene changes (docs/design.md "Epochs and ticks"): load and reset first ask the skill executor
(`/skills/scene_change`, grasp_nodes.nodes.scene_change): while a skill runs they are refused
("busy: ...") unless the request says abort_running, in which case the executor aborts the
skill through its safe stop — this node keeps ticking meanwhile, which is why it spins on a
multi-threaded executor, the world behind a lock — and the scene changes after it. Every
change starts a new epoch: ticks and sim time restart at 0, ROS time (stamps, /clock) runs on
from a whole second past the old epoch's end, and tick 0 comes with a freshly rendered
overhead image, so nothing of the old scene can pass for the new one.

After a scene loads, tick 0 is the state before any physics step (as SimHandPort.read()
before the first advance), so a lockstep graph replays an in-process run tick for tick.

Robot and frames (docs/design.md "Frames"): /robot_description (std_msgs/String, transient
local) is the URDF the simulator loaded (`grasp_nodes.core.urdf`), /joint_states every movable
joint of it (flexures included; /hand/joint_states stays the 200 Hz proximal encoders),
/tf the movable joints, /tf_static the fixed joints and the fixed frames world -> arm_base,
table, mount (fixed and seated mounts: the F/T plate) and overhead_camera (the optical frame
of the camera image).
This node does robot_state_publisher's job itself because it holds the robot model already
(no URDF parse, no extra process and DDS hop per tick on a 2-core machine); a real hand's
driver publishes /robot_description + /joint_states and a ROS install's robot_state_publisher
the rest. Beside the F/T batches, /mount/wrench_stamped (geometry_msgs/WrenchStamped) carries
the last sample of every `wrench_stamped_decimation`-th batch.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from grasp_interfaces.msg import ControlCommand, SimTick
from grasp_interfaces.srv import JudgeTrial, LoadScene, ResetScene
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from grasp_nodes import ros_conversions as rc
from grasp_nodes.core.errors import GraspNodesError
from grasp_nodes.core.hand_port import ControlCmd, SampleBatch, SensorBatch
from grasp_nodes.core.mounts import MOUNTS, check_mount, mounts_help
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec
from grasp_nodes.core.pinhole import STRAIGHT_DOWN_ROTATION
from grasp_nodes.core.planar_orientation import planar_yaw
from grasp_nodes.core.ros_names import frame_prefix
from grasp_nodes.nodes import robot_frames as rf
from grasp_nodes.nodes.param_declare import declare_schema
from grasp_nodes.nodes.runtime import node_main, stop_requested, wall_timer
from grasp_nodes.nodes.scene_change import SceneChangeClient
from sim_bridge.judge import TrialJudge, shake
from sim_bridge.sim_port import SimHandPort
from sim_bridge.spec_paths import confine_spec_paths, spec_roots
from sim_bridge.world import SimConfig, SimWorld

# Writer history of the sensor topics: a reliable reader whose process is stalled (descheduled,
# stopped) gets repairs only of what is still in here; what the writer has dropped is lost to
# it (DDS reports "message lost"). 2000 is 10 s of the 200 Hz /hand/joint_states, the fastest
# topic, in real time (200 was 1 s: a 6 s stop of a subscriber lost 990 of 1,200 at 200 Hz,
# session 6). Acknowledged samples cost no memory here (publisher RSS at depth 200 / 2000:
# 81.6 / 81.8 MB after 5,000 joint_states).
SENSOR_QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)


CAMERA_PX = (16, 1920)
TF_ARM_POSES = ("measured", "true")
RESEND_CHECKS = 5  # lockstep watchdog wakes per lockstep_resend_s
LOCKSTEP_TIMER_MAX_S = 0.1

# The node's parameters (config/sim_bridge.yaml documents them; test/test_param_schema.py holds
# the file to this table). Read-only: the scene it starts with (load_scene changes scenes),
# the physics and the pacing it was built with, the camera image size its subscribers expect:
# read once at start, a change through the parameter services would do nothing, or harm
# (camera_size: a render of any size).
PARAMS = ParamSchema("sim_bridge", (
    ParamSpec("hand", "ihy", "sdm | ihy | test_finger (+ _stiff)", read_only=True),
    ParamSpec("object", "allen_wrench",
              "object spec or config/objects.yaml name; 'none' for no object", read_only=True,
              source="§6.3.1 template object of the surface grasp"),
    ParamSpec("mount", "free", mounts_help(), choices=MOUNTS, read_only=True,
              source="§2.4 F/T mount (grasp_nodes.core.mounts)"),
    ParamSpec("object_pose", [0.0, 0.0, 0.0], "[x, y, yaw] (m, rad) of the object in the world",
              length=(3,), read_only=True),
    ParamSpec("seed", 0, "scene seed (noise, variation)", lo=0, hi=2**31 - 1, read_only=True),
    ParamSpec("arm", "", "arm profile (config/sim.yaml: wam, baxter, ideal); '' = the hand's",
              read_only=True),
    ParamSpec("arm_start", [0.0], "palm start pose [x, y, z, yaw]; [0.0] = the configured "
              "default", length=(1, 4), read_only=True),
    ParamSpec("pacing", "lockstep", "lockstep | realtime", choices=("lockstep", "realtime"),
              read_only=True),
    ParamSpec("real_time_factor", 1.0, "realtime pacing: sim seconds per wall second",
              lo=0.01, hi=100.0),
    ParamSpec("physics_dt", 0.001, "physics step, s (1 kHz default)", lo=1e-4, hi=0.01,
              read_only=True, source="1/240 s was measured unstable for grasps"),
    ParamSpec("control_period", 0.01, "control tick, s", lo=1e-3, hi=0.1, read_only=True),
    ParamSpec("lockstep_resend_s", 0.5, "re-announce a tick after this wall time",
              lo=0.01, hi=10.0),
    ParamSpec("camera_rate_hz", 2.0, "overhead camera rate in sim time, 0 = only at load",
              lo=0.0, hi=30.0, source="perception needs few frames"),
    ParamSpec("camera_size", [160, 120], "[width, height] px", lo=CAMERA_PX[0],
              hi=CAMERA_PX[1], length=(2,), read_only=True),
    ParamSpec("camera_height_m", 1.0, "camera height above the table", lo=0.2, hi=5.0),
    ParamSpec("scene_change_timeout_s", 60.0,
              "wall s a scene change waits for the skill executor (its safe stop included)",
              lo=1.0, hi=3600.0),
    ParamSpec("tf_arm_pose", "measured",
              "arm joints on /joint_states and /tf: 'measured' = where the arm believes it is "
              "(= /arm/pose, what a real arm driver reports; the baxter profile's calibration "
              "offset differs from the truth, §5.4.1) | 'true' = where it is",
              choices=TF_ARM_POSES, read_only=True),
    ParamSpec("robot_state_decimation", 1, "publish /joint_states and /tf every N control ticks",
              lo=1, hi=1000),
    ParamSpec("wrench_stamped_decimation", 1,
              "publish /mount/wrench_stamped (last sample of the batch) every N F/T batches",
              lo=1, hi=1000),
    ParamSpec("frame_prefix", "",
              "prefix of every TF frame id this node publishes ('left/'; robot_state_publisher's "
              "frame_prefix), so that two hands on one /tf do not collide; '' = none. The "
              "graph gives it its namespace (config/graph.yaml)", read_only=True),
    ParamSpec("mesh_dirs", ["runs/meshes"],
              "directories a scene's mesh:path= / compound:path= names a file in (relative to "
              "the working directory; catalog objects keep their own files)", read_only=True),
))


def last_wrench_msg(batch: SampleBatch, epoch_start_sec: int,
                    frame_id: str = "mount") -> WrenchStamped:
    """geometry_msgs/WrenchStamped of the last sample of an F/T batch, stamped at its time."""
    msg = WrenchStamped()
    t = batch.t_first + (batch.n_samples - 1) * batch.period
    msg.header.stamp = rc.to_time(t, epoch_start_sec)
    msg.header.frame_id = frame_id
    f, tq = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, tq.x, tq.y, tq.z = (float(v) for v in batch.data[-1])
    return msg


class SimBridgeNode(Node):
    """pybullet simulation of the hand, arm, object and sensors (lockstep or real time)."""

    # a scene change waits for the skill executor's safe stop, which needs ticks meanwhile
    NEEDS_MULTI_THREADED_EXECUTOR = True

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_bridge", **kwargs)
        declare_schema(self, PARAMS)

        overrides = {"physics_dt": self.get_parameter("physics_dt").value,
                     "control_period": self.get_parameter("control_period").value}
        cfg = SimConfig.from_yaml(**overrides)
        self.world = SimWorld(cfg)
        self._file_roots, skipped = spec_roots(list(self.get_parameter("mesh_dirs").value))
        for note in skipped:
            self.get_logger().info(f"mesh_dirs entry skipped: {note}")
        self._pubs = self._make_publishers()
        # every frame id this node sends (headers and TF) is prefixed: two hands share /tf
        self._prefix = frame_prefix(str(self.get_parameter("frame_prefix").value))
        self._latest_cmd: tuple[int, ControlCmd] | None = None  # realtime: (epoch, command)
        # realtime commands only swap _latest_cmd: under the world lock, which the stepping
        # timer re-takes at once (Python locks are not fair), they arrived ~25 a second
        self._cmd_lock = threading.Lock()
        self._waiting_tick: int | None = None
        self._last_tick_msg: SimTick | None = None
        self._last_sent: list = []
        self._rt_origin: tuple[float, float] | None = None  # (wall, sim) of realtime pacing
        self._last_publish_wall = time.monotonic()
        self._next_camera_t = 0.0
        self._bad_commands = 0
        self._epoch = 0
        self._epoch_start_sec = 0
        self._camera_xyz: tuple[float, float, float] | None = None
        self._static_due = True  # the scene's fixed frames are to be (re)published
        self._wrench_batches = 0
        self._robot_state: rf.RobotState | None = None  # /joint_states + /tf messages
        self._world_lock = threading.RLock()  # ticks and judge vs a scene change's thread
        # one group per source, serialised by _world_lock (lockstep) or _cmd_lock (realtime):
        # in one mutually exclusive group a timer that is always due (real-time pacing on a
        # machine slower than real time) starved the command subscription
        commands, ticks, judge = (MutuallyExclusiveCallbackGroup() for _ in range(3))
        scenes = MutuallyExclusiveCallbackGroup()  # one scene change at a time
        self._executor_gate = SceneChangeClient(self, ReentrantCallbackGroup(), stop_requested)
        self.create_subscription(ControlCommand, rc.wire("command"), self._on_command,
                                 SENSOR_QOS, callback_group=commands)
        # relative names (in the node's namespace); /clock, /tf, /tf_static stay global
        self.create_service(LoadScene, "sim/load_scene", self._on_load_scene,
                            callback_group=scenes)
        self.create_service(ResetScene, "sim/reset", self._on_reset, callback_group=scenes)
        self.create_service(JudgeTrial, "sim/judge", self._on_judge, callback_group=judge)
        self._judge = None
        p = self.get_parameter
        start = [float(v) for v in p("arm_start").value]
        self._build_scene(p("hand").value, p("object").value, p("mount").value,
                          list(p("object_pose").value), int(p("seed").value),
                          p("arm").value or None, tuple(start) if len(start) == 4 else None)
        self._begin_epoch()
        # steady clock: this node *is* the ROS time source (/clock); with use_sim_time:=true
        # a timer on its own ROS clock would wait for a /clock only it publishes
        self._timer = wall_timer(self, self._timer_period(), self._on_timer,
                                 callback_group=ticks)
        self.add_post_set_parameters_callback(self._retime)
        self.get_logger().info(
            f"sim_bridge up: hand={p('hand').value} object={p('object').value!r} "
            f"mount={p('mount').value} pacing={p('pacing').value} "
            f"control_period={cfg.control_period * 1e3:.1f} ms "
            f"physics_dt={cfg.physics_dt * 1e3:.1f} ms")

    # ---- set-up ---------------------------------------------------------------------------
    def _make_publishers(self) -> dict:
        types = rc.message_types()
        pubs = {k: self.create_publisher(t, rc.wire(k), SENSOR_QOS) for k, t in types.items()}
        pubs["clock"] = self.create_publisher(Clock, "/clock", 10)
        pubs["image"] = self.create_publisher(Image, "camera/overhead/image_raw", 2)
        pubs["camera_info"] = self.create_publisher(CameraInfo, "camera/overhead/camera_info",
                                                    2)
        pubs["robot_description"] = self.create_publisher(String, "robot_description",
                                                          rf.LATCHED_QOS)
        pubs["joint_states"] = self.create_publisher(JointState, "joint_states", 10)
        pubs["tf"] = self.create_publisher(TFMessage, "/tf", rf.TF_QOS)
        pubs["tf_static"] = self.create_publisher(TFMessage, "/tf_static", rf.LATCHED_QOS)
        pubs["wrench_stamped"] = self.create_publisher(WrenchStamped, "mount/wrench_stamped",
                                                       10)
        return pubs

    def _timer_period(self) -> float:
        if self.get_parameter("pacing").value == "realtime":
            return self.world.config.control_period / self.get_parameter("real_time_factor").value
        # lockstep: only the resend watchdog runs on the timer, so it needs to wake a few times
        # per resend period, not at 50 Hz (each wake costs the idle node ~1 ms of CPU: idle
        # sim_bridge 1.71 -> 0.71 CPU-s per 20 s at 10 Hz, session 10); a resend comes at most
        # a fifth of its period late
        return min(LOCKSTEP_TIMER_MAX_S,
                   self.get_parameter("lockstep_resend_s").value / RESEND_CHECKS)

    def _retime(self, params) -> None:
        """A new lockstep_resend_s retimes the watchdog (post-set: the value is accepted)."""
        if any(q.name == "lockstep_resend_s" for q in params):
            self._timer.timer_period_ns = int(self._timer_period() * 1e9)

    def _build_scene(self, hand: str, spec: str, mount: str, pose: list, seed: int,
                     arm: str | None, arm_start: tuple | None) -> None:
        """Replace the world's scene (SpecError etc. before anything changes)."""
        spec = confine_spec_paths(spec, self._file_roots)  # a file a request names: mesh_dirs
        pose3 = None
        if spec.strip().lower() != "none" and any(abs(v) > 0 for v in pose):
            if len(pose) != 3:
                raise GraspNodesError(f"object_pose must be [x, y, yaw], got {pose}")
            pose3 = tuple(pose)
        self.world.load_scene(hand, spec, mount, object_pose=pose3, seed=seed,
                              arm_start=arm_start, arm=arm)

    def _begin_epoch(self) -> None:
        """Publish the scene's tick 0 (with a fresh image) and forget the old scene's state."""
        self._judge = TrialJudge(self.world) if self.world.obj is not None else None
        with self._cmd_lock:
            self._latest_cmd = None
        self._waiting_tick = None
        self._next_camera_t = 0.0
        self._rt_origin = None
        self._wrench_batches = 0
        self._pubs["robot_description"].publish(String(data=self.world.robot.to_xml()))
        self._static_due = True  # new robot, mount: the fixed frames go out with tick 0
        self._publish_batch(SimHandPort(self.world).read())

    def _next_epoch_start(self) -> int:
        """Whole seconds at least 1 s past the current epoch's last stamp (ROS time never
        runs back, and no old stamp falls into a tick window of the new epoch)."""
        return math.floor(self._epoch_start_sec + self.world.now) + 2

    # ---- ticking ---------------------------------------------------------------------------
    def _publish_batch(self, batch: SensorBatch) -> None:
        counts: dict[str, int] = {}
        hand = self.world.hand.info()

        sent: list[tuple[str, object]] = []

        def pub(kind: str, msg) -> None:
            if self._prefix and msg.header.frame_id:
                msg.header.frame_id = self._prefix + msg.header.frame_id
            self._pubs[kind].publish(rc.shift_stamp(msg, e0))  # epoch time -> ROS time
            sent.append((kind, msg))
            counts[rc.TOPICS[kind]] = counts.get(rc.TOPICS[kind], 0) + 1

        e0 = self._epoch_start_sec
        if batch.piezo is not None and batch.piezo.n_samples:
            pub("piezo", rc.piezo_msg(batch.piezo))
        if batch.taxels is not None and batch.taxels.n_samples:
            npp = float(hand.params.get("taxel_newton_per_pa", 0.01 / 150.0))
            pub("taxels", rc.taxel_msg(batch.taxels, hand, npp))
        if batch.flexure is not None and batch.flexure.n_samples:
            pub("flexure", rc.flexure_msg(batch.flexure, hand.flexure_sensor_type))
        for sample in batch.encoders:
            pub("encoders", rc.joint_state_msg(sample))
        for sample in batch.servos:
            pub("servos", rc.joint_state_msg(sample))
        if batch.wrench is not None and batch.wrench.n_samples:
            pub("wrench", rc.wrench_msg(batch.wrench))
            decimation = int(self.get_parameter("wrench_stamped_decimation").value)
            if self._wrench_batches % decimation == 0:  # not counted: no tick waits on it
                self._pubs["wrench_stamped"].publish(
                    last_wrench_msg(batch.wrench, e0, self._prefix + "mount"))
            self._wrench_batches += 1
        if batch.arm_pose is not None:
            pub("arm_pose", rc.arm_pose_msg(batch.arm_pose, batch.t))
        if batch.arm_velocity is not None:
            pub("arm_velocity", rc.arm_velocity_msg(batch.arm_velocity, batch.t))
        sent += self._maybe_publish_camera(batch.t)  # not counted: no tick waits on it
        self._publish_frames(batch, e0)  # not counted either
        tick = SimTick(tick=int(batch.tick), sim_time_s=float(batch.t),
                       period_s=float(self.world.config.control_period),
                       lockstep=self.get_parameter("pacing").value == "lockstep",
                       epoch=self._epoch, epoch_start=Time(sec=e0), hand=self.world.scene.hand)
        tick.header.stamp = rc.to_time(batch.t, e0)
        tick.topics = list(counts)
        tick.message_counts = list(counts.values())
        self._pubs["tick"].publish(tick)
        self._pubs["clock"].publish(Clock(clock=rc.to_time(batch.t, e0)))
        self._last_tick_msg = tick
        self._last_sent = sent
        self._waiting_tick = int(batch.tick)
        self._last_publish_wall = time.monotonic()

    def _maybe_publish_camera(self, t: float) -> list[tuple[str, object]]:
        """Render and publish the overhead camera when due (and at every epoch's t = 0);
        returns what was published, for the lockstep re-send."""
        rate = self.get_parameter("camera_rate_hz").value
        if t + 1e-9 < self._next_camera_t:
            return []
        self._next_camera_t = t + (1.0 / rate if rate > 0 else math.inf)
        w, h = (int(v) for v in self.get_parameter("camera_size").value)
        rgb, _depth, intr = self.world.render_overhead(
            center_xy=(0.0, 0.0), height_m=self.get_parameter("camera_height_m").value,
            width_px=w, height_px=h)
        stamp = rc.to_time(t, self._epoch_start_sec)
        camera = self._prefix + rc.CAMERA_FRAME
        sent = [("image", rc.image_msg(rgb, stamp, camera)),
                ("camera_info", rc.camera_info_msg(intr, stamp, camera))]
        for kind, msg in sent:
            self._pubs[kind].publish(msg)
        camera_xyz = tuple(float(v) for v in intr["camera_xyz"])
        if camera_xyz != self._camera_xyz:  # camera_height_m changed (or the first image)
            self._camera_xyz = camera_xyz
            self._static_due = True
        return sent

    def _publish_frames(self, batch: SensorBatch, e0: int) -> None:
        """/joint_states and /tf of this tick (every robot_state_decimation-th), and the fixed
        frames on /tf_static when they changed (a new scene, a moved camera)."""
        if self._static_due:
            self._publish_static_frames(e0)
        if batch.tick % int(self.get_parameter("robot_state_decimation").value):
            return
        if self._robot_state is None or self._robot_state.model is not self.world.robot:
            self._robot_state = rf.RobotState(self.world.robot, self._prefix)  # a new robot
        state = self._robot_state
        state.update(self.world.joint_positions(self.get_parameter("tf_arm_pose").value),
                     rc.to_time(batch.t, e0))
        self._pubs["joint_states"].publish(state.joint_state)
        self._pubs["tf"].publish(state.tf)

    def _publish_static_frames(self, e0: int) -> None:
        """Every fixed frame in one latched /tf_static message (depth 1: a late subscriber
        gets only the last one): world -> arm_base (the arm's base is the world origin), the
        robot's fixed joints, the scene's table and mount, the overhead camera."""
        stamp = rc.to_time(0.0, e0)
        p = self._prefix
        robot_fixed = rf.RobotState(self.world.robot, p).fixed_transforms(stamp)
        world = p + rf.WORLD
        frames = [rf.transform_msg(world, p + self.world.robot.root, np.eye(4), stamp)]
        for name, pose in self.world.scene_frames().items():
            frames.append(rf.transform_msg(world, p + name, pose, stamp))
        if self._camera_xyz is not None:
            pose = np.eye(4)
            pose[:3, :3] = STRAIGHT_DOWN_ROTATION  # core/pinhole.py
            pose[:3, 3] = self._camera_xyz
            frames.append(rf.transform_msg(world, p + rc.CAMERA_FRAME, pose, stamp))
        self._pubs["tf_static"].publish(rf.static_tf([*frames, *robot_fixed]))
        self._static_due = False

    def _step(self, cmd: ControlCmd | None) -> None:
        try:
            batch = self.world.step_control_tick(cmd)
        except GraspNodesError as exc:
            self._bad_commands += 1
            self.get_logger().warning(f"command for tick {cmd.tick if cmd else '?'} refused: "
                                      f"{exc}; keeping the previous command",
                                      throttle_duration_sec=1.0)
            batch = self.world.step_control_tick(None)
        if self._judge is not None:
            self._judge.observe()
        self._publish_batch(batch)

    def _on_command(self, msg: ControlCommand) -> None:
        if not self.context.ok():  # shutting down: publishers are gone
            return
        try:
            cmd = rc.command_from_msg(msg)
        except (ValueError, KeyError, IndexError) as exc:
            self.get_logger().warning(f"malformed command: {exc}", throttle_duration_sec=1.0)
            return
        if self.get_parameter("pacing").value != "lockstep":
            if int(msg.epoch) != self._epoch:
                return  # a late answer for a scene that is gone must not replace a current one
            with self._cmd_lock:  # checked again where it is used: the scene may change between
                self._latest_cmd = (int(msg.epoch), cmd)
            return
        with self._world_lock:
            if int(msg.epoch) != self._epoch:
                return  # an answer for a scene that is gone
            if self._waiting_tick is None or cmd.tick != self._waiting_tick:
                return  # a stale or early answer: lockstep only accepts the tick it announced
            self._waiting_tick = None
            self._step(cmd)

    def _on_timer(self) -> None:
        if not self.context.ok():
            return
        with self._world_lock:
            self._on_timer_locked()

    def _on_timer_locked(self) -> None:
        if self.get_parameter("pacing").value == "realtime":
            self._realtime_catch_up()
            return
        resend = self.get_parameter("lockstep_resend_s").value
        if (self._last_tick_msg is not None and self._waiting_tick is not None
                and time.monotonic() - self._last_publish_wall > resend):
            # the whole tick again: a subscriber that joined late (or lost a message) can
            # complete it; subscribers that already have it drop the repeat (TickAssembler)
            for kind, msg in self._last_sent:
                self._pubs[kind].publish(msg)
            self._pubs["tick"].publish(self._last_tick_msg)
            self._last_publish_wall = time.monotonic()

    def _realtime_catch_up(self, max_ticks: int = 5) -> None:
        """Step as many ticks as wall time asks for (timer callbacks run late under load and
        would otherwise let sim time fall behind), at most `max_ticks` per callback."""
        rtf = self.get_parameter("real_time_factor").value
        period = self.world.config.control_period
        now = time.monotonic()
        if self._rt_origin is None:
            self._rt_origin = (now, self.world.now)
        wall0, sim0 = self._rt_origin
        due = int((sim0 + (now - wall0) * rtf - self.world.now) / period + 1e-9)
        if due > max_ticks:  # too far behind (machine overloaded): drop the debt, say so
            self.get_logger().warning(f"real time: {due} ticks behind, resynchronising",
                                      throttle_duration_sec=5.0)
            self._rt_origin = (now, self.world.now)
            due = 1
        for _ in range(max(due, 0)):
            with self._cmd_lock:
                latest, self._latest_cmd = self._latest_cmd, None
            # an answer for a scene that is gone is dropped; None keeps the previous command
            self._step(latest[1] if latest is not None and latest[0] == self._epoch else None)

    # ---- services --------------------------------------------------------------------------
    def _on_load_scene(self, request: LoadScene.Request, response: LoadScene.Response):
        scene = request.scene
        o = scene.object
        q = o.pose.orientation
        try:
            yaw = planar_yaw(q.x, q.y, q.z, q.w, "object pose orientation")
            start = tuple(float(v) for v in scene.arm_start)
            if len(start) not in (0, 4):
                raise GraspNodesError(f"arm_start must be [x, y, z, yaw] or empty, got "
                                      f"{list(start)}")
            # a bad mount is refused here, before the skill executor is asked to give way
            args = (scene.hand or self.world.scene.hand, o.spec or "none",
                    check_mount(o.mount or "free"),
                    [o.pose.position.x, o.pose.position.y, yaw], int(scene.seed),
                    scene.arm or None, start or None)
        except (GraspNodesError, ValueError) as exc:
            return self._answer(response, False, f"scene refused: {exc}")
        what = f"hand={args[0]} object={args[1]!r} mount={args[2]}"
        return self._change_scene(response, f"loaded {what}", bool(request.abort_running),
                                  lambda: self._build_scene(*args))

    def _on_reset(self, request: ResetScene.Request, response: ResetScene.Response):
        return self._change_scene(response, "scene reset", bool(request.abort_running),
                                  self.world.reset)

    def _change_scene(self, response, done: str, abort_running: bool,
                      change: Callable[[], None]):
        """Ask the skill executor, change the scene, start a new epoch, tell the executor."""
        wait_s = float(self.get_parameter("scene_change_timeout_s").value)
        may, why = self._executor_gate.begin(abort_running, wait_s)
        if not may:
            return self._answer(response, False, f"{why}; the scene was not changed")
        epoch = 0
        try:
            with self._world_lock:
                start = self._next_epoch_start()
                change()  # GraspNodesError: the old scene is still there, same epoch
                self._epoch, self._epoch_start_sec = self._epoch + 1, start
                self._begin_epoch()
                epoch = self._epoch
        except (GraspNodesError, ValueError) as exc:
            return self._answer(response, False, f"scene refused: {exc}")
        finally:
            self._executor_gate.end(epoch, wait_s)
        note = "" if why in ("no skill running", "no skill executor to ask") else f" ({why})"
        return self._answer(response, True, f"{done}, epoch {epoch}{note}")

    def _answer(self, response, success: bool, message: str):
        response.success, response.message = success, message
        if success:  # one severity per call site (rclpy refuses to change it between calls)
            self.get_logger().info(message)
        else:
            self.get_logger().warning(message)
        return response

    def _on_judge(self, request: JudgeTrial.Request, response: JudgeTrial.Response):
        with self._world_lock:
            if self._judge is None:
                response.success, response.outcome = False, "missed"
                response.reason = "no object in the scene"
                return response
            if request.shake:
                shake(SimHandPort(self.world), self._judge)
                self._publish_batch(self.world.last_batch)
            verdict = self._judge.judge(request.skill_outcome or "success")
        response.success, response.outcome = bool(verdict.success), verdict.outcome
        response.reason = verdict.reason
        response.rise_m, response.displacement_m = float(verdict.rise_m), float(
            verdict.displacement_m)
        response.json = json.dumps({"success": response.success, "outcome": verdict.outcome,
                                    "reason": verdict.reason, "rise_m": verdict.rise_m,
                                    "displacement_m": verdict.displacement_m,
                                    "shaken": bool(request.shake)})
        return response

    def close(self) -> None:
        self.world.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


main = node_main(SimBridgeNode)


if __name__ == "__main__":
    import sys

    sys.exit(main())
