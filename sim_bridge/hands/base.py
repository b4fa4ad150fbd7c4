# CONTRACT READY
"""The plug-in contract of a simulated hand (`SimHand`).

How a hand lives in the simulation (all of this is binding for every hand module):

* The arm (`sim_bridge.arm`) is one pybullet multibody: prismatic x, y, z and a revolute yaw
  joint ending in a link named ``flange``. The flange origin is the centre of the palm surface
  and its z axis is the world vertical (the yaw axis); ``SensorBatch.arm_pose`` [x, y, z, yaw]
  is the pose of this frame (palm centre position, rotation about the vertical).
* The palm frame of `grasp_nodes.core.hand_port` (+y palm normal = approach direction, +x
  across the palm) is the flange frame turned by `palm_rpy_in_flange()`:
  - ``palm_normal() == "horizontal"`` (side mounting, SDM hand of §2.4, test finger): no turn,
    the palm frame IS the flange frame (+z up, at yaw = 0 it coincides with the world axes);
  - ``palm_normal() == "down"`` (overhead mounting, i-HY hand of §5.4.1/§6.3): turned by
    -pi/2 about x, so the palm normal is world -z (fingers point down at the table), palm x =
    world x and palm z = world +y at yaw = 0; arm z is then the height of the palm surface
    above the table (z = 0), and yaw turns the hand about the vertical.
  The hand applies this turn in its own URDF fragment (the joint to ``parent``); the world
  publishes it as ``HandInfo.params["palm_normal"]``.
* A hand contributes its links and joints (`urdf_elements`), attached to the link named by
  ``parent`` (the flange). Arm + hand are then ONE multibody, so link masses and inertias are
  real and the arm's PID feels the hand. The links and joints of every model are built from
  the description by `grasp_nodes.core.urdf` (names documented there), the same robot the ROS
  graph publishes as /robot_description. Link and joint names must be unique (prefix them
  with the finger name).
* After loading, the world calls `bind(client, body_id, joint_index, link_index)` (names ->
  pybullet indices of the whole multibody). A hand disables pybullet's default velocity motors
  of its joints in `bind` (the base class does it for `self.joint_names()`).
* Every physics step the hand applies real torques to its `actuated_joints()`: tendon tension
  -> joint torques (tendons only pull: T = max(0, ...)), spring joints -> -k (q - q_rest) - c qd,
  servo PD (i-HY). No kinematic teleporting. The hand computes them in `actuate(dt, states)`
  from those joints' ``getJointStates`` tuples; the world reads arm + hand joints in ONE
  getJointStates call per step and applies arm forces + hand torques in ONE
  setJointMotorControlArray call (issue #17: a pybullet call costs more than the arithmetic).
  `apply_actuation(dt)` does read, `actuate`, apply for the hand alone.
* Every physics step the world makes ONE ``getContactPoints(bodyA=arm)`` call and hands the raw
  tuples to `link_normal_forces(points)` (piezo pads, 1 kHz) and, at taxel rate, to
  `link_contact_profile(points)` (barometer taxels, position along each link). The base class
  implements both generically from ``linkIndexA`` and `link_axis`.
* Sensors the world samples generically from `info()`: piezo pads (per-link normal force of
  the links that carry ``piezo_pad``), taxels (``LinkInfo.taxels``), proximal encoders
  (`encoder_angles()` for ``HandInfo.encoder_joints``; the world quantises to 14 bit at 200 Hz).
  Hand-specific sensors the hand samples itself: `sample_servos(t)` (20 Hz) and
  `sample_flexure(t)` (rate `flexure_rate_hz`, channels `flexure_channels()`). Joint sensors
  whose joints the step's state read covers are fed from it instead of their own pybullet
  read: `encoder_angles_from(positions)` (ids `encoder_joint_ids()`) and
  `sample_flexure_from(t, positions)` (ids `flexure_joint_ids()`, None = not supported).
* `set_command(cmd)` validates the whole HandCmd first (CommandError on NaN/inf, unknown
  actuator, bad mode) and only then changes state.
* Stiff variants: ``create_hand("sdm_stiff")`` builds the same geometry with the distal joint
  locked/very stiff (thesis §5.4); the hand receives ``stiff=True``.
* Passive hands (the §4.3.4 test finger) have no actuators: ``actuators=()`` and
  ``actuator_mode="none"``; any setpoint is then an unknown actuator (CommandError).
* Ground truth for judges: `true_joint_angles()`; the world adds object pose/forces.
* Self-collision (opt-in, ``self_collision = True``; the i-HY hand declares it): the world
  loads the multibody with URDF_USE_SELF_COLLISION | URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS:
  links of different fingers collide with each other (pinch fingers meet instead of passing
  through), a link never collides with its ancestors (palm, its own proximal link across a
  joint/flexure). Pairs that overlap by construction go in `self_collision_exclusions()`
  (disabled in `bind`). The SDM hand keeps it off: its opposing fingers sit at the same height,
  so with it on, their tips meet in front of the §2.4 PVC tube and the grasp never closes.
* Arm and start pose: ``default_arm`` (profile name in config/sim.yaml ``arms``) and
  `default_arm_start()` say where the hand belongs (§2.4: SDM on the planar WAM; §5.4.1: i-HY
  on the Baxter); a SimConfig or ``load_scene(arm=..., arm_start=...)`` overrides them. The
  keys ``arm`` and ``arm_start`` of the hand's description set them.
* The description (`grasp_nodes.core.hand_description`, config/hands/<hand>.yaml) is the only
  source of the hand's names and numbers: a hand builds its bodies from ``self.description``
  and `info()` is ``self.description.info(stiff)`` - the same `HandInfo` the nodes load without
  the simulator.

Registering a hand: a description file config/hands/<hand>.yaml names its ``model``; add
``model -> "module:Class"`` to `HAND_CLASSES` (the i-HY model is
``sim_bridge.hands.ihy_hand:IhyHand``). Constructor signature of every hand class:
``Class(params: dict | None = None, stiff: bool = False, rng: np.random.Generator | None = None,
hand: str | None = None)`` where ``params`` are overrides merged into the description of
``hand`` (default: the class's ``base_name``).
"""

from __future__ import annotations

import importlib
import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import pybullet as p

from grasp_nodes.core.errors import CommandError, ConfigError, SpecError
from grasp_nodes.core.hand_description import (
    STIFF_SUFFIX,
    deep_merge,
    load_hand_description,
    split_hand_name,
)
from grasp_nodes.core.hand_port import HandCmd, HandInfo, JointSample
from grasp_nodes.core.urdf import Element, hand_elements, link_axis

__all__ = ["HAND_CLASSES", "STIFF_SUFFIX", "SimHand", "create_hand", "quantize", "quantize_floats",
           "split_hand_name"]

# hand model (the description's ``model``) -> the class that simulates it
HAND_CLASSES: dict[str, str] = {
    "sdm": "sim_bridge.hands.sdm_hand:SdmHand",
    "test_finger": "sim_bridge.hands.exploration_finger:ExplorationFinger",
    "ihy": "sim_bridge.hands.ihy_hand:IhyHand",
}

# Indices into a pybullet getContactPoints tuple.
_CP_BODY_B = 2
_CP_LINK_A = 3
_CP_LINK_B = 4
_CP_POS_A = 5
_CP_POS_B = 6
_CP_NORMAL_B = 7
_CP_NORMAL_FORCE = 9


def create_hand(
    name: str, params: dict | None = None, rng: np.random.Generator | None = None,
    overrides: dict | None = None,
) -> SimHand:
    """Build a described hand by name (suffix ``_stiff`` = stiff variant). SpecError if unknown.

    ``params`` and then ``overrides`` are merged into the hand's description (config/hands/),
    e.g. ``{"mounting": "side"}`` or ``{"arm": "ideal"}``.
    """
    base, stiff = split_hand_name(name)
    merged = deep_merge(params or {}, overrides or {})
    model = load_hand_description(base, merged).model
    module_name, class_name = HAND_CLASSES[model].split(":")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as exc:
        raise SpecError(f"hand {name!r} is described but not available: {exc}") from exc
    return cls(params=merged, stiff=stiff, rng=rng, hand=base)


def quantize(value: np.ndarray | float, step: float) -> np.ndarray:
    """Round to the nearest multiple of ``step`` (encoders, servo positions)."""
    return np.round(np.asarray(value, dtype=float) / step) * step


def quantize_floats(values: list[float], step: float) -> list[float] | None:
    """`quantize` of a few plain floats, in scalar floats, value for value the same numbers:
    ``round`` of a float is numpy's round-half-even and exact, and numpy's sign of a zero
    result (-0.3 -> -0.0) is kept by the copysign. None if a value is not finite (the caller
    takes the numpy form). A sensor sample of 3-4 joints: no array call (issue #17)."""
    isfinite, copysign = math.isfinite, math.copysign
    out = []
    for v in values:
        x = v / step
        if not isfinite(x):
            return None
        r = float(round(x))
        out.append((r if r != 0.0 else copysign(0.0, x)) * step)
    return out


class SimHand(ABC):
    """Base class of every simulated hand. Subclasses fill in geometry, actuation and info."""

    #: name of the hand without the "_stiff" suffix ("sdm", "ihy", "test_finger")
    base_name: str = ""
    #: servo/joint sample rates a hand can override (Hz); None = the hand has no such sensor
    servo_rate_hz: float | None = None
    flexure_rate_hz: float | None = None
    #: arm profile (config/sim.yaml ``arms``) the hand is mounted on unless the scene overrides it
    default_arm: str = "wam"
    #: opt-in: links of different fingers collide with each other (see the module docstring)
    self_collision: bool = False

    def __init__(
        self,
        params: dict | None = None,
        stiff: bool = False,
        rng: np.random.Generator | None = None,
        hand: str | None = None,
    ) -> None:
        if hand is not None:
            self.base_name = hand
        self.description = load_hand_description(self.base_name, params)
        self.params: dict[str, Any] = self.description.data
        # mounting keys belong to the scene, not to the hand mechanics
        self.default_arm = self.description.default_arm or type(self).default_arm
        self._arm_start = self.description.arm_start()
        self.stiff = bool(stiff)
        self._info = self.description.info(self.stiff)
        self.fingers = self.description.fingers
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.client: int = -1
        self.body: int = -1
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        self._sensor_link_ids: np.ndarray = np.zeros(0, dtype=int)
        self._encoder_ids: list[int] = []
        #: pybullet ids of `actuated_joints()` (set in `bind`)
        self.actuation_ids: list[int] = []
        self._link_axes: list[tuple[float, float, float]] = []
        self._link_slot: dict[int, int] = {}
        self._sensor_link_list: list[int] = []
        self._link_names: tuple[str, ...] = ()

    # ----------------------------------------------------------------- description
    @property
    def name(self) -> str:
        return self.base_name + (STIFF_SUFFIX if self.stiff else "")

    def info(self) -> HandInfo:
        """Static description (links with pads/taxels, actuators, encoder joints, params),
        from the hand's description file: the same HandInfo `hand_description.hand_info`
        gives the nodes."""
        return self._info

    def urdf_elements(self, parent: str) -> list[Element]:
        """URDF links/joints of the hand, rooted at a fixed joint to link ``parent``: the
        description's model rules in `grasp_nodes.core.urdf` (the robot ROS publishes too)."""
        return hand_elements(self.description, self.stiff, parent)

    @abstractmethod
    def joint_names(self) -> list[str]:
        """Names of the hand's movable joints (their velocity motors get disabled in bind)."""

    def palm_normal(self) -> str:
        """Where the palm normal points in the world: "horizontal" (side) or "down" (overhead)."""
        return self._info.params["palm_normal"]

    def palm_rpy_in_flange(self) -> tuple[float, float, float]:
        """Fixed rotation (URDF rpy) from the flange frame to the palm frame."""
        return (-math.pi / 2, 0.0, 0.0) if self.palm_normal() == "down" else (0.0, 0.0, 0.0)

    def default_arm_start(self) -> tuple[float, float, float, float] | None:
        """Palm pose [x, y, z, yaw] the hand starts at (None: SimConfig's fallback)."""
        return self._arm_start

    def self_collision_exclusions(self) -> list[tuple[str, str]]:
        """Link name pairs that must never collide with each other (overlap by construction)."""
        return []

    def link_axis(self, link_name: str) -> np.ndarray:
        """Unit vector along ``link_name`` in its URDF link frame (origin at the link's joint).

        Positions along a link (taxels, contact profiles) are measured along this axis from the
        link frame origin: `grasp_nodes.core.urdf.link_axis` of the hand's model (fingers +y,
        the i-HY palm +x), the same axis the nodes place contacts and taxels with.
        """
        return np.array(link_axis(self.description.model, link_name))

    # ----------------------------------------------------------------- binding
    def bind(
        self, client: int, body_id: int, joint_index: dict[str, int], link_index: dict[str, int]
    ) -> None:
        """Remember pybullet ids, disable default motors, cache index arrays, then `reset`."""
        self.client, self.body = client, body_id
        self.joint_index, self.link_index = dict(joint_index), dict(link_index)
        missing = [n for n in self.joint_names() if n not in joint_index]
        if missing:
            raise ConfigError(f"hand {self.name}: joints {missing} not in the multibody")
        ids = [joint_index[n] for n in self.joint_names()]
        if ids:
            p.setJointMotorControlArray(
                body_id, ids, p.VELOCITY_CONTROL, forces=[0.0] * len(ids), physicsClientId=client
            )
        for a, b in self.self_collision_exclusions():
            p.setCollisionFilterPair(body_id, body_id, link_index[a], link_index[b], 0,
                                     physicsClientId=client)
        self._encoder_ids = [joint_index[n] for n in self.info().encoder_joints]
        self.actuation_ids = [joint_index[n] for n in self.actuated_joints()]
        sensor_links = [lk.name for lk in self.info().links]
        self._sensor_link_ids = np.array([link_index[n] for n in sensor_links], dtype=int)
        self._link_slot = {int(li): k for k, li in enumerate(self._sensor_link_ids)}
        self._sensor_link_list = [int(li) for li in self._sensor_link_ids]
        self._link_names = tuple(sensor_links)
        self._link_axes = [tuple(float(v) for v in self.link_axis(n)) for n in sensor_links]
        self.reset()

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Back to the initial actuator state (called by bind and by the world's reset)."""

    # ----------------------------------------------------------------- commands / actuation
    def set_command(self, cmd: HandCmd) -> None:
        """Validate the whole command, then store it (state unchanged on CommandError)."""
        if cmd.mode not in ("hold", "position", "tension"):
            raise CommandError(f"hand {self.name}: unknown hand mode {cmd.mode!r}")
        actuators = self.info().actuators
        for key, value in cmd.setpoints.items():
            if key not in actuators:
                raise CommandError(f"hand {self.name}: unknown actuator {key!r} ({actuators})")
            if not isinstance(value, (int, float)) or not math.isfinite(float(value)):
                raise CommandError(f"hand {self.name}: setpoint {key}={value!r} is not finite")
        if isinstance(cmd.preshape_rad, (int, float)) and math.isinf(cmd.preshape_rad):
            raise CommandError(f"hand {self.name}: preshape must be finite or NaN")
        self.validate_command(cmd)
        self.accept_command(cmd)

    def validate_command(self, cmd: HandCmd) -> None:  # noqa: B027 - optional hook
        """Hand-specific checks (ranges); raise CommandError. Must not change state."""

    @abstractmethod
    def accept_command(self, cmd: HandCmd) -> None:
        """Store an already validated command."""

    def actuated_joints(self) -> list[str]:
        """Names of the joints `actuate` reads and returns torques for, in its order."""
        return []

    @abstractmethod
    def actuate(self, dt: float, states: tuple | list) -> list[float]:
        """Joint torques (N*m) for the coming physics step (springs, tendons, servos), one per
        `actuated_joints()` entry, from their ``p.getJointStates`` tuples ``states``. Advances
        the hand's actuator state by ``dt``; may command other motors itself (i-HY preshape)."""

    def apply_actuation(self, dt: float) -> None:
        """Read the actuated joints, `actuate`, apply the torques (the hand alone)."""
        ids = self.actuation_ids
        states = p.getJointStates(self.body, ids, physicsClientId=self.client) if ids else ()
        torques = self.actuate(dt, states)
        if ids:
            p.setJointMotorControlArray(self.body, ids, p.TORQUE_CONTROL, forces=torques,
                                        physicsClientId=self.client)

    # ----------------------------------------------------------------- helpers for subclasses
    def joint_states(self, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """(positions, velocities) of the named joints in one pybullet call."""
        ids = [self.joint_index[n] for n in names]
        states = p.getJointStates(self.body, ids, physicsClientId=self.client)
        q = np.fromiter((s[0] for s in states), float, len(ids))
        qd = np.fromiter((s[1] for s in states), float, len(ids))
        return q, qd

    # ----------------------------------------------------------------- sensing
    def link_normal_forces(self, points: list | tuple) -> np.ndarray:
        """Summed contact normal force (N) per link of ``info().links`` from raw contact tuples."""
        return np.array(self.link_normal_force_list(points))

    def link_normal_force_list(self, points: list | tuple) -> list[float]:
        """`link_normal_forces` as a list (the 1 kHz piezo path picks its pads from it and
        makes one array per tick, issue #17)."""
        out = [0.0] * len(self._sensor_link_ids)  # floats: the same sums as a numpy += loop
        slot, body = self._link_slot, self.body
        for cp in points:  # = _sensed_contacts without its positions (1 kHz piezo pads)
            k = slot.get(cp[_CP_LINK_A])
            if k is not None:
                out[k] += cp[_CP_NORMAL_FORCE]
            if cp[_CP_BODY_B] == body:
                k = slot.get(cp[_CP_LINK_B])
                if k is not None:
                    out[k] += cp[_CP_NORMAL_FORCE]
        return out

    def _sensed_contacts(self, points: list | tuple):
        """(sensor slot, contact position, normal force) of every contact a sensed link takes.

        A contact between two links of this body (a finger pressing on another) is one
        pybullet point, reported with the pair's first link as A: both links bear its force,
        so each is credited at its own contact position (action and reaction)."""
        slot = self._link_slot
        for cp in points:
            k = slot.get(cp[_CP_LINK_A])
            if k is not None:
                yield k, cp[_CP_POS_A], cp[_CP_NORMAL_FORCE]
            if cp[_CP_BODY_B] == self.body:
                k = slot.get(cp[_CP_LINK_B])
                if k is not None:
                    yield k, cp[_CP_POS_B], cp[_CP_NORMAL_FORCE]

    def link_contact_profile(self, points: list | tuple) -> dict[str, list[tuple[float, float]]]:
        """{link name: [(position along link from its joint (m), normal force (N)), ...]}."""
        names = self._link_names
        by_slot: dict[int, list] = {}
        slot, body = self._link_slot, self.body
        for cp in points:  # = _sensed_contacts with force > 0, inlined (100 Hz, issue #17)
            force = cp[_CP_NORMAL_FORCE]
            if not force > 0.0:
                continue
            k = slot.get(cp[_CP_LINK_A])
            if k is not None:
                by_slot.setdefault(k, []).append((cp[_CP_POS_A], force))
            if cp[_CP_BODY_B] == body:
                k = slot.get(cp[_CP_LINK_B])
                if k is not None:
                    by_slot.setdefault(k, []).append((cp[_CP_POS_B], force))
        profile: dict[str, list[tuple[float, float]]] = {name: [] for name in names}
        if not by_slot:
            return profile
        slots = sorted(by_slot)
        ids = [self._sensor_link_list[k] for k in slots]
        states = p.getLinkStates(body, ids, physicsClientId=self.client)
        for k, st in zip(slots, states, strict=True):
            o0, o1, o2 = st[4]
            m = p.getMatrixFromQuaternion(st[5])  # row-major link rotation R
            a0, a1, a2 = self._link_axes[k]
            entries = profile[names[k]]
            for pos, force in by_slot[k]:
                # ((R.T @ (pos - origin)) @ axis) in scalar floats, summed in the order numpy
                # sums these 3-vectors (checked bit-equal): 3-vector numpy calls cost more
                # than the arithmetic
                d0, d1, d2 = pos[0] - o0, pos[1] - o1, pos[2] - o2
                l0 = m[0] * d0 + m[3] * d1 + m[6] * d2
                l1 = m[1] * d0 + m[4] * d1 + m[7] * d2
                l2 = m[2] * d0 + m[5] * d1 + m[8] * d2
                entries.append((l0 * a0 + l1 * a1 + l2 * a2, float(force)))
        return profile

    def encoder_angles(self) -> np.ndarray:
        """True angles (rad) of ``info().encoder_joints`` (the world quantises and timestamps)."""
        if not self._encoder_ids:
            return np.zeros(0)
        states = p.getJointStates(self.body, self._encoder_ids, physicsClientId=self.client)
        return self.encoder_angles_from([s[0] for s in states])

    def encoder_joint_ids(self) -> list[int]:
        """pybullet ids of ``info().encoder_joints`` (`encoder_angles_from` takes their
        positions in this order)."""
        return list(self._encoder_ids)

    def encoder_angles_from(self, positions: list[float]) -> np.ndarray:
        """`encoder_angles` from the joints' positions (rad) as the world's one joint-state
        read of a step gives them: what the encoder does to the true angle (here nothing)."""
        return np.array(positions, dtype=float)

    def sample_servos(self, t: float) -> JointSample | None:
        """Servo encoders + load at ``servo_rate_hz`` (None if the hand has no servos)."""
        return None

    def flexure_channels(self) -> tuple[str, ...]:
        """Names "<joint>/<k>" of the flexure sensor channels (empty if none)."""
        return ()

    def sample_flexure(self, t: float) -> np.ndarray | None:
        """One sample of every flexure channel (V) at ``flexure_rate_hz``."""
        return None

    def flexure_joint_ids(self) -> list[int] | None:
        """pybullet ids of the joints whose positions one flexure sample reads, for
        `sample_flexure_from` (None: the hand reads them itself in `sample_flexure`)."""
        return None

    def sample_flexure_from(self, t: float, positions: list[float]) -> np.ndarray | None:
        """`sample_flexure` from the positions of `flexure_joint_ids` (the world's one
        joint-state read of the step): the same sample, one pybullet call fewer."""
        return self.sample_flexure(t)

    def true_joint_angles(self) -> dict[str, float]:
        """Ground truth of every hand joint (for judges/metrics only)."""
        names = self.joint_names()
        if not names:
            return {}
        q = self.joint_states(names)[0]
        return dict(zip(names, (float(v) for v in q), strict=True))
