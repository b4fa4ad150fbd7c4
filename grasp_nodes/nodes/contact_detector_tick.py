"""Per-tick work of the contact detector, shared by the node and `grasp bag reprocess`.

Message checks (sizes, names, finite values), tick assembly with the overdue rule, the
SensorBatch of one tick, one tick's detection to a ContactState, and the calibrated flexure
angles. ROS message types only: no node, no executor.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from grasp_interfaces.msg import ContactState, FlexureSignals, PiezoArray, SimTick, TaxelArray
from sensor_msgs.msg import JointState

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.contact_fusion import HandContactDetector, HandContactState, expected_streams
from grasp_nodes.core.errors import ConfigError, GraspNodesError
from grasp_nodes.core.flexure_calibration import FibreCalibration, joint_calibrations
from grasp_nodes.core.flexure_kinematics import integrate_joint, matrix_to_euler_xyz
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.hand_port import HandInfo, SampleBatch, SensorBatch
from grasp_nodes.nodes.contact_msgs import contact_state_msg
from grasp_nodes.ros_conversions import (
    TickAssembler,
    arm_pose_from_msg,
    flexure_from_msg,
    from_time,
    joint_sample_from_msg,
    message_types,
    piezo_from_msg,
    shift_stamp,
    taxels_from_msg,
    to_time,
)

KINDS = ("piezo", "taxels", "flexure", "encoders", "servos", "arm_pose")
MSG_TYPES = {kind: message_types()[kind] for kind in KINDS}

# ------------------------------------------------------------------------ hand-derived facts
def expected_inputs(hand: HandInfo) -> tuple[str, ...]:
    """Streams (contact_fusion.STREAM_TOPICS keys) this hand must deliver (the core's rule)."""
    return expected_streams(hand)


def resolve_hand(name: str) -> HandInfo:
    """HandInfo of a described hand (config/hands/, no simulator); SpecError if unknown."""
    return hand_info(name)


class FlexureAngles:
    """Calibrated flexure joint angles (ch. 3) of the last sample of a FlexureSignals batch.

    Each joint is converted with its own unit's calibration
    (``flexure_calibration.units.<hand>.<joint>``, hand name without "_stiff"; every physical
    sensor is calibrated on its own rig run, §3.2.1 / §3.3.3), falling back to the per-type
    section for joints without one.
    """

    def __init__(self, hand: HandInfo, calibration_file: str = "") -> None:
        path = Path(calibration_file) if calibration_file else \
            CONFIG_DIR / "flexure_calibration.yaml"
        self.joints = tuple(hand.flexure_joints)
        self.calibrations = joint_calibrations(path, hand.name, self.joints,
                                               hand.flexure_sensor_type)
        n = {c.n_channels for c in self.calibrations.values()}
        self.n_channels = n.pop() if len(n) == 1 else 0
        # Fibre joints of one length and step count integrate eq. 3.1 together: one
        # integrate_joint over the stacked end rates instead of one per joint. The per-joint
        # call was ~40 % of the detector's CPU per i-HY tick (session 6 profile: small-array
        # numpy overhead, 3 joints x 5 segments x 2 rotations per tick); same arithmetic, so
        # the same angles (test_contact_detector_node)
        cals = list(self.calibrations.values())
        self._stacked = (bool(cals) and all(isinstance(c, FibreCalibration) for c in cals)
                         and len({(c.joint_length_m, c.n_steps) for c in cals}) == 1)
        self._columns: tuple[tuple[str, ...], dict[str, list[int]]] | None = None

    def _joint_columns(self, names: tuple[str, ...]) -> dict[str, list[int]]:
        """Column indices of each joint's channels in a batch with these names (joints without
        all their channels left out); cached, as every batch of a hand has the same names."""
        if self._columns is None or self._columns[0] != names:
            col = {n: i for i, n in enumerate(names)}
            idx = {j: [col.get(f"{j}/{k}") for k in range(self.n_channels)] for j in self.joints}
            self._columns = (names, {j: i for j, i in idx.items() if None not in i})
        return self._columns[1]

    def angles(self, batch: SampleBatch) -> tuple[tuple[str, ...], np.ndarray, float]:
        """(joint names, θx flexion per joint in rad, time of the sample)."""
        last = np.asarray(batch.data, dtype=float)[-1]
        columns = self._joint_columns(tuple(batch.names))
        names = tuple(columns)
        t = batch.t_first + batch.period * (batch.n_samples - 1)
        if not names:
            return names, np.array([]), t
        if self._stacked:
            cal = self.calibrations[names[0]]
            rates = np.array([self.calibrations[j].predict_deformation(last[i])
                              for j, i in columns.items()])
            rot, _ = integrate_joint(rates, cal.joint_length_m, cal.n_steps)
            return names, matrix_to_euler_xyz(rot)[:, 0], t
        return names, np.array([float(self.calibrations[j].predict(last[i])[0])
                                for j, i in columns.items()]), t


# ------------------------------------------------------------------------ message validation
def _finite(values) -> bool:
    a = np.asarray(values, dtype=float)
    return bool(np.all(np.isfinite(a)))


def _check_batch(names, n_samples: int, period: float, values, what: str) -> None:
    if len(names) == 0:
        raise ConfigError(f"{what}: no channel names")
    if len(set(names)) != len(names):
        raise ConfigError(f"{what}: duplicate channel names")
    if not (math.isfinite(period) and period > 0.0):
        raise ConfigError(f"{what}: sample period {period!r} is not > 0")
    if len(values) != int(n_samples) * len(names):
        raise ConfigError(f"{what}: {len(values)} values for {n_samples} samples x "
                          f"{len(names)} channels")
    if not _finite(values):
        raise ConfigError(f"{what}: NaN or inf in the data")


def _check_names(names, known: set[str], what: str) -> None:
    unknown = sorted(set(names) - known)
    missing = sorted(known - set(names))
    if unknown:
        raise ConfigError(f"{what}: unknown names {unknown}")
    if missing:
        raise ConfigError(f"{what}: missing names {missing}")


class MessageChecker:
    """Rejects (ConfigError with the reason) messages the hand's detector cannot take.

    Two parts: `check_generic` (stamp, sizes, NaN: the same for every hand) and `check_hand`
    (names and channel counts of this hand); `check` does both. In sim_tick mode the node runs
    the hand part only when a message joins its tick, because the messages of a new scene's
    first tick may arrive before the /sim/tick that names the new scene's hand."""

    def __init__(self, hand: HandInfo, flexure_channels: int | None) -> None:
        self.pads = {lk.piezo_pad for lk in hand.links if lk.piezo_pad}
        self.taxels = {t for lk in hand.links for t in lk.taxels}
        self.encoders = set(hand.encoder_joints)
        self.servos = set(hand.actuators)
        self.flexure = set(hand.flexure_joints)
        self.flexure_channels = flexure_channels

    def check(self, kind: str, msg) -> None:
        self.check_generic(kind, msg)
        self.check_hand(kind, msg)

    def check_generic(self, kind: str, msg) -> None:
        stamp = from_time(msg.header.stamp)
        if not math.isfinite(stamp):
            raise ConfigError(f"{kind}: bad stamp")
        getattr(self, f"_{kind}")(msg)

    def check_hand(self, kind: str, msg) -> None:
        if kind == "piezo" and self.pads:
            _check_names(msg.pad_names, self.pads, "piezo pads")
        elif kind == "taxels" and self.taxels:
            _check_names(msg.taxel_names, self.taxels, "taxels")
        elif kind == "flexure" and self.flexure:
            _check_names(msg.joint_names, self.flexure, "flexure joints")
            n_ch = int(msg.channels_per_joint)
            if self.flexure_channels is not None and n_ch != self.flexure_channels:
                raise ConfigError(f"flexure: {n_ch} channels per joint, calibration needs "
                                  f"{self.flexure_channels}")
        elif kind in ("encoders", "servos"):
            known = self.encoders if kind == "encoders" else self.servos
            if known and not set(msg.name) <= known:
                what = "joint_states" if kind == "encoders" else "servo_states"
                raise ConfigError(f"{what}: unknown names {sorted(set(msg.name) - known)}")

    def _piezo(self, msg: PiezoArray) -> None:
        _check_batch(msg.pad_names, msg.n_samples, msg.sample_period_s, msg.voltage, "piezo")

    def _taxels(self, msg: TaxelArray) -> None:
        _check_batch(msg.taxel_names, msg.n_samples, msg.sample_period_s, msg.pressure, "taxels")

    def _flexure(self, msg: FlexureSignals) -> None:
        n_ch = int(msg.channels_per_joint)
        if n_ch < 1:
            raise ConfigError("flexure: channels_per_joint < 1")
        names = [f"{j}/{k}" for j in msg.joint_names for k in range(n_ch)]
        _check_batch(names, msg.n_samples, msg.sample_period_s, msg.voltage, "flexure")

    def _joints(self, msg: JointState, what: str) -> None:
        if len(msg.position) != len(msg.name) or len(msg.name) == 0:
            raise ConfigError(f"{what}: {len(msg.name)} names, {len(msg.position)} positions")
        if len(msg.effort) not in (0, len(msg.name)):
            raise ConfigError(f"{what}: {len(msg.effort)} efforts for {len(msg.name)} names")
        if not (_finite(msg.position) and _finite(msg.effort)):
            raise ConfigError(f"{what}: NaN or inf in the data")

    def _encoders(self, msg: JointState) -> None:
        self._joints(msg, "joint_states")

    def _servos(self, msg: JointState) -> None:
        self._joints(msg, "servo_states")

    def _arm_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        if not _finite([p.x, p.y, p.z, q.x, q.y, q.z, q.w]):
            raise ConfigError("arm pose: NaN or inf")


def check_tick(msg: SimTick) -> None:
    if not (math.isfinite(msg.sim_time_s) and math.isfinite(msg.period_s) and msg.period_s > 0):
        raise ConfigError(f"sim tick {msg.tick}: bad sim_time_s/period_s")
    if len(msg.topics) != len(msg.message_counts):
        raise ConfigError(f"sim tick {msg.tick}: {len(msg.topics)} topics, "
                          f"{len(msg.message_counts)} counts")


# ------------------------------------------------------------------------ tick assembly
class OverdueTickAssembler(TickAssembler):
    """TickAssembler that also releases the oldest announced tick when it cannot complete:
    a newer tick is complete (DDS keeps per-topic order, so its missing message is lost) or
    it has waited `timeout_s` of wall time since its SimTick arrived."""

    def __init__(self, kinds: set[str], max_pending: int = 50, accept=None) -> None:
        super().__init__(kinds, max_pending, accept)
        self.forced = 0
        self._arrived: dict[int, float] = {}

    def add(self, kind: str, msg) -> None:
        super().add(kind, msg)  # first: a new epoch must forget the old ticks' arrivals
        if kind == "tick" and int(msg.tick) in self._ticks:
            self._arrived.setdefault(int(msg.tick), time.monotonic())
        if len(self._arrived) > len(self._ticks):
            self._arrived = {k: v for k, v in self._arrived.items() if k in self._ticks}

    def _on_new_epoch(self) -> None:
        self._arrived.clear()  # tick numbers start over: an old arrival is not this tick's

    def pop_ready(self, timeout_s: float, now: float | None = None) -> list[SensorBatch]:
        now = time.monotonic() if now is None else now
        out = self.pop_complete()
        while self._ticks:
            oldest = min(self._ticks)
            newer_done = any(self._complete(p) for k, p in self._ticks.items() if k != oldest)
            if not newer_done and now - self._arrived.get(oldest, now) <= timeout_s:
                break
            pending = self._ticks.pop(oldest)
            self._arrived.pop(oldest, None)
            self.forced += 1
            if pending.tick_msg is not None:
                self._mark_delivered(pending)
            out.append(self._to_batch(pending))
            out += self.pop_complete()
        return out


def batch_from_messages(tick: int, t: float, items: dict[str, list]) -> SensorBatch:
    """Timer mode: one SensorBatch from whatever arrived (sample batches concatenated)."""
    batch = SensorBatch(tick=tick, t=t)
    for kind, conv in (("piezo", piezo_from_msg), ("taxels", taxels_from_msg),
                       ("flexure", flexure_from_msg)):
        parts = [conv(m) for m in items.get(kind, ())]
        if parts:
            parts.sort(key=lambda b: b.t_first)
            parts = [p for p in parts if p.names == parts[0].names]
            data = parts[0].data if len(parts) == 1 else np.vstack([p.data for p in parts])
            setattr(batch, kind, SampleBatch(parts[0].names, parts[0].t_first,
                                             parts[0].period, data))
    batch.encoders = [joint_sample_from_msg(m) for m in items.get("encoders", ())]
    batch.servos = [joint_sample_from_msg(m) for m in items.get("servos", ())]
    if items.get("arm_pose"):
        batch.arm_pose = arm_pose_from_msg(items["arm_pose"][-1])
    return batch


# ------------------------------------------------------------------------ per-tick processing
# Shared by the node and offline reprocessing (grasp_nodes.experiments.reprocess), so they cannot
# diverge: the same input checks, the same detector update, the same messages.
INPUT_ERRORS = (GraspNodesError, ValueError, TypeError, OverflowError)
DETECTOR_ERRORS = (GraspNodesError, ValueError, IndexError, FloatingPointError)


def check_input(checker: MessageChecker, kind: str, msg, hand_part: bool = True) -> None:
    """Raise (one of INPUT_ERRORS) if a sensor or /sim/tick message must be skipped;
    `hand_part` False leaves the hand's names to `checker.check_hand` (sim_tick mode)."""
    if kind == "tick":
        check_tick(msg)
    elif hand_part:
        checker.check(kind, msg)
    else:
        checker.check_generic(kind, msg)


def detect_tick(detector: HandContactDetector, batch: SensorBatch,
                extra_stale: tuple[str, ...] = (), frame_id: str = "palm",
                epoch_start_sec: int = 0) -> tuple[HandContactState, ContactState]:
    """One detector update and its /contacts message (tick and epoch of the batch, stamped in
    ROS time); raises one of DETECTOR_ERRORS."""
    state = detector.update(batch)
    msg = contact_state_msg(state, detector.hand, extra_stale, frame_id)
    msg.epoch = int(batch.epoch)
    return state, shift_stamp(msg, epoch_start_sec)


def joint_angles_msg(flexure_angles: FlexureAngles | None, batch: SensorBatch,
                     frame_id: str = "palm", epoch_start_sec: int = 0) -> JointState | None:
    """/hand/joint_angles of a tick (None: no flexure sensors or no flexure samples)."""
    if flexure_angles is None or batch.flexure is None or batch.flexure.n_samples == 0:
        return None
    names, theta, t = flexure_angles.angles(batch.flexure)
    msg = JointState()
    msg.header.stamp = to_time(t, epoch_start_sec)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in theta]
    return msg
