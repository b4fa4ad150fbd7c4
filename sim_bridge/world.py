"""SimWorld: the pybullet lab every algorithm runs in (arm + hand + object + sensors).

One control tick (`step_control_tick`) = apply the command, run control_period / physics_dt
physics steps (default 10 ms / 1 ms: 1/240 s was measured unstable for grasps), and sample each
sensor at its own rate inside the tick (design.md): piezo and mount F/T at 1 kHz, proximal
encoders at 200 Hz (14 bit, §6.3), taxels at 100 Hz, servo encoders at 20 Hz (§6.3; the hand
quantises, 0.3° for the i-HY servos), flexure sensors at the hand's rate.

Per physics step the world does: one joint-state read of arm + hand, arm PID and hand actuation
from it, one torque write for both, stepSimulation, mount update and its
true F/T wrench (noise and quantisation for the whole tick at once), and where a sensor samples
that step ONE getContactPoints(bodyA=arm+hand) shared by every contact sensor (piezo per-link
normal forces at 1 kHz, taxel spreads at 100 Hz) and by the ground truth of the tick's last
step. Everything else happens only at the sensor's own rate.

Ground truth (object pose, lifted/held, true contact forces) lives in `world.ground_truth`,
for trial judges and metrics only; skills and detectors never read it (design.md).

Which arm and start pose a scene gets (first given wins): ``load_scene(arm=..., arm_start=...)``,
then SimConfig.arm / SimConfig.arm_start (config/sim.yaml, null = not set), then the hand's own
default (`SimHand.default_arm`, `SimHand.default_arm_start()`: config/hands/<hand>.yaml;
SDM -> wam §2.4, i-HY -> baxter §5.4.1), then "wam" / DEFAULT_ARM_START.
The arm pose is the palm-centre pose [x, y, z, yaw]; with an overhead (palm-down) hand z is the
height of the palm surface above the table (hands/base.py).
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, field, replace
from itertools import chain
from pathlib import Path

import numpy as np
import pybullet as p
import yaml

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import CommandError, ConfigError, SpecError
from grasp_nodes.core.hand_port import ControlCmd, JointSample, SampleBatch, SensorBatch
from grasp_nodes.core.mounts import check_mount
from grasp_nodes.core.urdf import RobotModel, robot_model
from grasp_nodes.core.yaml_load import safe_load
from sim_bridge import objects
from sim_bridge.arm import ARM_JOINTS, FLANGE, Arm, ArmParams, arm_geometry, validate_arm_cmd
from sim_bridge.hands.base import SimHand, create_hand, quantize, quantize_floats
from sim_bridge.object_bounds import check_object_bounds
from sim_bridge.sensors.barometer import BarometerTaxelModel
from sim_bridge.sensors.camera import render_overhead
from sim_bridge.sensors.piezo_film import PiezoFilmModel
from sim_bridge.urdf_builder import write_temp_urdf

log = logging.getLogger(__name__)

DEFAULT_ARM = "wam"
DEFAULT_ARM_START = (0.0, -0.20, 0.075, 0.0)  # side-mounted palm, §2.4 approach along +y
WRENCH_NAMES = ("fx", "fy", "fz", "tx", "ty", "tz")
NO_OBJECT = ("", "none")


def _stack(rows: list[np.ndarray]) -> np.ndarray:
    """Equal 1-D sample rows as an (n, k) array (= np.vstack). One row, the usual case at a
    control tick (taxels and flexure at 100 Hz), as a (1, k) view of it instead of a copy:
    each row is the sensor's own, read by nothing else (issue #17)."""
    return rows[0][None, :] if len(rows) == 1 else np.array(rows)


@dataclass
class SimConfig:
    """Simulation parameters (defaults from config/sim.yaml, see the notes there)."""

    physics_dt: float = 0.001
    control_period: float = 0.01
    gravity: float = -9.81
    solver_iterations: int = 50
    arm: str | None = None  # None: the hand's default arm profile
    arm_profiles: dict = field(default_factory=dict)
    arm_start: tuple[float, float, float, float] | None = None  # None: the hand's default
    piezo_rate_hz: float = 1000.0
    ft_rate_hz: float = 1000.0
    encoder_rate_hz: float = 200.0
    encoder_bits: int = 14
    taxel_rate_hz: float = 100.0
    sensors: bool = True  # False: physics and control only (benchmark baseline)

    @classmethod
    def from_yaml(cls, path: str | os.PathLike | None = None, **overrides) -> SimConfig:
        path = Path(path) if path else CONFIG_DIR / "sim.yaml"
        data: dict = {}
        if path.exists():
            try:
                data = safe_load(path.read_text()) or {}  # libyaml: ~100x faster (#17)
            except yaml.YAMLError as exc:
                raise ConfigError(f"{path}: {exc}") from exc
        sim = dict(data.get("sim", {}))
        sim.pop("source", None)
        sim["arm_profiles"] = data.get("arms", {})
        sim.update(overrides)
        unknown = set(sim) - set(cls.__dataclass_fields__)
        if unknown:
            raise ConfigError(f"{path}: unknown sim keys {sorted(unknown)}")
        if sim.get("arm_start") is not None:
            sim["arm_start"] = tuple(float(v) for v in sim["arm_start"])
        cfg = cls(**sim)
        cfg.validate()
        return cfg

    def validate(self) -> None:
        if not (self.physics_dt > 0 and self.control_period >= self.physics_dt):
            raise ConfigError("need 0 < physics_dt <= control_period")
        ratio = self.control_period / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-6:
            raise ConfigError("control_period must be a whole number of physics steps")
        for name in ("piezo_rate_hz", "ft_rate_hz", "encoder_rate_hz", "taxel_rate_hz"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0")

    def divider(self, rate_hz: float) -> int:
        """Physics steps between two samples of a sensor at ``rate_hz`` (at least 1)."""
        return max(1, round(1.0 / (rate_hz * self.physics_dt)))

    def arm_params(self, name: str | None = None) -> ArmParams:
        """Profile ``name`` (default: SimConfig.arm, else "wam"); ConfigError if unknown."""
        name = name or self.arm or DEFAULT_ARM
        if not self.arm_profiles:
            return ArmParams(name=name)
        if name not in self.arm_profiles:
            raise ConfigError(f"unknown arm profile {name!r}: {sorted(self.arm_profiles)}")
        return ArmParams.from_dict(name, dict(self.arm_profiles[name] or {}))


@dataclass
class Scene:
    """What load_scene was asked for (reset() rebuilds exactly this)."""

    hand: str
    object_spec: str
    mount: str
    object_pose: tuple | None
    seed: int
    arm_start: tuple[float, float, float, float]
    arm: str = DEFAULT_ARM  # the arm profile the scene was built with
    hand_params: dict | None = None  # overrides of the hand's config (e.g. {"mounting": "side"})


OTHER_LINK = "other"  # a hand body part that is no link of the hand description


@dataclass(frozen=True)
class HandObjectContact:
    """One hand-object contact point (ground truth, pybullet), world frame."""

    link: str  # the hand link's name (OTHER_LINK for a body part that is no hand link)
    finger: str  # its finger ("" for the palm or "other")
    position: np.ndarray  # the point on the object (m)
    normal: np.ndarray  # unit, from the object towards the hand link
    normal_force_n: float
    force_on_object_n: np.ndarray  # what the link pushes the object with: normal + friction


class GroundTruth:
    """Judge/metrics-only view of the world. Skills, detectors and the mapper never use it."""

    def __init__(self, world: SimWorld) -> None:
        self._w = world

    def object_pose(self) -> np.ndarray | None:
        """[x, y, z, roll, pitch, yaw] of the object, None without object."""
        return None if self._w.obj is None else self._w.obj.pose()

    def object_rise_m(self, pose: np.ndarray | None = None) -> float:
        """Rise (m) of the object above its rest height; ``pose``: an `object_pose()` read of
        the present state, to save a second read (the judge's per-tick check, issue #17)."""
        if pose is None:
            pose = self.object_pose()
        return 0.0 if pose is None else float(pose[2] - self._w._object_rest_z)

    def hand_touches_object(self) -> bool:
        """Some hand link pushes on the object (= ``np.any(hand_object_forces() > 0)``)."""
        return any(f > 0 for f in self._w._object_link_forces)

    def object_lifted(self, min_rise_m: float = 0.02) -> bool:
        """The object is out of its mount / off the table by at least ``min_rise_m``."""
        obj = self._w.obj
        if obj is None:
            return False
        if obj.mount is not None and not obj.mount.lifted_out():
            return False
        return self.object_rise_m() >= min_rise_m

    def object_held(self, min_rise_m: float = 0.02) -> bool:
        """Lifted AND touched by the hand (not e.g. flung away)."""
        return self.object_lifted(min_rise_m) and bool(np.any(self.hand_object_forces() > 0))

    def hand_object_forces(self) -> np.ndarray:
        """True normal force (N) of each hand link (info().links order) on the object."""
        return np.array(self._w._object_link_forces, dtype=float)

    def hand_object_wrench_force(self) -> np.ndarray:
        """World-frame force (N) the hand applies to the object (normal + friction), last step."""
        return np.array(self._w._object_force, dtype=float)

    def hand_object_contact_points(self) -> list[tuple[str, np.ndarray, float]]:
        """(link name, world position of the point on the object, normal force N) of every
        hand-object contact with a positive force, now."""
        return [(c.link, c.position, c.normal_force_n) for c in self.hand_object_contacts()
                if c.link != OTHER_LINK]

    def hand_object_contacts(self, min_force_n: float = 0.0) -> list[HandObjectContact]:
        """Every hand-object contact point now with a normal force above `min_force_n`
        (a diagnostic's view: experiments.first_touch, link_forces)."""
        w = self._w
        if w.obj is None:
            return []
        links = w.hand.info().links
        out = []
        for cp in p.getContactPoints(bodyA=w.hand.body, bodyB=w.obj.body_id,
                                     physicsClientId=w.client):
            if cp[9] <= min_force_n:
                continue
            k = w.hand._link_slot.get(cp[3])
            normal = np.asarray(cp[7], dtype=float)  # on B (the object), pointing to A
            # pybullet's normal and friction directions act on A (the hand): minus on B (the
            # vector form of _record_object_contacts' per-step scalar sum)
            push = -(normal * cp[9] + np.asarray(cp[11]) * cp[10] + np.asarray(cp[13]) * cp[12])
            out.append(HandObjectContact(
                links[k].name if k is not None else OTHER_LINK,
                links[k].finger if k is not None else "", np.asarray(cp[6], dtype=float),
                normal, float(cp[9]), push))
        return out

    def contact_forces(self) -> dict[str, float]:
        links = self._w.hand.info().links
        return {lk.name: float(f) for lk, f in zip(links, self._w._object_link_forces,
                                                   strict=True)}

    def mount_wrench(self) -> np.ndarray | None:
        """Noise-free tared mount load [fx, fy, fz, tx, ty, tz] (fixed mount only)."""
        obj = self._w.obj
        return None if obj is None or obj.mount is None else obj.mount.true_wrench()

    def arm_pose(self) -> np.ndarray:
        """True palm pose [x, y, z, yaw] (differs from the measured one by the arm offset)."""
        return self._w.arm.true_pose()

    def hand_joint_angles(self) -> dict[str, float]:
        return self._w.hand.true_joint_angles()


class SimWorld:
    """A pybullet DIRECT client holding one scene; deterministic for a given seed."""

    def __init__(self, config: SimConfig | None = None, gui: bool = False) -> None:
        self.config = config or SimConfig.from_yaml()
        self.config.validate()
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        self.scene: Scene | None = None
        self.hand: SimHand | None = None
        self.arm: Arm | None = None
        self.robot: RobotModel | None = None  # the loaded arm + hand (grasp_nodes.core.urdf)
        self.obj = None
        self.body = -1
        self.tick = 0
        self.step_count = 0
        self.last_batch: SensorBatch | None = None
        self.ground_truth = GroundTruth(self)
        # ground truth of the last step, as plain floats (arrays are made on request)
        self._object_link_forces: list[float] = []
        self._object_force = [0.0, 0.0, 0.0]
        self._object_rest_z = 0.0

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        if self.client >= 0:
            try:
                p.disconnect(self.client)
            except p.error:
                pass
            self.client = -1

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def now(self) -> float:
        return self.step_count * self.config.physics_dt

    # ------------------------------------------------------------------ scene
    def load_scene(
        self,
        hand: str,
        object_spec: str = "none",
        mount: str = "fixed",
        object_pose: tuple | None = None,
        seed: int = 0,
        arm_start: tuple | None = None,
        arm: str | None = None,
        hand_params: dict | None = None,
    ) -> None:
        """Build hand + arm + object. SpecError on a bad hand/spec/mount/arm: scene unchanged.

        ``arm`` names an arm profile of config/sim.yaml (wam | baxter | ideal) and overrides
        SimConfig.arm and the hand's default; ``hand_params`` overrides keys of the hand's
        config section (e.g. ``{"mounting": "side"}`` for the i-HY hand).
        """
        check_mount(mount)  # free | fixed | seated: grasp_nodes.core.mounts
        if hand_params is not None and not isinstance(hand_params, dict):
            raise SpecError(f"hand_params must be a mapping, got {hand_params!r}")
        rng = np.random.default_rng(seed)
        try:
            hand_obj = create_hand(hand, rng=np.random.default_rng(rng.integers(2**63)),
                                   overrides=hand_params)
        except ConfigError as exc:
            if hand_params is None:  # the config files themselves are broken
                raise
            raise SpecError(f"hand {hand!r} with hand_params {hand_params}: {exc}") from exc
        spec = None
        if str(object_spec).strip().lower() not in NO_OBJECT:
            spec = objects.parse_object_spec(object_spec)
            if object_pose is not None:
                pose = tuple(float(v) for v in object_pose)
                if len(pose) not in (3, 4) or not all(math.isfinite(v) for v in pose):
                    raise SpecError(f"object_pose must be [x, y, yaw] or [x, y, z, yaw]: {pose}")
                x, y, z, yaw = pose if len(pose) == 4 else (pose[0], pose[1], None, pose[2])
                spec = replace(spec, pose=(x, y, z, yaw))
            check_object_bounds(spec)  # size, mass, friction, pose: before the scene changes
        start = arm_start if arm_start is not None else self.config.arm_start
        if start is None:
            start = hand_obj.default_arm_start() or DEFAULT_ARM_START
        start = tuple(float(v) for v in start)
        if len(start) != 4 or not all(math.isfinite(v) for v in start):
            raise SpecError(f"arm_start must be 4 finite numbers, got {start}")
        if arm is not None and (not isinstance(arm, str) or (
                self.config.arm_profiles and arm not in self.config.arm_profiles)):
            raise SpecError(f"unknown arm {arm!r}: {sorted(self.config.arm_profiles)}")
        arm_name = arm or self.config.arm or hand_obj.default_arm
        arm_params = self.config.arm_params(arm_name)
        # everything validated: now replace the scene
        self._build(hand_obj, spec, mount, arm_params, start, rng)
        self.scene = Scene(hand, object_spec, mount, object_pose, seed, start, arm_name,
                           None if hand_params is None else dict(hand_params))

    def reset(self) -> None:
        """Rebuild the current scene from scratch (same seed: same trajectory again)."""
        if self.scene is None:
            raise SpecError("reset() before load_scene()")
        s = self.scene
        self.load_scene(s.hand, s.object_spec, s.mount, s.object_pose, s.seed, s.arm_start,
                        arm=s.arm, hand_params=s.hand_params)

    def _build(self, hand: SimHand, spec, mount: str, arm_params: ArmParams, start, rng) -> None:
        cfg, kw = self.config, {"physicsClientId": self.client}
        p.resetSimulation(**kw)
        objects.forget_table(self.client)  # body ids restart from 0: the cached table is gone
        p.setPhysicsEngineParameter(fixedTimeStep=cfg.physics_dt,
                                    numSolverIterations=cfg.solver_iterations,
                                    deterministicOverlappingPairs=1, **kw)
        p.setGravity(0, 0, cfg.gravity, **kw)
        table = objects.make_table(self.client)
        # the robot ROS publishes (/robot_description) is this model, from the same description
        robot = robot_model(hand.description, hand.stiff, arm_geometry(arm_params))
        path = write_temp_urdf(robot.to_xml())
        flags = p.URDF_USE_INERTIA_FROM_FILE
        if hand.self_collision:  # fingers collide with each other, never with their ancestors
            flags |= p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
        try:
            self.body = p.loadURDF(path, useFixedBase=True, flags=flags, **kw)
        finally:
            os.unlink(path)
        joint_index, link_index = {}, {}
        for j in range(p.getNumJoints(self.body, **kw)):
            info = p.getJointInfo(self.body, j, **kw)
            joint_index[info[1].decode()] = j
            link_index[info[12].decode()] = j
        hand_mass = sum(p.getDynamicsInfo(self.body, link_index[n], **kw)[0]
                        for n in link_index if n not in ("carriage_x", "carriage_y",
                                                         "carriage_z", FLANGE))
        self.arm = Arm(arm_params)
        self.arm.bind(self.client, self.body, joint_index, hand_mass)
        self.arm.set_joint_pose(np.asarray(start) + arm_params.offset_m)  # believed = start
        self.hand = hand
        self.robot = robot
        hand.bind(self.client, self.body, joint_index, link_index)
        self._warn_if_in_table(table, start)
        self.obj = None
        self._object_rest_z = 0.0
        if spec is not None:
            self.obj = objects.spawn_object(self.client, spec, mount,
                                            rng=np.random.default_rng(rng.integers(2**63)))
            self._object_rest_z = float(self.obj.pose()[2])
        self._setup_sensors(rng)
        self.tick = 0
        self.step_count = 0
        self.last_batch = None

    def _warn_if_in_table(self, table: int, start) -> None:
        """A start pose that puts the hand into the table explodes the contacts: say so."""
        pts = p.getClosestPoints(self.body, table, 0.0, physicsClientId=self.client)
        depth = min((cp[8] for cp in pts), default=0.0)
        if depth < -0.001:
            log.warning("hand %s at arm_start %s reaches %.1f mm into the table (palm normal %s)",
                        self.hand.name, list(start), -depth * 1000, self.hand.palm_normal())

    def _setup_sensors(self, rng: np.random.Generator) -> None:
        cfg, info = self.config, self.hand.info()
        n_steps = round(cfg.control_period / cfg.physics_dt)
        self._n_steps = n_steps
        links = info.links
        self._pad_names = tuple(lk.piezo_pad for lk in links if lk.piezo_pad)
        self._pad_slots = [k for k, lk in enumerate(links) if lk.piezo_pad]  # piezo pads' links
        self._taxels = [(name, lk.name, pos) for lk in links
                        for name, pos in zip(lk.taxels, lk.taxel_positions_m, strict=True)]
        self._div = {
            "piezo": cfg.divider(cfg.piezo_rate_hz),
            "ft": cfg.divider(cfg.ft_rate_hz),
            "encoder": cfg.divider(cfg.encoder_rate_hz),
            "taxel": cfg.divider(cfg.taxel_rate_hz),
            "servo": cfg.divider(self.hand.servo_rate_hz) if self.hand.servo_rate_hz else 0,
            "flexure": cfg.divider(self.hand.flexure_rate_hz) if self.hand.flexure_rate_hz else 0,
        }
        self._encoder_step = 2 * math.pi / (2 ** cfg.encoder_bits)
        self._piezo = self._baro = None
        seeds = rng.integers(2**63, size=3)
        self._camera_rng = np.random.default_rng(seeds[2])
        if self._pad_names:
            self._piezo = PiezoFilmModel(self._pad_names, rate_hz=cfg.piezo_rate_hz,
                                         rng=np.random.default_rng(seeds[0]))
        if self._taxels:
            self._baro = BarometerTaxelModel(self._taxels, rate_hz=cfg.taxel_rate_hz,
                                             rng=np.random.default_rng(seeds[1]),
                                             draw_ahead=True)  # its own generator
        # the joint sensors read from the step's one joint-state read of arm + hand where it
        # covers their joints: slots of their joints in it (None: the hand reads them itself)
        ids = self.arm.joint_ids + self.hand.actuation_ids
        self._encoder_slots = self._slots_in(ids, self.hand.encoder_joint_ids())
        self._flexure_slots = self._slots_in(ids, self.hand.flexure_joint_ids())
        self._encoder_passthrough = (type(self.hand).encoder_angles_from
                                     is SimHand.encoder_angles_from)
        self._object_link_forces = [0.0] * len(links)
        self._object_force = [0.0, 0.0, 0.0]

    @staticmethod
    def _slots_in(ids: list[int], wanted: list[int] | None) -> list[int] | None:
        """Positions of ``wanted`` in ``ids`` (None if any is missing or nothing is wanted)."""
        if not wanted or any(i not in ids for i in wanted):
            return None
        return [ids.index(i) for i in wanted]

    # ------------------------------------------------------------------ stepping
    def validate_command(self, cmd: ControlCmd) -> None:
        """CommandError on anything not executable; never changes state."""
        if self.hand is None:
            raise CommandError("no scene loaded")
        if not isinstance(cmd, ControlCmd):
            raise CommandError(f"expected a ControlCmd, got {type(cmd).__name__}")
        validate_arm_cmd(cmd.arm)

    def apply_command(self, cmd: ControlCmd) -> None:
        """Validate arm + hand commands completely, then hand them to arm and hand."""
        self.validate_command(cmd)
        self.hand.set_command(cmd.hand)  # validates fully before changing the hand
        self.arm.command(cmd.arm, validated=True)

    def step_control_tick(self, cmd: ControlCmd | None = None) -> SensorBatch:
        """Apply ``cmd`` (None = keep the previous one) and run one control tick."""
        if self.hand is None:
            raise CommandError("no scene loaded")
        if cmd is not None:
            self.apply_command(cmd)
        batch = self._run_tick()
        self.last_batch = batch
        return batch

    def _run_tick(self) -> SensorBatch:
        cfg, hand, arm = self.config, self.hand, self.arm
        dt, client, body = cfg.physics_dt, self.client, self.body
        sensors = cfg.sensors
        div = self._div
        obj = self.obj
        mount = obj.mount if obj is not None else None
        obj_id = obj.body_id if obj is not None else -2
        t0_step = self.step_count
        encoders: list[JointSample] = []
        servos: list[JointSample] = []
        taxel_rows: list[np.ndarray] = []
        taxel_t: list[float] = []
        flex_rows: list[np.ndarray] = []
        flex_t: list[float] = []
        pad_forces: list[list[float]] = []  # the pads' normal forces, one row per piezo sample
        pad_slots = self._pad_slots
        reactions: list[tuple[float, ...]] = []  # the F/T's raw reads, wrenches once per tick
        # what samples on which step, decided once per tick (0 = not sampled); the loop body
        # runs 1000 times per simulated second, so every lookup moved out of it counts (#17)
        piezo_div = div["piezo"] if sensors and self._piezo is not None else 0
        taxel_div = div["taxel"] if sensors and self._baro is not None else 0
        ft_div = div["ft"] if sensors and mount is not None else 0
        encoder_joints = hand.info().encoder_joints
        encoder_div = div["encoder"] if sensors and encoder_joints else 0
        servo_div = div["servo"] if sensors else 0
        flex_div = div["flexure"] if sensors else 0
        # arm + hand joints: one state read and one torque write per step (hands/base.py)
        joint_ids = arm.joint_ids + hand.actuation_ids
        n_arm = len(arm.joint_ids)
        pid, actuate, step = arm.pid, hand.actuate, p.stepSimulation
        read_joints, apply_torques, torque_mode = (p.getJointStates, p.setJointMotorControlArray,
                                                   p.TORQUE_CONTROL)
        contacts = p.getContactPoints
        mount_hook = mount.step_hook() if mount is not None else None
        last = t0_step + self._n_steps
        points: tuple = ()
        # joint sensors sampled at step s read the joint state after step s: the state read
        # that starts step s + 1 (nothing moves the joints in between), or for the tick's last
        # step one read after the loop; None: the hand reads its joints itself (issue #17)
        enc_slots = self._encoder_slots if encoder_div else None
        flex_slots = self._flexure_slots if flex_div else None
        enc_due = flex_due = 0  # the step whose joint-sensor sample waits for the next read
        # the steps on which anything but the F/T samples (or the tick ends): the other steps
        # skip every sensor's divider test with one set lookup
        sampled = {last}
        for d in (piezo_div, encoder_div, taxel_div, servo_div, flex_div):
            if d:
                sampled.update(range(t0_step + d - t0_step % d, last + 1, d))
        # pybullet's keyword parsing costs ~0.5-3 us a call: the per-step queries take their
        # arguments positionally (getContactPoints: bodyB -1, links -2 are its defaults)
        for s in range(t0_step + 1, last + 1):
            states = read_joints(body, joint_ids, client)
            if enc_due:
                encoders.append(self._encoder_sample(encoder_joints, enc_due * dt, states,
                                                     enc_slots))
                enc_due = 0
            if flex_due:
                row = hand.sample_flexure_from(flex_due * dt, [states[k][0] for k in flex_slots])
                if row is not None:
                    flex_rows.append(np.asarray(row, dtype=float))
                    flex_t.append(flex_due * dt)
                flex_due = 0
            forces = pid(dt, states[:n_arm])
            forces += actuate(dt, states[n_arm:])
            # positionally as well: pybullet's argument order puts targetPositions,
            # targetVelocities, forces, positionGains, velocityGains before the client id, and
            # in TORQUE_CONTROL it reads only the forces (the other sequences are only
            # length-checked), so the forces list fills every slot
            apply_torques(body, joint_ids, torque_mode, forces, forces, forces, forces, forces,
                          client)
            step(physicsClientId=client)
            self.step_count = s
            sampling = s in sampled
            # the one contact query of a step, made only where a sensor samples it (piezo,
            # taxels) or the tick ends (ground truth of the last step): a pure query
            if sampling and (s == last or (piezo_div and s % piezo_div == 0)
                             or (taxel_div and s % taxel_div == 0)):
                points = contacts(body, -1, -2, -2, client)
            if mount_hook is not None:  # = mount.update(), then mount.reaction() if due
                if ft_div and s % ft_div == 0:  # (update releases the peg once lifted past it)
                    reactions.append(mount_hook(True))  # noise: once per tick, below
                else:
                    mount_hook(False)
            if not sampling:
                continue
            if piezo_div and s % piezo_div == 0:
                link_forces = hand.link_normal_force_list(points)
                pad_forces.append([link_forces[k] for k in pad_slots])
            if encoder_div and s % encoder_div == 0:
                if enc_slots is not None:
                    enc_due = s
                else:
                    encoders.append(JointSample(
                        encoder_joints, s * dt,
                        self._quantise_encoders(hand.encoder_angles().tolist())))
            if taxel_div and s % taxel_div == 0:
                taxel_rows.append(self._baro.sample(hand.link_contact_profile(points)))
                taxel_t.append(s * dt)
            if servo_div and s % servo_div == 0:
                sample = hand.sample_servos(s * dt)
                if sample is not None:
                    servos.append(sample)
            if flex_div and s % flex_div == 0:
                if flex_slots is not None:
                    flex_due = s
                else:
                    row = hand.sample_flexure(s * dt)
                    if row is not None:
                        flex_rows.append(np.asarray(row, dtype=float))
                        flex_t.append(s * dt)
        if enc_due or flex_due:  # sampled on the last step: the joint state after it
            states = read_joints(body, joint_ids, client)
            if enc_due:
                encoders.append(self._encoder_sample(encoder_joints, enc_due * dt, states,
                                                     enc_slots))
            if flex_due:
                row = hand.sample_flexure_from(flex_due * dt, [states[k][0] for k in flex_slots])
                if row is not None:
                    flex_rows.append(np.asarray(row, dtype=float))
                    flex_t.append(flex_due * dt)
        self.tick += 1
        self._record_object_contacts(points, obj_id)
        t_end = self.step_count * dt
        batch = SensorBatch(tick=self.tick, t=t_end)
        batch.arm_pose = arm.measured_pose()
        batch.arm_velocity = arm.velocity()
        if not sensors:
            return batch

        def first_t(d: int) -> float:
            return (t0_step + d - (t0_step % d)) * dt

        if self._piezo is not None and pad_forces:
            volts = self._piezo.sample_batch(np.array(pad_forces, dtype=float))
            batch.piezo = SampleBatch(self._pad_names, first_t(div["piezo"]),
                                      div["piezo"] * dt, volts)
        if reactions:
            # the tick's true wrenches through the F/T model at once (the same noise draws,
            # in the same order, as sample by sample); the raw reads as one flat array
            # (numpy's nested-sequence conversion costs twice as much)
            batch.wrench = SampleBatch(WRENCH_NAMES, first_t(div["ft"]), div["ft"] * dt,
                                       mount.sensor.measure_batch(
                                           mount.wrenches_from_reactions(
                                               np.fromiter(chain(*reactions), float))))
        if taxel_rows:
            batch.taxels = SampleBatch(self._baro.taxel_names, taxel_t[0], div["taxel"] * dt,
                                       _stack(taxel_rows))
        if flex_rows:
            batch.flexure = SampleBatch(tuple(hand.flexure_channels()), flex_t[0],
                                        div["flexure"] * dt, _stack(flex_rows))
        batch.encoders = encoders
        batch.servos = servos
        return batch

    def _quantise_encoders(self, angles: list[float]) -> np.ndarray:
        """The proximal encoders' resolution (``encoder_bits``): `quantize` of the angles, in
        scalar floats where they are finite (`quantize_floats`, 200 Hz: one array call
        instead of four, issue #17)."""
        step = self._encoder_step
        q = quantize_floats(angles, step)
        return quantize(angles, step) if q is None else np.array(q)

    def _encoder_sample(self, names: tuple[str, ...], t: float, states, slots: list[int]
                        ) -> JointSample:
        """The encoders at time ``t`` from a joint-state read taken at that time."""
        q = [states[k][0] for k in slots]
        if not self._encoder_passthrough:  # the hand's encoder does something to the angle
            q = self.hand.encoder_angles_from(q).tolist()
        return JointSample(names, t, self._quantise_encoders(q))

    def _record_object_contacts(self, points, obj_id: int) -> None:
        """Ground truth of the hand's contact forces on the object (last physics step)."""
        forces = [0.0] * len(self.hand.info().links)
        t0 = t1 = t2 = 0.0  # in scalar floats, the operations of the 3-vector form
        slot = self.hand._link_slot
        for cp in points:
            if cp[2] != obj_id:
                continue
            k = slot.get(cp[3])
            if k is None:
                continue
            fn = cp[9]
            forces[k] += fn
            # contactNormalOnB points from the object (B) to the hand (A): the force on the
            # object is -fn n; friction on the object is opposite to the friction on A.
            n, f1, d1, f2, d2 = cp[7], cp[10], cp[11], cp[12], cp[13]
            t0 -= fn * n[0]
            t1 -= fn * n[1]
            t2 -= fn * n[2]
            t0 -= f1 * d1[0] + f2 * d2[0]
            t1 -= f1 * d1[1] + f2 * d2[1]
            t2 -= f1 * d1[2] + f2 * d2[2]
        self._object_link_forces = forces
        self._object_force = [t0, t1, t2]

    def joint_names(self) -> tuple[str, ...]:
        return ARM_JOINTS

    def joint_positions(self, arm: str = "true") -> dict[str, float]:
        """Position (rad, m) of every movable joint of the robot (`self.robot`), by name.

        ``arm`` "true": the arm joints where they are; "measured": where the arm believes
        they are (its calibration offset removed, = `SensorBatch.arm_pose`, §5.4.1). The hand
        joints are always the simulated ones: the simulator's joint state, as a simulator's
        joint-state broadcaster reports it (for /joint_states and /tf; skills, detectors and
        the mapper read the sensors, never this).
        """
        if self.robot is None:
            raise SpecError("joint_positions() before load_scene()")
        if arm not in ("true", "measured"):
            raise ConfigError(f"arm joint positions must be 'true' or 'measured', got {arm!r}")
        names = [j.name for j in self.robot.movable_joints]
        index = self.hand.joint_index
        states = p.getJointStates(self.body, [index[n] for n in names],
                                  physicsClientId=self.client)
        out = {n: float(st[0]) for n, st in zip(names, states, strict=True)}
        if arm == "measured":
            for n, q in zip(ARM_JOINTS, self.arm.measured_pose(), strict=True):
                out[n] = float(q)
        return out

    def scene_frames(self) -> dict[str, np.ndarray]:
        """World 4x4 poses of the scene's fixed frames: ``table`` (top face centre, z = 0) and,
        with a fixed mount, ``mount`` (the F/T reporting frame of /mount/wrench: the plate's
        top centre under the object, z up, x at the object's yaw at spawn)."""
        frames = {"table": np.eye(4)}
        mount = self.obj.mount if self.obj is not None else None
        if mount is not None:
            pose = np.eye(4)
            c, s = math.cos(mount.yaw), math.sin(mount.yaw)
            pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            pose[:3, 3] = mount.origin
            frames["mount"] = pose
        return frames

    def render_overhead(self, **kwargs):
        """Overhead camera image of the scene (sim_bridge.sensors.camera.render_overhead);
        pixel noise draws from the scene's seeded generator, so renders are reproducible."""
        if self.scene is None:
            raise SpecError("render_overhead() before load_scene()")
        kwargs.setdefault("rng", self._camera_rng)
        return render_overhead(self.client, **kwargs)
