"""The simulated i-HY hand variant of thesis §6.3 "Hand Hardware" (and §5.4.1, Figs. 5.6-5.9, 6.7).

Three identical fingers, two (f0, f1) on one side of the palm and the thumb (f2) opposite. Each
finger: a proximal pin joint with a preloaded return spring, a distal elastomer flexure modelled
as a flexion + a twist revolute joint with springs, and one tendon spanning both joints, wound
on the spool of a torque-limited PD position servo (Dynamixel RX-28). The tendon only pulls:

    T = max(0, k_t * e + c_t * de/dt) if e > 0 else 0,   e = s - r_p * q_p - r_d * q_d

(s = spool travel). Because k_p / r_p << k_d / r_d the tendon first closes the proximal joint,
and bends the flexure only once the proximal link is stopped by contact or by its closing stop
(§6.3). A fourth motor rotates f0 and f1 in opposite directions about the palm normal
(0 = power, spherical, pi/2 = pinch). The stiff variant ("ihy_stiff") locks the flexure with a
rigid block (fixed joints, same geometry; §5.4.2, Fig. 5.7).

Finger frame (every finger link): +y along the finger when open, the finger closes towards
local -x (the palm centre), the flexion axes are local +z. Names and numbers: config/hands/ihy.yaml
(read through the hand's description, `grasp_nodes.core.hand_description`).

Mounting (``mounting`` in config/hands/ihy.yaml): ``overhead`` (default; §5.4.1 Fig. 5.6b and
§6.3 grasp from above, palm down) turns the palm frame by -pi/2 about the flange x axis, so the
palm normal is world -z and the fingers point down at the table; at yaw = 0 f0/f1 sit at world
+x (f0 at +y, f1 at -y), the thumb at -x, and the fingers close along world x. The arm pose is
then the palm-centre position with z = palm surface height above the table, and the arm yaw
turns the hand about the vertical. ``side`` keeps the palm frame = flange frame (palm normal
horizontal along +y, fingers closing in the horizontal plane), as the SDM hand of §2.4.
Default arm: ``baxter`` (§5.4.1); ``arm_start`` per mounting.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from grasp_nodes.core.errors import CommandError
from grasp_nodes.core.hand_description import load_hand_description
from grasp_nodes.core.hand_port import HandCmd, JointSample
from grasp_nodes.core.urdf import preshape_signs
from sim_bridge.hands.base import SimHand, quantize, quantize_floats
from sim_bridge.sensors.flexure_units import FlexureSensorBank

_DEFAULT = load_hand_description("ihy")  # the names of the default file (tests, tools)
FINGERS = _DEFAULT.fingers
THUMB = _DEFAULT.data["thumb"]
PRESHAPE_FINGERS = tuple(_DEFAULT.data["preshape_fingers"])


class RX28Servo:
    """Torque-limited PD position servo with a tendon spool (Dynamixel RX-28, §5.4.1, §6.3).

    The PD output is a motor drive (PWM duty) capped at ``torque_limit / stall_torque``; the DC
    motor then gives ``tau = stall * u - (stall / no_load_speed) * w`` (back-EMF), so the motor
    is damped by its own back-EMF and cannot exceed its no-load speed. The state is the spool
    angle (rad) at the gearbox output with the reflected rotor inertia; integrated
    semi-implicitly with the physics step.
    """

    # fixed attributes: the 1 kHz loop reads and writes them (slots are faster than a dict)
    __slots__ = ("_damping", "_damping_dt", "angle", "back_emf", "inertia", "kd", "kp", "limit",
                 "load", "r", "speed", "stall", "target")

    def __init__(self, servo: dict) -> None:
        self.r = float(servo["r_spool"])
        self.kp, self.kd = float(servo["kp"]), float(servo["kd"])
        self.limit = float(servo["torque_limit"])
        self.stall = float(servo["stall_torque"])
        self.back_emf = self.stall / float(servo["no_load_speed"])
        self.inertia = float(servo["rotor_inertia"])
        self._damping_dt, self._damping = math.nan, math.nan
        self.reset()

    def reset(self, angle: float = 0.0) -> None:
        self.angle, self.speed, self.target, self.load = float(angle), 0.0, float(angle), 0.0

    @property
    def travel(self) -> float:
        """Spool travel (m) = tendon pulled in."""
        return self.angle * self.r

    @property
    def travel_rate(self) -> float:
        return self.speed * self.r

    def step(self, dt: float, tension: float) -> None:
        """Advance one physics step with the tendon pulling back on the spool with ``tension``."""
        speed = self.speed
        drive = self.kp * (self.target - self.angle) - self.kd * speed
        limit = self.limit  # clamp = min(max(drive, -limit), limit)
        drive = limit if drive > limit else (-limit if drive < -limit else drive)
        load = self.load = tension * self.r
        # back-EMF damping is implicit (stable for any step), the rest explicit
        free = speed + dt * (drive - load) / self.inertia
        if dt != self._damping_dt:  # the divisor depends on dt only: computed once per dt
            self._damping_dt, self._damping = dt, 1.0 + dt * self.back_emf / self.inertia
        speed = self.speed = free / self._damping
        self.angle += dt * speed


class IhyHand(SimHand):
    """Simulated i-HY variant (§6.3): 3 tendon fingers with flexures, RX-28 servos, preshape."""

    base_name = "ihy"
    servo_rate_hz = 20.0
    flexure_rate_hz = None
    default_arm = "baxter"  # §5.4.1 (the description's `arm` sets it per instance)
    self_collision = True  # pinch: f0 and f1 meet in the centre (§6.3.2), they must not merge

    def __init__(
        self,
        params: dict | None = None,
        stiff: bool = False,
        rng: np.random.Generator | None = None,
        hand: str | None = None,
    ) -> None:
        super().__init__(params=params, stiff=stiff, rng=rng, hand=hand)
        g, sv = self.params["geometry"], self.params["servo"]
        self._thumb = self.params["thumb"]
        self._preshape_fingers = tuple(self.params["preshape_fingers"])
        self._preshape_sign = preshape_signs(self._preshape_fingers)
        self.servo_rate_hz = float(sv["rate_hz"])
        self._servos = {f: RX28Servo(sv) for f in self.fingers}
        self._preshape_target = 0.0
        self._preshape_cmd = 0.0
        self._tension = [0.0] * len(self.fingers)  # per finger, in `fingers` order
        self._finger_slot = {f: i for i, f in enumerate(self.fingers)}
        self._l_tip = g["distal_length"] - g["flexure_length"]
        # joint name lists in a fixed order for one getJointStates call per step
        self._prox = [f"{f}_proximal" for f in self.fingers]
        self._flex = [] if self.stiff else [f"{f}_distal_flex" for f in self.fingers]
        self._twist = [] if self.stiff else [f"{f}_distal_twist" for f in self.fingers]
        self._setup_flexure_sensors()
        self._preshape_joints = [f"{f}_preshape" for f in self._preshape_fingers]
        self._spring_joints = self._prox + self._flex + self._twist
        # the per-step constants as plain floats (read once: dict lookups cost more than the
        # arithmetic at 1 kHz); pybullet ids of the joints come in `bind`
        sp, td, ps = self.params["springs"], self.params["tendon"], self.params["preshape"]
        self._tendon_k = tuple(float(td[k]) for k in ("r_prox", "r_dist", "k_tendon",
                                                      "c_tendon"))
        self._spring_k = tuple(float(sp[k]) for k in (
            "k_prox", "preload_prox", "c_prox", "k_dist", "preload_dist", "c_dist",
            "k_twist", "c_twist"))
        self._preshape_k = (float(ps["max_speed"]), float(ps["torque_limit"]))
        self._servo_list = [self._servos[f] for f in self.fingers]
        self._flex_twist_ids: list[int] = []
        self._preshape_motors: list[tuple[int, float]] = []
        self._preshape_sent: float | None = None

    # ----------------------------------------------------------------- description
    def actuator_names(self) -> tuple[str, ...]:
        return self.info().actuators

    def preshapes(self) -> dict[str, float]:
        """Named preshapes (rad of the fourth motor), §6.3: power, spherical, pinch."""
        return dict(self.info().params["preshapes"])

    def _setup_flexure_sensors(self) -> None:
        """§3.3 / Fig. 3.13: an optical-fibre sensor in every distal flexure (none when stiff)."""
        cfg = self.description.flexure
        self.flexure_config = cfg
        self._flex_bank: FlexureSensorBank | None = None
        if cfg is None or not self.info().flexure_joints:
            self.flexure_rate_hz = None
            return
        self.flexure_rate_hz = cfg["rate_hz"]
        self._flex_bank = FlexureSensorBank(cfg["type"], cfg["unit_seeds"], cfg["rate_hz"],
                                            self.rng)

    def open_finger_reach(self) -> float:
        """How far the open fingertips reach along the palm normal (m), from the description."""
        return float(self.info().params["open_finger_reach_m"])

    def joint_names(self) -> list[str]:
        return self._preshape_joints + self._spring_joints

    def bind(
        self, client: int, body_id: int, joint_index: dict[str, int], link_index: dict[str, int]
    ) -> None:
        """Base binding, then the rubber friction of the palm and finger surfaces (§5.3)."""
        super().bind(client, body_id, joint_index, link_index)
        self._flex_twist_ids = [joint_index[n] for n in self._flex + self._twist]
        self._preshape_motors = [(joint_index[f"{f}_preshape"], float(self._preshape_sign[f]))
                                 for f in self._preshape_fingers]
        self._preshape_sent = None  # bind turned the preshape motors off: send again
        mu = self.params["contact"]
        for lk in self.info().links:
            value = mu["palm_mu"] if lk.name == "palm" else mu["finger_mu"]
            p.changeDynamics(body_id, link_index[lk.name], lateralFriction=float(value),
                             physicsClientId=client)

    # ----------------------------------------------------------------- commands
    def reset(self) -> None:
        for servo in self._servos.values():
            servo.reset(0.0)
        self._preshape_target = 0.0
        self._preshape_cmd = 0.0
        self._preshape_sent = None
        self._tension = [0.0] * len(self.fingers)

    def validate_command(self, cmd: HandCmd) -> None:
        if cmd.mode == "tension":
            raise CommandError(
                "hand ihy: actuators are position-controlled servos (§6.3); use mode 'position'"
            )
        sv, ps = self.params["servo"], self.params["preshape"]
        for key, value in cmd.setpoints.items():
            if not sv["travel_min"] <= float(value) <= sv["travel_max"]:
                raise CommandError(
                    f"hand ihy: {key}={value} m outside spool travel "
                    f"[{sv['travel_min']}, {sv['travel_max']}] m"
                )
        pre = cmd.preshape_rad
        if not isinstance(pre, (int, float)):
            raise CommandError(f"hand ihy: preshape must be a number, got {pre!r}")
        if not math.isnan(pre) and not ps["min"] <= float(pre) <= ps["max"]:
            raise CommandError(f"hand ihy: preshape {pre} rad outside [{ps['min']}, {ps['max']}]")

    def accept_command(self, cmd: HandCmd) -> None:
        if cmd.mode == "position":
            for key, value in cmd.setpoints.items():
                servo = self._servos[key.removesuffix("_tendon")]
                servo.target = float(value) / servo.r
        if not math.isnan(cmd.preshape_rad):
            self._preshape_target = float(cmd.preshape_rad)

    # ----------------------------------------------------------------- actuation
    def tendon_tension(self, finger: str) -> float:
        """Tendon tension (N) applied in the last step (ground truth)."""
        return self._tension[self._finger_slot[finger]]

    def servo_travel(self, finger: str) -> float:
        """True spool travel (m) of a finger's servo."""
        return self._servos[finger].travel

    def preshape_angle(self) -> float:
        """The fourth motor's current (rate-limited) position command, rad."""
        return self._preshape_cmd

    def actuated_joints(self) -> list[str]:
        """Proximal, flexion, twist joints (spring and tendon torques); the preshape motors are
        position-controlled by pybullet (`actuate` sends their targets)."""
        return list(self._spring_joints)

    def actuate(self, dt: float, states: tuple | list) -> list[float]:
        """Tendons, springs and servos of one physics step; the fourth motor's target.

        ``states``: getJointStates of `actuated_joints()`. Per finger, in scalar
        floats (3 fingers: cheaper than numpy's per-call overhead, the same IEEE operations):
        tendon stretch e = s - r_p q_p - r_d q_d and T = max(0, k_t e + c_t de/dt) if e > 0,
        the servo step under that load, then the joint torques
        tau_p = r_p T - (k_p q_p + preload_p) - c_p qd_p (proximal),
        tau_d = r_d T - (k_d q_d + preload_d) - c_d qd_d (flexion), -k_tw q_tw - c_tw qd_tw.
        """
        r_p, r_d, k_t, c_t = self._tendon_k
        k_p, pre_p, c_p, k_d, pre_d, c_d, k_tw, c_tw = self._spring_k
        servos, tensions = self._servo_list, self._tension
        n = len(servos)
        stiff = self.stiff
        torques = [0.0] * len(states)
        for i in range(n):
            servo = servos[i]
            qp, qpd = states[i][0], states[i][1]
            r, angle, speed = servo.r, servo.angle, servo.speed
            if stiff:  # the flexure is locked: the tendon spans the proximal joint only
                stretch = angle * r - r_p * qp
                rate = speed * r - r_p * qpd
            else:
                qf, qfd = states[n + i][0], states[n + i][1]
                stretch = angle * r - r_p * qp - r_d * qf
                rate = speed * r - r_p * qpd - r_d * qfd
            # a slack tendon transmits nothing; a taut one never pushes (T >= 0):
            # T = max(0, k_t e + c_t de/dt) if e > 0 else 0
            tension = k_t * stretch + c_t * rate if stretch > 0.0 else 0.0
            if not tension > 0.0:
                tension = 0.0
            tensions[i] = tension
            # = servo.step(dt, tension), inlined (the same operations; one call fewer per
            # finger and step at 1 kHz, issue #17)
            drive = servo.kp * (servo.target - angle) - servo.kd * speed
            limit = servo.limit
            drive = limit if drive > limit else (-limit if drive < -limit else drive)
            load = servo.load = tension * r
            free = speed + dt * (drive - load) / servo.inertia
            if dt != servo._damping_dt:
                servo._damping_dt, servo._damping = dt, 1.0 + dt * servo.back_emf / servo.inertia
            speed = servo.speed = free / servo._damping
            servo.angle = angle + dt * speed
            torques[i] = r_p * tension - (k_p * qp + pre_p) - c_p * qpd
            if not stiff:
                torques[n + i] = r_d * tension - (k_d * qf + pre_d) - c_d * qfd
                qt, qtd = states[2 * n + i][0], states[2 * n + i][1]
                torques[2 * n + i] = -k_tw * qt - c_tw * qtd
        # fourth motor: rate-limited position servo, torque-limited (pybullet motor constraint)
        max_speed, torque_limit = self._preshape_k
        step = max_speed * dt
        move = self._preshape_target - self._preshape_cmd  # clamped to [-step, step]
        self._preshape_cmd += step if move > step else (-step if move < -step else move)
        if self._preshape_cmd != self._preshape_sent:
            # a pybullet motor keeps its target between steps: re-sending an unchanged one
            # changes nothing, so only a moving preshape costs the calls
            for joint, sign in self._preshape_motors:
                p.setJointMotorControl2(
                    self.body, joint, p.POSITION_CONTROL,
                    targetPosition=sign * self._preshape_cmd, force=torque_limit,
                    maxVelocity=max_speed, physicsClientId=self.client,
                )
            self._preshape_sent = self._preshape_cmd
        return torques

    # ----------------------------------------------------------------- sensing
    def sample_servos(self, t: float) -> JointSample | None:
        """Servo encoders (0.3 deg, §6.3) as spool travel (m) and servo load (N*m) at 20 Hz."""
        sv = self.params["servo"]
        res, r_spool = math.radians(sv["resolution_deg"]), sv["r_spool"]
        load_step = sv["stall_torque"] / 1023.0  # RX-28 load register: 10 bit
        servos = self._servo_list
        # `quantize` in scalar floats (3 servos at 20 Hz: the array calls cost more than the
        # arithmetic, issue #17), the numpy form if a value is not finite
        angles = quantize_floats([s.angle for s in servos], res)
        load = quantize_floats([s.load for s in servos], load_step)
        position = (np.array([a * r_spool for a in angles]) if angles is not None else
                    quantize(np.array([s.angle for s in servos]), res) * r_spool)
        effort = (np.array(load) if load is not None else
                  quantize(np.array([s.load for s in servos]), load_step))
        return JointSample(names=self.actuator_names(), t=float(t), position=position,
                           effort=effort)

    def flexure_channels(self) -> tuple[str, ...]:
        return self._flex_bank.channels if self._flex_bank else ()

    def flexure_angles(self) -> np.ndarray:
        """True (θx flexion, θy lateral, θz twist) of each sensed flexure, (3, 3) rad.

        The flexure's joint frame (flexure_kinematics: z along the joint, x flexion) is the
        finger frame with finger z (flexion axis) -> x, finger y (along the finger) -> z; the
        simulated flexure has no lateral DOF (the stiff axis, §3.3.1), so θy = 0.
        """
        states = p.getJointStates(self.body, self._flex_twist_ids, physicsClientId=self.client)
        return self._flexure_angles_of([s[0] for s in states])

    def _flexure_angles_of(self, q: list[float]) -> np.ndarray:
        """`flexure_angles` from the positions of the flexion then the twist joints."""
        n = len(self._flex)
        return np.array([(q[i], 0.0, q[n + i]) for i in range(n)], dtype=float)

    def sample_flexure(self, t: float) -> np.ndarray | None:
        """One sample (V) of the 8 fibre channels of every distal flexure (§3.3.2, eq. 3.3)."""
        if self._flex_bank is None:
            return None
        return self._flex_bank.sample(self.flexure_angles())

    def flexure_joint_ids(self) -> list[int] | None:
        return list(self._flex_twist_ids) if self._flex_bank is not None else None

    def sample_flexure_from(self, t: float, positions: list[float]) -> np.ndarray | None:
        if self._flex_bank is None:
            return None
        n = len(self._flex)  # flexion joints, then twist joints (= `flexure_angles` θx, θz)
        return self._flex_bank.sample_uniform(positions[:n], positions[n:])

    def distal_deflection_estimate(self, spool_travel: np.ndarray, proximal: np.ndarray,
                                   load: np.ndarray | None = None) -> np.ndarray:
        """Distal angle from spool travel and proximal encoder (§6.3), tendon stretch removed."""
        td, sv = self.params["tendon"], self.params["servo"]
        stretch = 0.0 if load is None else np.asarray(load) / sv["r_spool"] / td["k_tendon"]
        return (np.asarray(spool_travel) - td["r_prox"] * np.asarray(proximal) - stretch) / td[
            "r_dist"
        ]
