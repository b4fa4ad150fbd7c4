"""Conversions between the port's dataclasses (core/hand_port.py) and ROS messages.

The simulator node publishes a SensorBatch as topics; downstream nodes rebuild it with
`TickAssembler`, so the core sees exactly what it sees in-process.

Stamps are ROS time, which keeps running across scene epochs (docs/design.md "Epochs and
ticks"): a stamp is `epoch_start + t`, with `t` the time inside the epoch and `epoch_start`
whole seconds. `to_time(t, epoch_start_sec)` / `from_time(stamp, epoch_start_sec)` convert
between them exactly (the seconds are subtracted as integers), so a tick of any epoch turns
into the same floats as the same tick on a freshly started graph.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped, Wrench
from grasp_interfaces.msg import (
    ArmCommand,
    ControlCommand,
    FlexureSignals,
    HandCommand,
    PiezoArray,
    SimTick,
    TaxelArray,
    WrenchBatch,
)
from sensor_msgs.msg import CameraInfo, Image, JointState

from grasp_nodes.core.errors import SensorError
from grasp_nodes.core.hand_port import (
    ArmCmd,
    ControlCmd,
    HandCmd,
    HandInfo,
    JointSample,
    SampleBatch,
    SensorBatch,
)
from grasp_nodes.core.ros_names import relative

# Stream keys: each stream's topic name in a graph without a namespace. They name the streams
# in SimTick.topics/message_counts, in /contacts' stale_inputs and in bags' readers, so they
# stay these strings whatever the graph's namespace; nodes create their endpoints on the
# relative name (`wire`), which resolves in the node's namespace (core/ros_names.py).
TOPICS = {
    "piezo": "/hand/piezo",
    "taxels": "/hand/taxels",
    "flexure": "/hand/flexure",
    "encoders": "/hand/joint_states",
    "servos": "/hand/servo_states",
    "arm_pose": "/arm/pose",
    "arm_velocity": "/arm/velocity",
    "wrench": "/mount/wrench",
    "tick": "/sim/tick",
    "command": "/control/command",
    "contacts": "/contacts",
}


def wire(kind: str) -> str:
    """The relative topic name a node subscribes/publishes stream `kind` on ('hand/piezo')."""
    return relative(TOPICS[kind])


WRENCH_NAMES = ("fx", "fy", "fz", "tx", "ty", "tz")


def message_types() -> dict[str, type]:
    """The message type of each sensor/tick topic in TOPICS (what the simulator publishes)."""
    return {"piezo": PiezoArray, "taxels": TaxelArray, "flexure": FlexureSignals,
            "encoders": JointState, "servos": JointState, "arm_pose": PoseStamped,
            "arm_velocity": TwistStamped, "wrench": WrenchBatch, "tick": SimTick}
_ARM_MODES = {"hold": ArmCommand.MODE_HOLD, "position": ArmCommand.MODE_POSITION,
              "stop": ArmCommand.MODE_STOP}
_TIME_SEC_LIMIT = 2**31
_HAND_MODES = {"hold": HandCommand.MODE_HOLD, "position": HandCommand.MODE_POSITION,
               "tension": HandCommand.MODE_TENSION}


def to_time(t: float, epoch_start_sec: int = 0) -> Time:
    """ROS time of epoch time `t` (s) in an epoch starting at `epoch_start_sec`; SensorError
    if it is not one (a time derived from a hostile message: NaN, inf, 1e308 s)."""
    if not math.isfinite(t) or abs(t) >= _TIME_SEC_LIMIT:
        raise SensorError(f"time {t} s is not a ROS time (finite, |t| < 2^31 s)")
    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
    sec = int(sec) + int(epoch_start_sec)
    if not -_TIME_SEC_LIMIT <= sec < _TIME_SEC_LIMIT:  # builtin_interfaces/Time.sec is int32
        raise SensorError(f"time {t} s + epoch start {epoch_start_sec} s is not a ROS time")
    return Time(sec=sec, nanosec=int(nanosec))


def from_time(stamp: Time, epoch_start_sec: int = 0) -> float:
    """Epoch time (s) of a ROS stamp; bit-identical to the stamp of a fresh epoch 0."""
    return (stamp.sec - int(epoch_start_sec)) + stamp.nanosec * 1e-9


def shift_stamp(msg, epoch_start_sec: int):
    """Move a message stamped in epoch time (to_time(t)) into ROS time; returns `msg`."""
    msg.header.stamp.sec += int(epoch_start_sec)
    return msg


# ---- sensors -> messages -------------------------------------------------------------------

def piezo_msg(batch: SampleBatch, frame_id: str = "palm") -> PiezoArray:
    msg = PiezoArray()
    msg.header.stamp = to_time(batch.t_first)
    msg.header.frame_id = frame_id
    msg.pad_names = list(batch.names)
    msg.sample_period_s = float(batch.period)
    msg.n_samples = batch.n_samples
    msg.voltage = np.asarray(batch.data, dtype=np.float32).ravel()
    return msg


def taxel_msg(batch: SampleBatch, hand: HandInfo, newton_per_pa: float,
              frame_id: str = "palm") -> TaxelArray:
    where = {t: (link.name, pos) for link in hand.links
             for t, pos in zip(link.taxels, link.taxel_positions_m, strict=False)}
    msg = TaxelArray()
    msg.header.stamp = to_time(batch.t_first)
    msg.header.frame_id = frame_id
    msg.taxel_names = list(batch.names)
    msg.link_names = [where.get(n, ("", 0.0))[0] for n in batch.names]
    msg.position_along_link = [float(where.get(n, ("", 0.0))[1]) for n in batch.names]
    msg.sample_period_s = float(batch.period)
    msg.n_samples = batch.n_samples
    msg.pressure = np.asarray(batch.data, dtype=np.float32).ravel()
    msg.newton_per_pa = float(newton_per_pa)
    return msg


def flexure_msg(batch: SampleBatch, sensor_type: str, frame_id: str = "palm") -> FlexureSignals:
    joints = list(dict.fromkeys(n.split("/")[0] for n in batch.names))
    msg = FlexureSignals()
    msg.header.stamp = to_time(batch.t_first)
    msg.header.frame_id = frame_id
    msg.sensor_type = sensor_type
    msg.joint_names = joints
    msg.channels_per_joint = len(batch.names) // max(len(joints), 1)
    msg.sample_period_s = float(batch.period)
    msg.n_samples = batch.n_samples
    msg.voltage = np.asarray(batch.data, dtype=np.float32).ravel()
    return msg


def joint_state_msg(sample: JointSample) -> JointState:
    msg = JointState()
    msg.header.stamp = to_time(sample.t)
    msg.name = list(sample.names)
    msg.position = [float(v) for v in sample.position]
    if sample.effort is not None:
        msg.effort = [float(v) for v in sample.effort]
    return msg


def wrench_msg(batch: SampleBatch, frame_id: str = "mount") -> WrenchBatch:
    msg = WrenchBatch()
    msg.header.stamp = to_time(batch.t_first)
    msg.header.frame_id = frame_id
    msg.sample_period_s = float(batch.period)
    for row in np.asarray(batch.data, dtype=float):
        w = Wrench()
        w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z = map(float, row)
        msg.samples.append(w)
    return msg


def arm_velocity_msg(velocity: np.ndarray, t: float, frame_id: str = "world"):
    """Measured palm velocity [vx, vy, vz, wyaw] as a TwistStamped (world frame)."""
    msg = TwistStamped()
    msg.header.stamp = to_time(t)
    msg.header.frame_id = frame_id
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = map(float, velocity[:3])
    msg.twist.angular.z = float(velocity[3])
    return msg


def arm_velocity_from_msg(msg) -> np.ndarray:
    v, w = msg.twist.linear, msg.twist.angular
    return np.array([v.x, v.y, v.z, w.z])


def arm_pose_msg(pose: np.ndarray, t: float, frame_id: str = "world") -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = to_time(t)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, pose[:3])
    yaw = float(pose[3])
    msg.pose.orientation.z = math.sin(yaw / 2.0)
    msg.pose.orientation.w = math.cos(yaw / 2.0)
    return msg


# ---- messages -> sensors -------------------------------------------------------------------

def _batch(names, stamp, period, n_samples, values, epoch_start_sec: int = 0) -> SampleBatch:
    data = np.asarray(values, dtype=float).reshape(int(n_samples), len(names))
    return SampleBatch(tuple(names), from_time(stamp, epoch_start_sec), float(period), data)


def piezo_from_msg(msg: PiezoArray, epoch_start_sec: int = 0) -> SampleBatch:
    return _batch(msg.pad_names, msg.header.stamp, msg.sample_period_s, msg.n_samples,
                  msg.voltage, epoch_start_sec)


def taxels_from_msg(msg: TaxelArray, epoch_start_sec: int = 0) -> SampleBatch:
    return _batch(msg.taxel_names, msg.header.stamp, msg.sample_period_s, msg.n_samples,
                  msg.pressure, epoch_start_sec)


def flexure_from_msg(msg: FlexureSignals, epoch_start_sec: int = 0) -> SampleBatch:
    names = [f"{j}/{k}" for j in msg.joint_names for k in range(msg.channels_per_joint)]
    return _batch(names, msg.header.stamp, msg.sample_period_s, msg.n_samples, msg.voltage,
                  epoch_start_sec)


def joint_sample_from_msg(msg: JointState, epoch_start_sec: int = 0) -> JointSample:
    effort = np.asarray(msg.effort, dtype=float) if len(msg.effort) else None
    return JointSample(tuple(msg.name), from_time(msg.header.stamp, epoch_start_sec),
                       np.asarray(msg.position, dtype=float), effort)


def wrench_from_msg(msg: WrenchBatch, epoch_start_sec: int = 0) -> SampleBatch:
    rows = [[w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
            for w in msg.samples]
    data = np.asarray(rows, dtype=float).reshape(len(rows), 6)
    return SampleBatch(WRENCH_NAMES, from_time(msg.header.stamp, epoch_start_sec),
                       msg.sample_period_s, data)


def arm_pose_from_msg(msg: PoseStamped) -> np.ndarray:
    q = msg.pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    p = msg.pose.position
    return np.array([p.x, p.y, p.z, yaw])


# ---- commands ------------------------------------------------------------------------------

def command_msg(cmd: ControlCmd, t: float, epoch: int = 0,
                epoch_start_sec: int = 0) -> ControlCommand:
    """The command answering tick (`epoch`, `cmd.tick`), stamped at its time `t`."""
    msg = ControlCommand()
    msg.header.stamp = to_time(t, epoch_start_sec)
    msg.tick = int(cmd.tick)
    msg.epoch = int(epoch)
    msg.arm.mode = _ARM_MODES[cmd.arm.mode]
    if cmd.arm.target is not None:
        x, y, z, yaw = (float(v) for v in cmd.arm.target)
        msg.arm.target.x, msg.arm.target.y, msg.arm.target.z, msg.arm.yaw_rad = x, y, z, yaw
    msg.arm.max_speed_mps = float(cmd.arm.max_speed)
    names = list(cmd.hand.setpoints)
    msg.hand.actuator_names = names
    msg.hand.modes = [_HAND_MODES[cmd.hand.mode]] * len(names)
    msg.hand.setpoints = [float(cmd.hand.setpoints[n]) for n in names]
    msg.hand.preshape_rad = float(cmd.hand.preshape_rad)
    return msg


def command_from_msg(msg: ControlCommand) -> ControlCmd:
    arm_mode = {v: k for k, v in _ARM_MODES.items()}.get(msg.arm.mode, "hold")
    target = None
    if arm_mode == "position":
        target = np.array([msg.arm.target.x, msg.arm.target.y, msg.arm.target.z,
                           msg.arm.yaw_rad])
    hand_modes = {v: k for k, v in _HAND_MODES.items()}
    mode = hand_modes.get(msg.hand.modes[0], "hold") if len(msg.hand.modes) else "hold"
    setpoints = dict(zip(msg.hand.actuator_names, (float(v) for v in msg.hand.setpoints),
                         strict=False))
    return ControlCmd(tick=int(msg.tick),
                      arm=ArmCmd(arm_mode, target, float(msg.arm.max_speed_mps)),
                      hand=HandCmd(mode, setpoints, float(msg.hand.preshape_rad)))


# ---- assembling one tick from several topics -----------------------------------------------

@dataclass
class _Pending:
    tick_msg: SimTick | None = None
    window: tuple[float, float] = (math.inf, -math.inf)  # (start, end] its messages' times
    items: dict[str, list] = field(default_factory=lambda: defaultdict(list))


class TickAssembler:
    """Rebuilds the SensorBatch of tick k from per-topic messages and the SimTick(k) count.

    Feed every message with `add(kind, msg)`; `pop_complete()` returns the batches whose
    SimTick has arrived together with all the messages it announced, oldest first. Memory is
    bounded: at most `max_pending` ticks are held; older incomplete ones are dropped (and
    counted in `dropped`).

    Epochs (docs/design.md "Epochs and ticks"): a SimTick of a newer epoch starts that epoch
    here: the older epoch's undelivered ticks are abandoned (the simulator no longer waits on
    them; counted in `abandoned`), tick numbers and repeats start over, and messages stamped
    before the new epoch's start are dropped as stale (`stale`). A SimTick of an older epoch
    is stale too. Batches carry their epoch and epoch-relative times; `epoch`,
    `epoch_start_sec`, `hand` and `period_s` describe the current epoch (None / 0 / "" / 0.01
    before the first SimTick).

    `accept(kind, msg) -> bool`, if given, is asked for every message as its tick is built;
    a message it refuses is left out of the batch (the tick goes on without it).
    """

    def __init__(self, kinds: set[str] | None = None, max_pending: int = 50,
                 accept: Callable[[str, object], bool] | None = None) -> None:
        self.kinds = set(TOPICS) - {"tick", "command", "contacts"} if kinds is None else kinds
        self.max_pending = max_pending
        self.accept = accept
        self.dropped = 0
        self.abandoned = 0
        self.stale = 0
        self.epoch: int | None = None
        self.epoch_start_sec = 0
        self.hand = ""
        self.period_s = 0.01  # control period of the latest SimTick (design.md default before)
        self._topic_kind = {TOPICS[k]: k for k in self.kinds}
        self._loose: list[tuple[str, float, object]] = []  # messages before their tick
        self._ticks: dict[int, _Pending] = {}
        self.last_tick = -1  # newest tick handed out; repeats of it or older are dropped
        self._last_time = -math.inf  # ROS time: runs on across epochs
        self._repeats: list[int] = []

    def add(self, kind: str, msg) -> None:
        if kind == "tick":
            if not self._enter_epoch(msg):
                return
            self.period_s = float(msg.period_s)
            if int(msg.tick) <= self.last_tick:
                # a re-announced tick we already delivered: the simulator is still waiting
                # for its answer, so the node should repeat what it published for it
                self._repeats.append(int(msg.tick))
                del self._repeats[:-10]
                return
            pending = self._ticks.setdefault(int(msg.tick), _Pending())
            pending.tick_msg = msg
            end = self.tick_time(msg)
            # 1 us tolerance: stamps are rounded to ns and times may be epoch-sized floats
            pending.window = (end - msg.period_s + 1e-6, end + 1e-6)
            self._claim_loose(pending)
        elif kind in self.kinds:
            t = _stamp_of(kind, msg)
            if t <= self._last_time + 1e-6:
                return  # belongs to a tick already delivered (a re-sent message)
            if t < self.epoch_start_sec - 1e-6:
                self.stale += 1  # stamped before the current epoch began
                return
            owner = self._owner(t)
            if owner is None:
                self._loose.append((kind, t, msg))  # its SimTick has not come yet
            else:
                owner.items[kind].append(msg)
        self._bound()

    def _enter_epoch(self, msg) -> bool:
        """Follow the SimTick's epoch; False for a SimTick of an older epoch (stale)."""
        epoch = int(getattr(msg, "epoch", 0))
        if self.epoch is not None and epoch < self.epoch:
            self.stale += 1
            return False
        if self.epoch is None or epoch > self.epoch:
            self.abandoned += len(self._ticks) if self.epoch is not None else 0
            self._ticks.clear()
            self._repeats.clear()
            self.last_tick = -1
            self.epoch = epoch
            start = getattr(msg, "epoch_start", None)
            self.epoch_start_sec = int(start.sec) if start is not None else 0
            self.hand = str(getattr(msg, "hand", ""))
            before = len(self._loose)
            self._loose = [m for m in self._loose if m[1] >= self.epoch_start_sec - 1e-6]
            self.stale += before - len(self._loose)
            self._on_new_epoch()
        return True

    def _on_new_epoch(self) -> None:
        """Hook for subclasses that keep per-tick state of their own."""

    def tick_time(self, tick_msg) -> float:
        """ROS time (s) at the end of an announced tick."""
        return self.epoch_start_sec + float(tick_msg.sim_time_s)

    def _claim_loose(self, pending: _Pending) -> None:
        """Give a newly announced tick its loose messages. Only it can own any: each loose
        message found no owner among the ticks announced before. (Matching every loose message
        against every pending tick on every message cost O(loose x ticks) per message: behind
        a real-time simulator, with up to 400 loose messages and 50 pending ticks, ~5 ms per
        message, so a node that fell behind could never catch up; docs/status.md, issue 16.)"""
        start, end = pending.window
        keep = []
        for kind, t, msg in self._loose:
            if start < t <= end:
                pending.items[kind].append(msg)
            else:
                keep.append((kind, t, msg))
        self._loose = keep

    def _owner(self, t: float) -> _Pending | None:
        for pending in self._ticks.values():
            start, end = pending.window  # empty until its SimTick came
            if start < t <= end:
                return pending
        return None

    def _bound(self) -> None:
        while len(self._ticks) > self.max_pending:
            oldest = min(self._ticks)
            del self._ticks[oldest]
            self.dropped += 1
        if len(self._loose) > 50 * max(len(self.kinds), 1):
            self.dropped += len(self._loose) // 2
            self._loose = self._loose[len(self._loose) // 2:]

    def _complete(self, pending: _Pending) -> bool:
        tm = pending.tick_msg
        if tm is None:
            return False
        for topic, count in zip(tm.topics, tm.message_counts, strict=False):
            kind = self._topic_kind.get(topic)
            if kind is not None and len(pending.items.get(kind, [])) < count:
                return False
        return True

    def pop_complete(self) -> list[SensorBatch]:
        out = []
        for tick in sorted(self._ticks):
            pending = self._ticks[tick]
            if not self._complete(pending):
                break
            del self._ticks[tick]
            self._mark_delivered(pending)
            out.append(self._to_batch(pending))
        return out

    def pop_repeats(self) -> list[int]:
        """Ticks of the current epoch re-announced after they were delivered (answer them
        again), oldest first."""
        out, self._repeats = self._repeats, []
        return out

    def _mark_delivered(self, pending: _Pending) -> None:
        self.last_tick = max(self.last_tick, int(pending.tick_msg.tick))
        self._last_time = max(self._last_time, self.tick_time(pending.tick_msg))

    def _to_batch(self, pending: _Pending) -> SensorBatch:
        if self.accept is not None:
            for kind, msgs in pending.items.items():
                msgs[:] = [m for m in msgs if self.accept(kind, m)]
        return _to_batch(pending, self.epoch_start_sec)


def _stamp_of(kind: str, msg) -> float:
    t = from_time(msg.header.stamp)
    if kind in ("piezo", "taxels", "flexure"):
        return t + (msg.n_samples - 1) * msg.sample_period_s
    if kind == "wrench":
        return t + (len(msg.samples) - 1) * msg.sample_period_s
    return t


def _to_batch(pending: _Pending, epoch_start_sec: int = 0) -> SensorBatch:
    tm = pending.tick_msg
    items = pending.items
    e0 = int(epoch_start_sec)
    batch = SensorBatch(tick=int(tm.tick), t=float(tm.sim_time_s),
                        epoch=int(getattr(tm, "epoch", 0)))
    if items.get("piezo"):
        batch.piezo = _concat([piezo_from_msg(m, e0) for m in items["piezo"]])
    if items.get("taxels"):
        batch.taxels = _concat([taxels_from_msg(m, e0) for m in items["taxels"]])
    if items.get("flexure"):
        batch.flexure = _concat([flexure_from_msg(m, e0) for m in items["flexure"]])
    if items.get("wrench"):
        batch.wrench = _concat([wrench_from_msg(m, e0) for m in items["wrench"]])
    batch.encoders = [joint_sample_from_msg(m, e0) for m in items.get("encoders", [])]
    batch.servos = [joint_sample_from_msg(m, e0) for m in items.get("servos", [])]
    if items.get("arm_pose"):
        batch.arm_pose = arm_pose_from_msg(items["arm_pose"][-1])
    if items.get("arm_velocity"):
        batch.arm_velocity = arm_velocity_from_msg(items["arm_velocity"][-1])
    return batch


def _concat(batches: list[SampleBatch]) -> SampleBatch:
    if len(batches) == 1:
        return batches[0]
    batches.sort(key=lambda b: b.t_first)
    return SampleBatch(batches[0].names, batches[0].t_first, batches[0].period,
                       np.vstack([b.data for b in batches]))


# ---- overhead camera -----------------------------------------------------------------------

CAMERA_FRAME = "overhead_camera"  # the image's optical frame; its pose is on /tf_static


def image_msg(rgb: np.ndarray, stamp: Time, frame_id: str = CAMERA_FRAME):
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(rgb.shape[0]), int(rgb.shape[1])
    msg.encoding = "rgb8"
    msg.step = msg.width * 3
    msg.data = np.ascontiguousarray(rgb, dtype=np.uint8).tobytes()
    return msg


def image_from_msg(msg) -> np.ndarray:
    if msg.encoding != "rgb8":
        raise ValueError(f"expected an rgb8 image, got {msg.encoding!r}")
    return np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)


def camera_info_msg(intrinsics: dict, stamp: Time, frame_id: str = CAMERA_FRAME):
    """CameraInfo of a straight-down camera: K and P, no distortion (plumb_bob, D = 0). Where
    the camera is comes from TF (frame ``frame_id`` on /tf_static), as for any camera."""
    msg = CameraInfo()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    fx = float(intrinsics["fx"])
    fy = float(intrinsics.get("fy", fx))
    cx, cy = float(intrinsics["cx"]), float(intrinsics["cy"])
    msg.width = int(intrinsics.get("width", 0))
    msg.height = int(intrinsics.get("height", 0))
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    msg.k = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    msg.p = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def intrinsics_from_camera_info(msg, camera_xyz: tuple[float, float, float]) -> dict:
    """The pinhole intrinsics (core/pinhole.py) of a CameraInfo and the camera's world
    position (from TF: the translation of world -> the CameraInfo's frame)."""
    return {"fx": msg.k[0], "fy": msg.k[4], "cx": msg.k[2], "cy": msg.k[5],
            "width": msg.width, "height": msg.height,
            "camera_xyz": tuple(float(v) for v in camera_xyz)}
