"""The SDM Hand (thesis Fig. 1.3, §2.2, §2.4; Dollar & Howe): four two-link compliant fingers
driven by ONE tendon through a pulley differential.

Mechanics (every number in config/hands/sdm.yaml, read through the hand's description):

* Each finger: proximal link on a spring joint to the palm, distal link on a spring joint to
  the proximal link (the SDM Hand's flexure joints, modelled as revolute joints with linear
  torsional springs and damping: tau = -k q - c qd, q = 0 at the rest pose).
* One actuator. The pulley tree splits the motor tendon tension T equally: every finger's
  tendon carries T / 4 regardless of its position (Fig. 1.3 centre). A finger tendon routed
  over both joints with moment arms r1, r2 gives joint torques T_f r1 and T_f r2. Tendons only
  pull: T = max(0, .).
* Because the distal spring is stiffer per unit tendon torque (k2 / r2 >> k1 / r1, after
  Dollar & Howe's recommendation of a soft base joint), a free finger closes about its base
  first; once the proximal link is blocked by the object, the tendon bends the distal joint.
* Actuator modes (HandCmd, actuator ``tendon``):
  - ``tension``: setpoint = motor tendon tension in N (0 .. max_tension_n); the motor reaches it
    with a first-order lag ``tension_tau_s``.
  - ``position``: setpoint = motor spool travel in m; the spool moves at ``spool_speed_m_s`` and
    drives the tendon through a series spring ``series_k_n_per_m``:
    T = max(0, k_s (x_spool - x_tendon)), x_tendon = mean finger tendon excursion (pulley tree
    virtual work: T x = sum_f (T / 4) e_f).
  - ``hold``: keep the previous setpoint.
* A piezofilm pad on every link: 8 pads "<finger>_proximal" / "<finger>_distal" (§2.2).
* Stiff variant (``sdm_stiff``): the distal joint is a fixed joint at its rest angle (a rigid
  block across the joint, §5.4); same geometry, the tendon acts on the proximal joint only.

Frames: the palm frame is the flange frame (hands/base.py). Fingers f0, f1 sit at x = -w/2
(z = +dz, -dz), f2, f3 at x = +w/2; they extend along +y and close towards x = 0 (rotation
about -z on the left, +z on the right), i.e. the fingers close in the horizontal plane of the
planar workspace (§2.4, Fig. 2.3).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pybullet as p

from grasp_nodes.core.errors import CommandError
from grasp_nodes.core.hand_port import HandCmd, JointSample
from grasp_nodes.core.warn_once import WarnOnce
from sim_bridge.hands.base import SimHand
from sim_bridge.sensors.flexure_units import FlexureSensorBank

log = logging.getLogger(__name__)

ACTUATOR = "tendon"


class SdmHand(SimHand):
    base_name = "sdm"

    def __init__(self, params=None, stiff=False, rng=None, hand=None) -> None:
        super().__init__(params, stiff, rng, hand)
        self._warn = WarnOnce(log)  # a hand lives one scene: once per scene per cause
        self.k = merged = self.description.mechanics  # the numbers (+ derived palm_width_m)
        self.servo_rate_hz = merged["servo_rate_hz"]
        fingers = self.fingers
        self._prox = [f"{f}_proximal_joint" for f in fingers]
        self._dist = [f"{f}_distal_joint" for f in fingers]
        self._joints = self._prox + ([] if self.stiff else self._dist)
        n = len(fingers)
        self._k_vec = np.array([merged["proximal_k_nm_per_rad"]] * n
                               + ([] if stiff else [merged["distal_k_nm_per_rad"]] * n))
        self._c_vec = np.array([merged["proximal_damping_nms_per_rad"]] * n
                               + ([] if stiff else [merged["distal_damping_nms_per_rad"]] * n))
        self._r_vec = np.array([merged["proximal_pulley_r_m"]] * n
                               + ([] if stiff else [merged["distal_pulley_r_m"]] * n))
        self._r_list, self._k_list, self._c_list = (v.tolist() for v in (
            self._r_vec, self._k_vec, self._c_vec))  # floats for the 1 kHz loop (`actuate`)
        self._setup_flexure_sensors()
        self.reset()

    # ----------------------------------------------------------------- description
    def _setup_flexure_sensors(self) -> None:
        """§3.2 phototransistor sensor on every compliant joint (the locked one has none)."""
        cfg = self.description.flexure
        self.flexure_config = cfg
        self._flex_bank = None
        self.flexure_rate_hz = None
        if cfg is None:
            return
        seeds = {j: cfg["unit_seeds"][j] for j in self.info().flexure_joints}
        self.flexure_rate_hz = cfg["rate_hz"]
        self._flex_bank = FlexureSensorBank(cfg["type"], seeds, cfg["rate_hz"], self.rng)

    def joint_names(self) -> list[str]:
        return list(self._joints)

    def bind(self, client, body_id, joint_index, link_index) -> None:
        super().bind(client, body_id, joint_index, link_index)
        # compliant urethane surfaces (§2.2 fingerpads): a spring-damper contact, not rigid
        soft = {"contactStiffness": self.k["contact_stiffness_n_per_m"],
                "contactDamping": self.k["contact_damping_ns_per_m"]}
        for f in self.fingers:
            for seg in ("proximal", "distal"):
                p.changeDynamics(body_id, link_index[f"{f}_{seg}"],
                                 lateralFriction=self.k["pad_friction"], physicsClientId=client,
                                 **soft)
        p.changeDynamics(body_id, link_index["palm"], lateralFriction=self.k["palm_friction"],
                         physicsClientId=client, **soft)

    # ----------------------------------------------------------------- commands
    def reset(self) -> None:
        self.mode = "tension"
        self.setpoint = 0.0
        self.tension = 0.0  # motor tendon tension (N)
        self.spool = 0.0  # motor spool travel (m), position mode
        self._excursion = 0.0

    def validate_command(self, cmd: HandCmd) -> None:
        value = cmd.setpoints.get(ACTUATOR)
        if cmd.mode in ("tension", "position") and value is None:
            raise CommandError(f"sdm hand: mode {cmd.mode!r} needs setpoint {ACTUATOR!r}")
        if cmd.mode == "tension" and value < 0:
            raise CommandError(f"sdm hand: a tendon cannot push (tension {value} N < 0)")

    def accept_command(self, cmd: HandCmd) -> None:
        if cmd.mode == "hold":
            return
        value = float(cmd.setpoints[ACTUATOR])
        if cmd.mode == "tension" and value > self.k["max_tension_n"]:
            self._warn.warning("sdm tension %.1f N above motor limit, clamped to %.1f", value,
                               self.k["max_tension_n"])
            value = self.k["max_tension_n"]
        if cmd.mode == "position" and self.mode != "position":
            self.spool = self._excursion + self.tension / self.k["series_k_n_per_m"]
        self.mode, self.setpoint = cmd.mode, value

    # ----------------------------------------------------------------- actuation
    def finger_tension(self) -> float:
        """Tension in each finger's tendon: the differential splits T equally (Fig. 1.3)."""
        return self.tension / len(self.fingers)

    def actuated_joints(self) -> list[str]:
        return list(self._joints)

    def actuate(self, dt: float, states: tuple | list) -> list[float]:
        """Differential tendon (tension or spool position mode) + joint springs, one step.

        Scalar floats on plain lists (4 joints: cheaper than numpy's per-call overhead), in
        the order of the vector form: excursion = mean(r_p q_p + r_d q_d) over the fingers,
        T clamped to [0, max_tension] (tendons only pull), tau_j = T/n r_j - k_j q_j - c_j qd_j.
        """
        k = self.k
        r, kk, c = self._r_list, self._k_list, self._c_list
        n = len(self.fingers)
        stiff = self.stiff
        total = 0.0  # = np.mean's sum: 0.0 + e_0 + e_1 ...
        for i in range(n):
            excursion = r[i] * states[i][0]
            if not stiff:
                excursion = excursion + r[n + i] * states[n + i][0]
            total += excursion
        self._excursion = total / n
        if self.mode == "tension":
            alpha = 1.0 - math.exp(-dt / k["tension_tau_s"])
            self.tension += alpha * (self.setpoint - self.tension)
        else:  # position: spool travel drives the tendon through the series spring
            step = k["spool_speed_m_s"] * dt
            move = self.setpoint - self.spool  # clamped to [-step, step]
            self.spool += step if move > step else (-step if move < -step else move)
            self.tension = k["series_k_n_per_m"] * (self.spool - self._excursion)
        # tendons only pull: = min(max(0, T), max_tension)
        tension = self.tension if self.tension > 0.0 else 0.0
        max_t = k["max_tension_n"]
        self.tension = max_t if max_t < tension else tension
        t_f = self.finger_tension()
        return [t_f * r[j] - kk[j] * st[0] - c[j] * st[1] for j, st in enumerate(states)]

    # ----------------------------------------------------------------- sensing
    def flexure_channels(self) -> tuple[str, ...]:
        return self._flex_bank.channels if self._flex_bank else ()

    def flexure_angles(self) -> np.ndarray:
        """(θx, θy, θz) of each sensed joint: the single revolute DOF is flexion (q from the
        rest pose, + closing), the lateral and twist modes are not simulated (0)."""
        q = self.joint_states(list(self._flex_bank.joints))[0]
        return np.stack([q, np.zeros_like(q), np.zeros_like(q)], axis=1)

    def sample_flexure(self, t: float) -> np.ndarray | None:
        """One sample (V) of the 4 phototransistor channels of every joint (§3.2.1)."""
        if self._flex_bank is None:
            return None
        return self._flex_bank.sample(self.flexure_angles())

    def flexure_joint_ids(self) -> list[int] | None:
        if self._flex_bank is None:
            return None
        return [self.joint_index[j] for j in self._flex_bank.joints]

    def sample_flexure_from(self, t: float, positions: list[float]) -> np.ndarray | None:
        if self._flex_bank is None:
            return None
        # = flexure_angles from these positions: (q, 0, 0) per joint (no np.stack: ~10 us)
        theta = np.zeros((len(positions), 3))
        theta[:, 0] = positions
        return self._flex_bank.sample(theta)

    def sample_servos(self, t: float) -> JointSample:
        """The tendon motor: spool travel (m) and tension (N)."""
        pos = self.spool if self.mode == "position" else self._excursion
        return JointSample(names=(ACTUATOR,), t=t, position=np.array([pos]),
                           effort=np.array([self.tension]))
