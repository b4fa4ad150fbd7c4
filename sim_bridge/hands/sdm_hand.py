"""The SDM Hand (thesis Fig. 1.3, §2.2, §2.4; Dollar & Howe): four two-link compliant fingers
driven by ONE tendon through a pulley differential.

Mechanics (every number in config/hands.yaml ``sdm``):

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

from grasp_nodes.core.errors import CommandError, ConfigError
from grasp_nodes.core.hand_port import HandCmd, HandInfo, JointSample, LinkInfo
from sim_bridge.hands.base import SimHand, merge_numeric_params
from sim_bridge.urdf_builder import Shape, joint_xml, link_xml

log = logging.getLogger(__name__)

FINGERS = ("f0", "f1", "f2", "f3")
ACTUATOR = "tendon"

DEFAULTS: dict[str, float] = {
    "grasper_width_m": 0.10,
    "finger_spacing_z_m": 0.05,
    "palm_mass_kg": 0.30,
    "proximal_length_m": 0.070,
    "distal_length_m": 0.050,
    "link_thickness_m": 0.012,
    "link_height_m": 0.020,
    "proximal_mass_kg": 0.025,
    "distal_mass_kg": 0.015,
    "proximal_rest_rad": math.radians(35.0),
    "distal_rest_rad": math.radians(34.0),
    "proximal_range_rad": 1.9,
    "distal_range_rad": 1.6,
    "proximal_backbend_rad": 1.0,
    "distal_backbend_rad": 1.0,
    "proximal_k_nm_per_rad": 0.04,
    "distal_k_nm_per_rad": 0.20,
    "proximal_damping_nms_per_rad": 0.004,
    "distal_damping_nms_per_rad": 0.0022,
    "proximal_pulley_r_m": 0.008,
    "distal_pulley_r_m": 0.005,
    "max_tension_n": 80.0,
    "tension_tau_s": 0.02,
    "series_k_n_per_m": 4000.0,
    "spool_speed_m_s": 0.05,
    "pad_friction": 1.0,
    "palm_friction": 0.5,
    "contact_stiffness_n_per_m": 20000.0,
    "contact_damping_ns_per_m": 300.0,
    "servo_rate_hz": 20.0,
}


def base_spacing(k: dict) -> float:
    """Centre-to-centre spacing of the two sides' finger bases (m), derived from the grasper
    width: §2.6 "the width of the grasper (100mm)" read as the inner aperture between the open
    fingertips (the widest object that passes them; the thesis' reactive basin on the block is
    "limited by the width of the grasper"). Each side's tip sits l1 sin(a) + l2 sin(a - b)
    further out than its base (a = proximal splay, b = distal rest, inwards)."""
    a, b = k["proximal_rest_rad"], k["distal_rest_rad"]
    reach = k["proximal_length_m"] * math.sin(a) + k["distal_length_m"] * math.sin(a - b)
    return k["grasper_width_m"] + k["link_thickness_m"] - 2.0 * reach


class SdmHand(SimHand):
    base_name = "sdm"

    def __init__(self, params=None, stiff=False, rng=None) -> None:
        super().__init__(params, stiff, rng)
        flexure_section = self.params.pop("flexure_sensor", None)  # sensors, not mechanics
        self.k = merged = merge_numeric_params(self.params, DEFAULTS, "sdm")
        merged["palm_width_m"] = base_spacing(merged)
        if merged["palm_width_m"] <= merged["link_thickness_m"]:
            raise ConfigError("sdm hand: grasper_width_m too small for the splayed fingers")
        self.servo_rate_hz = merged["servo_rate_hz"]
        self._prox = [f"{f}_proximal_joint" for f in FINGERS]
        self._dist = [f"{f}_distal_joint" for f in FINGERS]
        self._joints = self._prox + ([] if self.stiff else self._dist)
        n = len(FINGERS)
        self._k_vec = np.array([merged["proximal_k_nm_per_rad"]] * n
                               + ([] if stiff else [merged["distal_k_nm_per_rad"]] * n))
        self._c_vec = np.array([merged["proximal_damping_nms_per_rad"]] * n
                               + ([] if stiff else [merged["distal_damping_nms_per_rad"]] * n))
        self._r_vec = np.array([merged["proximal_pulley_r_m"]] * n
                               + ([] if stiff else [merged["distal_pulley_r_m"]] * n))
        self._setup_flexure_sensors(flexure_section)
        self._info = self._make_info()
        self.reset()

    # ----------------------------------------------------------------- description
    def _make_info(self) -> HandInfo:
        links = [LinkInfo("palm", "", -1, 0.0)]
        for f in FINGERS:
            links.append(LinkInfo(f"{f}_proximal", f, 0, self.k["proximal_length_m"],
                                  piezo_pad=f"{f}_proximal"))
            links.append(LinkInfo(f"{f}_distal", f, 1, self.k["distal_length_m"],
                                  piezo_pad=f"{f}_distal"))
        params = dict(self.k)
        # which fingers share a side of the palm (f0, f1 stacked at -x; f2, f3 at +x): read by
        # the §2.3 truth table (contact_truth_table.py) and the reactive skill's bound searches
        params["finger_sides"] = {f: (-1 if i < 2 else 1) for i, f in enumerate(FINGERS)}
        return HandInfo(
            name=self.name, fingers=FINGERS, links=tuple(links), actuators=(ACTUATOR,),
            actuator_mode="tension", stiff=self.stiff, params=params,
            flexure_joints=self._flex_bank.joints if self._flex_bank else (),
            flexure_sensor_type=self._flex_bank.sensor_type if self._flex_bank else "",
        )

    def _setup_flexure_sensors(self, section: object) -> None:
        """§3.2 phototransistor sensor on every compliant joint (the locked one has none)."""
        from sim_bridge.sensors.flexure_units import FlexureSensorBank, parse_flexure_sensor

        every = tuple(f"{f}_{seg}_joint" for seg in ("proximal", "distal") for f in FINGERS)
        cfg = parse_flexure_sensor(section, self.base_name, every)
        self.flexure_config = cfg
        self._flex_bank = None
        self.flexure_rate_hz = None
        if cfg is None:
            return
        seeds = {j: cfg["unit_seeds"][j] for j in self._joints}
        self.flexure_rate_hz = cfg["rate_hz"]
        self._flex_bank = FlexureSensorBank(cfg["type"], seeds, cfg["rate_hz"], self.rng)

    def info(self) -> HandInfo:
        return self._info

    def joint_names(self) -> list[str]:
        return list(self._joints)

    def urdf_fragment(self, parent: str) -> str:
        k = self.k
        w, dz = k["palm_width_m"], k["finger_spacing_z_m"] / 2
        t, h = k["link_thickness_m"], k["link_height_m"]
        l1, l2 = k["proximal_length_m"], k["distal_length_m"]
        palm = Shape("box", size=(w + 2 * t, 0.02, 2 * dz + h + 0.01), xyz=(0, -0.01, 0),
                     rgba=(0.2, 0.2, 0.2, 1.0))
        parts = [link_xml("palm", k["palm_mass_kg"], (palm,)),
                 joint_xml("palm_mount", "fixed", parent, "palm")]
        for i, f in enumerate(FINGERS):
            side = -1.0 if i < 2 else 1.0  # x side of the palm
            z = dz if i % 2 == 0 else -dz
            axis = (0.0, 0.0, side)  # closing = rotating the tip towards x = 0
            prox = Shape("box", size=(t, l1, h), xyz=(0, l1 / 2, 0), rgba=(0.85, 0.5, 0.2, 1))
            dist = Shape("box", size=(t, l2, h), xyz=(0, l2 / 2, 0), rgba=(0.9, 0.6, 0.3, 1))
            parts.append(link_xml(f"{f}_proximal", k["proximal_mass_kg"], (prox,)))
            parts.append(link_xml(f"{f}_distal", k["distal_mass_kg"], (dist,)))
            # rest: proximal splayed outwards by proximal_rest, distal bent inwards by distal_rest
            parts.append(joint_xml(
                f"{f}_proximal_joint", "revolute", "palm", f"{f}_proximal",
                xyz=(side * w / 2, 0.0, z), rpy=(0, 0, -side * k["proximal_rest_rad"]), axis=axis,
                lower=-k["proximal_backbend_rad"], upper=k["proximal_range_rad"], effort=100,
                velocity=50))
            distal_rpy = (0, 0, side * k["distal_rest_rad"])
            if self.stiff:
                parts.append(joint_xml(f"{f}_distal_joint", "fixed", f"{f}_proximal",
                                       f"{f}_distal", xyz=(0, l1, 0), rpy=distal_rpy))
            else:
                parts.append(joint_xml(
                    f"{f}_distal_joint", "revolute", f"{f}_proximal", f"{f}_distal",
                    xyz=(0, l1, 0), rpy=distal_rpy, axis=axis, lower=-k["distal_backbend_rad"],
                    upper=k["distal_range_rad"], effort=100, velocity=50))
        return "\n".join(parts)

    def bind(self, client, body_id, joint_index, link_index) -> None:
        import pybullet as p

        super().bind(client, body_id, joint_index, link_index)
        # compliant urethane surfaces (§2.2 fingerpads): a spring-damper contact, not rigid
        soft = {"contactStiffness": self.k["contact_stiffness_n_per_m"],
                "contactDamping": self.k["contact_damping_ns_per_m"]}
        for f in FINGERS:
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
            log.warning("sdm tension %.1f N above motor limit, clamped to %.1f", value,
                        self.k["max_tension_n"])
            value = self.k["max_tension_n"]
        if cmd.mode == "position" and self.mode != "position":
            self.spool = self._excursion + self.tension / self.k["series_k_n_per_m"]
        self.mode, self.setpoint = cmd.mode, value

    # ----------------------------------------------------------------- actuation
    def finger_tension(self) -> float:
        """Tension in each finger's tendon: the differential splits T equally (Fig. 1.3)."""
        return self.tension / len(FINGERS)

    def apply_actuation(self, dt: float) -> None:
        q, qd = self.joint_states(self._joints)
        n = len(FINGERS)
        excursion = self._r_vec[:n] * q[:n]
        if not self.stiff:
            excursion = excursion + self._r_vec[n:] * q[n:]
        self._excursion = float(np.mean(excursion))
        if self.mode == "tension":
            alpha = 1.0 - math.exp(-dt / self.k["tension_tau_s"])
            self.tension += alpha * (self.setpoint - self.tension)
        else:  # position: spool travel drives the tendon through the series spring
            step = self.k["spool_speed_m_s"] * dt
            self.spool += float(np.clip(self.setpoint - self.spool, -step, step))
            self.tension = self.k["series_k_n_per_m"] * (self.spool - self._excursion)
        self.tension = min(max(0.0, self.tension), self.k["max_tension_n"])  # tendons only pull
        t_f = self.finger_tension()
        torques = t_f * self._r_vec - self._k_vec * q - self._c_vec * qd
        self.apply_torques(self._joints, torques)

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

    def sample_servos(self, t: float) -> JointSample:
        """The tendon motor: spool travel (m) and tension (N)."""
        pos = self.spool if self.mode == "position" else self._excursion
        return JointSample(names=(ACTUATOR,), t=t, position=np.array([pos]),
                           effort=np.array([self.tension]))
