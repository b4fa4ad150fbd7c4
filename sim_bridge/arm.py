"""The simulated arm: prismatic x, y, z + revolute yaw ending in a ``flange`` (= palm frame).

Two profiles, both real dynamics (force-controlled joints, pybullet's default velocity motors
disabled, real moving masses):

* ``wam`` — the planar 3-DOF set-up of thesis §2.4: Cartesian position commands turned into
  velocity-limited trajectories, PID at 1 kHz (one control update per physics step) with
  gravity feed-forward (§2.4: "feedforward model of the forces on the arm ... gravity"),
  "arrived" = within 1 mm of the target (§2.4). The moving mass is several kg, so stopping
  after a contact takes time and force: manipulator inertia dominates the contact forces (§2.6).
  A "stop" is a trajectory-level stop: the reference keeps its direction and decelerates at
  ``stop_decel_m_s2`` to rest (§2.6: "by the time the manipulator was able to be stopped, the
  applied force rose substantially"; "the various time delays ... deceleration of the arm
  inertia"); 0 freezes the reference at the measured pose (an ideal stop). z is only used for
  the lift (§2.4: shoulder roll lifts the object).
* ``ideal`` — the WAM-like controller with no imperfections (tests, baselines).
* ``baxter`` — a Cartesian arm with the imperfections of §5.4.1: series-elastic compliance
  (low servo stiffness, no integral action), backlash (a dead band in the servo error) and a
  calibration offset between where the arm believes it is and where it is; positioning errors
  of several cm under load, z worst. All configurable; zero gives an ideal arm.

Which profile a scene uses: the hand's ``default_arm`` (SDM: wam, §2.4; i-HY: baxter, §5.4.1)
unless SimConfig.arm or ``SimWorld.load_scene(arm=...)`` names another one.

The arm's links and joints come from `grasp_nodes.core.urdf` (`arm_geometry` gives it this
profile's masses and limits); the hand (`sim_bridge.hands.base.SimHand`) is attached to the
``flange`` link so arm + hand are one multibody.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from grasp_nodes.core.errors import CommandError, ConfigError
from grasp_nodes.core.hand_port import ArmCmd
from grasp_nodes.core.urdf import ARM_JOINTS, FLANGE, ArmGeometry  # noqa: F401 - FLANGE re-exported
from grasp_nodes.core.warn_once import WarnOnce

log = logging.getLogger(__name__)

GRAVITY = 9.81


def _vec4(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.repeat(arr, 4)
    if arr.size == 3:  # x, y, z given; yaw gets the x value
        arr = np.append(arr, arr[0])
    if arr.size != 4 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"arm parameter {name} must be 1, 3 or 4 finite numbers, got {value!r}")
    return arr


@dataclass
class ArmParams:
    """Arm profile; every number comes from config/sim.yaml (see the notes there)."""

    name: str = "wam"
    link_masses_kg: tuple[float, float, float, float] = (2.0, 1.5, 0.5, 0.5)
    kp: np.ndarray = field(default_factory=lambda: np.array([2000.0, 2000.0, 4000.0, 40.0]))
    ki: np.ndarray = field(default_factory=lambda: np.array([4000.0, 4000.0, 8000.0, 40.0]))
    kd: np.ndarray = field(default_factory=lambda: np.array([180.0, 180.0, 250.0, 2.0]))
    force_limit: np.ndarray = field(default_factory=lambda: np.array([150.0, 150.0, 300.0, 20.0]))
    default_speed: float = 0.05  # m/s
    max_speed: float = 0.25  # m/s
    yaw_speed: float = 1.0  # rad/s
    max_accel: float = 1.0  # m/s^2 of the reference trajectory
    stop_decel_m_s2: float = 0.0  # reference deceleration of a "stop"; 0 = freeze at once
    arrive_tol_m: float = 0.001  # §2.4
    workspace_lo: np.ndarray = field(default_factory=lambda: np.array([-0.6, -0.6, 0.0, -math.pi]))
    workspace_hi: np.ndarray = field(default_factory=lambda: np.array([0.6, 0.6, 0.6, math.pi]))
    gravity_ff: bool = True
    backlash_m: np.ndarray = field(default_factory=lambda: np.zeros(4))
    offset_m: np.ndarray = field(default_factory=lambda: np.zeros(4))

    @classmethod
    def from_dict(cls, name: str, d: dict) -> ArmParams:
        known = set(cls.__dataclass_fields__)
        unknown = set(d) - known - {"source", "notes"}
        if unknown:
            raise ConfigError(f"arm profile {name!r}: unknown keys {sorted(unknown)}")
        kw = {k: v for k, v in d.items() if k in known}
        for key in ("kp", "ki", "kd", "force_limit", "workspace_lo", "workspace_hi",
                    "backlash_m", "offset_m"):
            if key in kw:
                kw[key] = _vec4(kw[key], key)
        if "link_masses_kg" in kw:
            masses = tuple(float(m) for m in kw["link_masses_kg"])
            if len(masses) != 4 or min(masses) <= 0:
                raise ConfigError(f"arm {name}: link_masses_kg must be 4 positive numbers")
            kw["link_masses_kg"] = masses
        params = cls(name=name, **kw)
        if params.max_speed <= 0 or params.default_speed <= 0 or params.max_accel <= 0:
            raise ConfigError(f"arm {name}: speeds and acceleration must be > 0")
        if not math.isfinite(params.stop_decel_m_s2) or params.stop_decel_m_s2 < 0:
            raise ConfigError(f"arm {name}: stop_decel_m_s2 must be >= 0 (0 = ideal stop)")
        return params


def arm_geometry(params: ArmParams, base_z: float = 0.0) -> ArmGeometry:
    """What the URDF (`grasp_nodes.core.urdf.arm_elements`) needs of an arm profile."""
    return ArmGeometry(name=params.name, link_masses_kg=tuple(params.link_masses_kg),
                       lower=tuple(float(v) for v in params.workspace_lo),
                       upper=tuple(float(v) for v in params.workspace_hi), base_z=base_z)


def validate_arm_cmd(cmd: ArmCmd) -> None:
    """CommandError on unknown mode, non-finite target or speed. Never changes state."""
    if cmd.mode not in ("hold", "position", "stop"):
        raise CommandError(f"unknown arm mode {cmd.mode!r} (hold | position | stop)")
    if not isinstance(cmd.max_speed, (int, float)) or not math.isfinite(float(cmd.max_speed)):
        raise CommandError(f"arm max_speed must be finite, got {cmd.max_speed!r}")
    if cmd.max_speed < 0:
        raise CommandError(f"arm max_speed must be >= 0, got {cmd.max_speed}")
    if cmd.mode == "position":
        if cmd.target is None:
            raise CommandError("arm position command without a target")
        target = cmd.target
        if not (isinstance(target, np.ndarray) and target.shape == (4,)
                and target.dtype == np.float64):  # (the usual one: no conversion needed)
            target = np.asarray(target, dtype=float).reshape(-1)
            if target.size != 4:
                raise CommandError(f"arm target must be [x, y, z, yaw], got {cmd.target!r}")
        values = target.tolist()
        if not all(math.isfinite(v) for v in values):
            raise CommandError(f"arm target must be finite, got {values}")


_AT_REST = [0.0, 0.0, 0.0, 0.0]  # a reference velocity at rest (`Arm.pid`)


class Arm:
    """Controller of the arm joints of one multibody; `control(dt)` once per physics step."""

    def __init__(self, params: ArmParams) -> None:
        self.p = params
        self.client = -1
        self.body = -1
        self._ids: list[int] = []
        self._gravity_load = np.zeros(4)
        # The state the 1 kHz loop updates is kept in plain Python lists of floats: on 4
        # elements, float arithmetic is several times cheaper than numpy's per-call overhead
        # and gives the same IEEE results element by element (issue #17). `ref`, `ref_vel`,
        # `goal` expose them as arrays.
        self._ref = [0.0] * 4  # reference trajectory position (in the arm's belief frame)
        self._ref_vel = [0.0] * 4
        self._goal = [0.0] * 4
        self.speed = params.default_speed
        self.mode = "hold"
        self._integral = [0.0] * 4
        self._q = [0.0] * 4
        self._qd = [0.0] * 4
        self._warn = WarnOnce(log)  # the arm lives one scene: once per scene per cause
        self._workspace: tuple = (None, None, [], [])  # (lo, hi) arrays and as lists
        self._gains: list[tuple[float, ...]] = []

    @property
    def ref(self) -> np.ndarray:
        """Reference trajectory position [x, y, z, yaw] (belief frame), a copy."""
        return np.array(self._ref)

    @property
    def ref_vel(self) -> np.ndarray:
        return np.array(self._ref_vel)

    @property
    def goal(self) -> np.ndarray:
        """The pose the reference is heading to (belief frame), a copy."""
        return np.array(self._goal)

    # ------------------------------------------------------------------ binding
    def bind(
        self, client: int, body: int, joint_index: dict[str, int], carried_mass: float
    ) -> None:
        """Disable default motors and start holding the current pose."""
        self.client, self.body = client, body
        self._ids = [joint_index[n] for n in ARM_JOINTS]
        p.setJointMotorControlArray(body, self._ids, p.VELOCITY_CONTROL, forces=[0.0] * 4,
                                    physicsClientId=client)
        m = self.p.link_masses_kg
        z_mass = m[2] + m[3] + carried_mass
        g = z_mass * GRAVITY if self.p.gravity_ff else 0.0
        self._gravity_load = np.array([0.0, 0.0, g, 0.0])
        # anti-windup: the integral term alone may not exceed the force limit
        self._i_lim = self.p.force_limit / np.maximum(self.p.ki, 1e-9)
        self._has_backlash = bool(np.any(self.p.backlash_m > 0))
        prm = self.p
        # per joint: (kp, ki, kd, force limit, integral limit, offset, half backlash, gravity)
        self._gains = list(zip(*(np.asarray(v, dtype=float).tolist() for v in (
            prm.kp, prm.ki, prm.kd, prm.force_limit, self._i_lim, prm.offset_m,
            0.5 * prm.backlash_m, self._gravity_load)), strict=True))
        self._read()
        self._hold_here()
        self.mode = "hold"

    def set_joint_pose(self, pose: np.ndarray) -> None:
        """Teleport the joints to a TRUE pose (scene set-up only, before any stepping)."""
        for jid, q in zip(self._ids, pose, strict=True):
            p.resetJointState(self.body, jid, float(q), 0.0, physicsClientId=self.client)
        self._read()
        self._hold_here()

    def _hold_here(self) -> None:
        """Reference and goal = the measured pose, at rest, integral cleared."""
        self._ref = self.measured_pose().tolist()
        self._goal = list(self._ref)
        self._ref_vel = [0.0] * 4
        self._integral = [0.0] * 4

    # ------------------------------------------------------------------ state
    def _read(self) -> None:
        states = p.getJointStates(self.body, self._ids, physicsClientId=self.client)
        self._q = [s[0] for s in states]
        self._qd = [s[1] for s in states]

    def true_pose(self) -> np.ndarray:
        return np.array(self._q)

    def measured_pose(self) -> np.ndarray:
        """What the arm believes (forward kinematics with its calibration offset, §5.4.1)."""
        return np.array(self._q) - self.p.offset_m

    def velocity(self) -> np.ndarray:
        return np.array(self._qd)

    def arrived(self) -> bool:
        """Within `arrive_tol_m` (1 mm, §2.4) of the goal in x, y, z, and the reference done."""
        err = np.abs(self.measured_pose() - self.goal)
        return bool(np.all(err[:3] <= self.p.arrive_tol_m) and self._ref == self._goal)

    # ------------------------------------------------------------------ commands
    def clamp_to_workspace(self, target: np.ndarray) -> np.ndarray:
        # = np.clip (finite targets: validated), without its wrapper's cost at every tick
        clamped = np.minimum(np.maximum(target, self.p.workspace_lo), self.p.workspace_hi)
        if (clamped != target).any():
            # a guarded move re-sends a moving goal every tick: one line per scene, not per tick
            self._warn.warning("arm target %s beyond workspace, clamped to %s",
                               np.round(target, 4).tolist(), np.round(clamped, 4).tolist())
        return clamped

    def _clamped_goal(self, target) -> list[float]:
        """`clamp_to_workspace(target).tolist()`: the clip in scalar floats (np.maximum and
        np.minimum return their second operand on a tie: so do these conditionals), the
        numpy form (and its warning) only when it clips. A command per tick (issue #17)."""
        t = np.asarray(target, dtype=float).reshape(4).tolist()
        lo, hi = self.p.workspace_lo, self.p.workspace_hi
        if self._workspace[0] is not lo or self._workspace[1] is not hi:
            self._workspace = (lo, hi, lo.tolist(), hi.tolist())
        low, high = self._workspace[2], self._workspace[3]
        goal = []
        for x, a, b in zip(t, low, high, strict=True):
            x = x if x > a else a  # = np.maximum(x, a)
            goal.append(x if x < b else b)  # = np.minimum(x, b)
        if goal != t:
            return self.clamp_to_workspace(np.array(t)).tolist()
        return goal

    def command(self, cmd: ArmCmd, validated: bool = False) -> None:
        """Take ``cmd`` (CommandError before any change if it is invalid); ``validated``: the
        caller has just run `validate_arm_cmd` on it (the world, every tick)."""
        if not validated:
            validate_arm_cmd(cmd)
        if cmd.mode == "position":
            self._goal = self._clamped_goal(cmd.target)
            speed = cmd.max_speed if cmd.max_speed > 0 else self.p.default_speed
            if speed > self.p.max_speed:
                self._warn.warning("arm speed %.3f m/s above limit, clamped to %.3f", speed,
                                   self.p.max_speed)
            self.speed = min(speed, self.p.max_speed)
            self.mode = "position"
        elif cmd.mode == "stop":
            if self.mode != "stop":
                if self.p.stop_decel_m_s2 > 0:
                    # a trajectory-level stop: the reference brakes from its present velocity
                    # (`_brake_reference`); yaw stops where its reference is
                    self._ref[3] = self._goal[3] = self._ref[3]
                    self._ref_vel[3] = 0.0
                else:  # an ideal stop: freeze the reference where the arm is
                    self._ref = self.measured_pose().tolist()
                    self._ref_vel = [0.0] * 4
                    self._goal = list(self._ref)
            self.mode = "stop"
        else:
            if self.mode != "hold":
                self._goal = list(self._ref)
                self._ref_vel = [0.0] * 4
            self.mode = "hold"

    # ------------------------------------------------------------------ control loop
    def _advance_reference(self, dt: float) -> None:
        """Velocity- and acceleration-limited straight line from ref to goal (x, y, z); yaw
        moves at `yaw_speed`. Scalar floats, in the operation order of the vector form
        ``ref += (goal - ref) / |goal - ref| * step``."""
        ref, rv, goal = self._ref, self._ref_vel, self._goal
        l0, l1, l2 = goal[0] - ref[0], goal[1] - ref[1], goal[2] - ref[2]
        dist = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
        if dist > 1e-12:
            v_now = math.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
            v_brake = math.sqrt(2.0 * self.p.max_accel * dist)
            v = min(self.speed, v_brake, v_now + self.p.max_accel * dt)
            step = min(v * dt, dist)
            if step >= dist:
                ref[0], ref[1], ref[2] = goal[0], goal[1], goal[2]
                rv[0] = rv[1] = rv[2] = 0.0
            else:
                u0, u1, u2 = l0 / dist, l1 / dist, l2 / dist
                ref[0] += u0 * step
                ref[1] += u1 * step
                ref[2] += u2 * step
                speed = step / dt
                rv[0], rv[1], rv[2] = u0 * speed, u1 * speed, u2 * speed
        else:
            ref[0], ref[1], ref[2] = goal[0], goal[1], goal[2]
            rv[0] = rv[1] = rv[2] = 0.0
        dyaw = goal[3] - ref[3]
        step = self.p.yaw_speed * dt
        if abs(dyaw) <= step:
            ref[3] = goal[3]
            rv[3] = 0.0
        else:
            ref[3] += math.copysign(step, dyaw)
            rv[3] = math.copysign(self.p.yaw_speed, dyaw)

    def _brake_reference(self, dt: float) -> None:
        """A stop: the x, y, z reference keeps its direction and slows by `stop_decel_m_s2`
        per second until at rest, where the goal becomes the reference (held by the PID)."""
        rv, ref = self._ref_vel, self._ref
        v = math.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
        if v <= 0.0:
            return
        v_new = v - self.p.stop_decel_m_s2 * dt
        if v_new <= 0.0:  # at rest within this step: the remaining travel v^2 / (2 a)
            scale = 0.5 * v / self.p.stop_decel_m_s2
            for k in range(3):
                ref[k] += rv[k] * scale
                rv[k] = 0.0
            self._goal[:3] = ref[:3]
            return
        f = v_new / v
        for k in range(3):
            rv[k] *= f
            ref[k] += rv[k] * dt
        self._goal[:3] = ref[:3]

    @property
    def joint_ids(self) -> list[int]:
        """pybullet ids of the x, y, z, yaw joints (the order of `pid`'s states and forces)."""
        return self._ids

    def control(self, dt: float) -> None:
        """One PID update (read joints, advance the reference, apply joint forces): one
        getJointStates and one setJointMotorControlArray call around `pid`."""
        states = p.getJointStates(self.body, self._ids, physicsClientId=self.client)
        p.setJointMotorControlArray(self.body, self._ids, p.TORQUE_CONTROL,
                                    forces=self.pid(dt, states), physicsClientId=self.client)

    def pid(self, dt: float, states: tuple | list) -> list[float]:
        """Joint forces of one PID update from the joints' getJointStates tuples ``states``
        (the world reads arm and hand in one call); advances the reference by ``dt``.

        Per joint: err = ref - (q - offset) (dead band of width backlash around the reference),
        anti-windup-clamped integral, F = kp err + ki I + kd (ref_vel - qd) + gravity, clamped
        to the force limit."""
        s0, s1, s2, s3 = states  # x, y, z, yaw (no comprehension: a call per step)
        q = self._q = [s0[0], s1[0], s2[0], s3[0]]
        qd = self._qd = [s0[1], s1[1], s2[1], s3[1]]
        if self.mode == "position":
            # arrived and at rest, advancing the reference changes nothing: skip its cost
            if self._ref != self._goal or self._ref_vel != _AT_REST:
                self._advance_reference(dt)
        elif self.mode == "stop" and self._ref_vel[:3] != [0.0, 0.0, 0.0]:
            self._brake_reference(dt)
        backlash = self._has_backlash
        integral, ref, ref_vel = self._integral, self._ref, self._ref_vel
        forces = []
        # clamps as conditionals: = min(max(x, -lim), lim) (NaN alike), at a fraction of the
        # cost of the builtins' calls
        for k, (kp, ki, kd, f_lim, i_lim, offset, half_bl, grav) in enumerate(self._gains):
            err = ref[k] - (q[k] - offset)
            if backlash:  # = sign(err) * max(|err| - backlash / 2, 0)
                if err > half_bl:
                    err = err - half_bl
                elif err < -half_bl:
                    err = -(-err - half_bl)
                else:
                    err = 0.0
            i = integral[k] + err * dt
            i = i_lim if i > i_lim else (-i_lim if i < -i_lim else i)
            integral[k] = i
            force = kp * err + ki * i + kd * (ref_vel[k] - qd[k])
            force += grav
            forces.append(f_lim if force > f_lim else (-f_lim if force < -f_lim else force))
        return forces
