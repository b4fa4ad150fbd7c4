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
local -x (the palm centre), the flexion axes are local +z. All parameters: config/hand_ihy.yaml.

Mounting (``mounting`` in config/hand_ihy.yaml): ``overhead`` (default; §5.4.1 Fig. 5.6b and
§6.3 grasp from above, palm down) turns the palm frame by -pi/2 about the flange x axis, so the
palm normal is world -z and the fingers point down at the table; at yaw = 0 f0/f1 sit at world
+x (f0 at +y, f1 at -y), the thumb at -x, and the fingers close along world x. The arm pose is
then the palm-centre position with z = palm surface height above the table, and the arm yaw
turns the hand about the vertical. ``side`` keeps the palm frame = flange frame (palm normal
horizontal along +y, fingers closing in the horizontal plane), as the SDM hand of §2.4.
Default arm: ``baxter`` (§5.4.1); ``arm_start`` per mounting.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from grasp_nodes.core.errors import CommandError, ConfigError
from grasp_nodes.core.hand_port import HandCmd, HandInfo, JointSample, LinkInfo
from sim_bridge.hands.base import CONFIG_DIR, SimHand, parse_start_pose, quantize
from sim_bridge.sensors.flexure_units import FlexureSensorBank, parse_flexure_sensor
from sim_bridge.urdf_builder import Shape, joint_xml, link_xml

FINGERS = ("f0", "f1", "f2")
THUMB = "f2"
PRESHAPE_FINGERS = ("f0", "f1")  # the two fingers the fourth motor rotates (§6.3)
PRESHAPE_SIGN = {"f0": -1.0, "f1": 1.0}  # f0 (at +z) and f1 (at -z) turn towards each other


def default_params_path() -> Path:
    return CONFIG_DIR / "hand_ihy.yaml"


def _merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def load_ihy_params(path: Path | None = None, overrides: dict | None = None) -> dict:
    """config/hand_ihy.yaml (geometry, springs, tendon, servo, ...) merged with overrides."""
    path = path or default_params_path()
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"i-HY hand parameters {path}: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections")
    params = _merge(data, overrides or {})
    params.setdefault("mounting", "overhead")
    params.setdefault("arm", "baxter")
    _validate_params(params)
    return params


_REQUIRED = {
    "geometry": (
        "palm_width", "palm_height", "palm_thickness", "palm_mass", "finger_x", "finger_z",
        "finger_width", "finger_thickness", "proximal_length", "distal_length",
        "flexure_length", "flexure_thickness", "proximal_mass", "distal_mass", "knuckle_mass",
        "open_splay", "proximal_max", "distal_min", "distal_max", "twist_limit",
    ),
    "springs": (
        "k_prox", "preload_prox", "c_prox", "k_dist", "preload_dist", "c_dist", "k_twist",
        "c_twist",
    ),
    "tendon": ("r_prox", "r_dist", "k_tendon", "c_tendon"),
    "servo": (
        "r_spool", "stall_torque", "no_load_speed", "torque_limit", "kp", "kd", "rotor_inertia",
        "resolution_deg", "rate_hz", "travel_min", "travel_max",
    ),
    "preshape": ("torque_limit", "max_speed", "min", "max"),
    "sensors": (
        "encoder_bits", "encoder_rate_hz", "taxels_proximal", "taxels_distal", "taxels_palm",
    ),
    "contact": ("finger_mu", "palm_mu"),
}
_MAY_BE_ZERO = {"preload_prox", "preload_dist", "c_prox", "c_dist", "c_twist", "c_tendon", "kd",
                "travel_min", "min", "open_splay", "distal_min"}
_MAY_BE_NEGATIVE = {"distal_min"}


MOUNTINGS = ("overhead", "side")


def _validate_mounting(params: dict) -> None:
    mounting = params.get("mounting")
    if mounting not in MOUNTINGS:
        raise ConfigError(f"i-HY hand: mounting must be one of {MOUNTINGS}, got {mounting!r}")
    if not isinstance(params.get("arm"), str) or not params["arm"]:
        raise ConfigError(f"i-HY hand: arm must be an arm profile name, got {params.get('arm')!r}")
    start = params.get("arm_start")
    if start is not None and not isinstance(start, (dict, list, tuple)):
        raise ConfigError(f"i-HY hand: arm_start must be a pose or a mapping, got {start!r}")


def _validate_params(params: dict) -> None:
    _validate_mounting(params)
    for section, keys in _REQUIRED.items():
        sec = params.get(section)
        if not isinstance(sec, dict):
            raise ConfigError(f"i-HY hand: section {section!r} missing or not a mapping")
        for key in keys:
            value = sec.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"i-HY hand: {section}.{key} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ConfigError(f"i-HY hand: {section}.{key} must be finite")
            if value < 0 and key not in _MAY_BE_NEGATIVE:
                raise ConfigError(f"i-HY hand: {section}.{key} must be >= 0, got {value}")
            if value == 0 and key not in _MAY_BE_ZERO:
                raise ConfigError(f"i-HY hand: {section}.{key} must be > 0")
    g, s = params["geometry"], params["servo"]
    if g["flexure_length"] >= g["distal_length"]:
        raise ConfigError("i-HY hand: flexure_length must be shorter than distal_length")
    if s["travel_max"] <= s["travel_min"]:
        raise ConfigError("i-HY hand: servo.travel_max must exceed servo.travel_min")
    if params["preshape"]["max"] <= params["preshape"]["min"]:
        raise ConfigError("i-HY hand: preshape.max must exceed preshape.min")


def taxel_positions(n: int, start: float, length: float) -> tuple[float, ...]:
    """Centres of ``n`` equally spaced taxels covering [start, start + length] along a link."""
    return tuple(start + (k + 0.5) * length / n for k in range(n))


class RX28Servo:
    """Torque-limited PD position servo with a tendon spool (Dynamixel RX-28, §5.4.1, §6.3).

    The PD output is a motor drive (PWM duty) capped at ``torque_limit / stall_torque``; the DC
    motor then gives ``tau = stall * u - (stall / no_load_speed) * w`` (back-EMF), so the motor
    is damped by its own back-EMF and cannot exceed its no-load speed. The state is the spool
    angle (rad) at the gearbox output with the reflected rotor inertia; integrated
    semi-implicitly with the physics step.
    """

    def __init__(self, servo: dict) -> None:
        self.r = float(servo["r_spool"])
        self.kp, self.kd = float(servo["kp"]), float(servo["kd"])
        self.limit = float(servo["torque_limit"])
        self.stall = float(servo["stall_torque"])
        self.back_emf = self.stall / float(servo["no_load_speed"])
        self.inertia = float(servo["rotor_inertia"])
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
        drive = self.kp * (self.target - self.angle) - self.kd * self.speed
        drive = min(max(drive, -self.limit), self.limit)
        self.load = tension * self.r
        # back-EMF damping is implicit (stable for any step), the rest explicit
        free = self.speed + dt * (drive - self.load) / self.inertia
        self.speed = free / (1.0 + dt * self.back_emf / self.inertia)
        self.angle += dt * self.speed


class IhyHand(SimHand):
    """Simulated i-HY variant (§6.3): 3 tendon fingers with flexures, RX-28 servos, preshape."""

    base_name = "ihy"
    servo_rate_hz = 20.0
    flexure_rate_hz = None
    default_arm = "baxter"  # §5.4.1 (config/hand_ihy.yaml `arm` sets it per instance)
    self_collision = True  # pinch: f0 and f1 meet in the centre (§6.3.2), they must not merge

    def __init__(
        self,
        params: dict | None = None,
        stiff: bool = False,
        rng: np.random.Generator | None = None,
    ) -> None:
        super().__init__(params={}, stiff=stiff, rng=rng)
        self.params = load_ihy_params(overrides=params or {})
        self.default_arm = self.params["arm"]
        start = self.params.get("arm_start")
        if isinstance(start, dict):
            start = start.get(self.params["mounting"])
        self._arm_start = parse_start_pose(start, self.base_name)
        g, sv = self.params["geometry"], self.params["servo"]
        self.servo_rate_hz = float(sv["rate_hz"])
        self._servos = {f: RX28Servo(sv) for f in FINGERS}
        self._preshape_target = 0.0
        self._preshape_cmd = 0.0
        self._tension = dict.fromkeys(FINGERS, 0.0)
        self._l_tip = g["distal_length"] - g["flexure_length"]
        # joint name lists in a fixed order for one getJointStates call per step
        self._prox = [f"{f}_proximal" for f in FINGERS]
        self._flex = [] if self.stiff else [f"{f}_distal_flex" for f in FINGERS]
        self._twist = [] if self.stiff else [f"{f}_distal_twist" for f in FINGERS]
        self._setup_flexure_sensors()
        self._info = self._build_info()
        self._preshape_joints = [f"{f}_preshape" for f in PRESHAPE_FINGERS]
        self._spring_joints = self._prox + self._flex + self._twist

    # ----------------------------------------------------------------- description
    def actuator_names(self) -> tuple[str, ...]:
        return tuple(f"{f}_tendon" for f in FINGERS)

    def spherical_preshape(self) -> float:
        """Preshape angle at which f0/f1 close towards the centroid of the three finger bases."""
        g = self.params["geometry"]
        x_c = g["finger_x"] / 3.0  # two bases at +x, one at -x
        return math.atan2(g["finger_z"], g["finger_x"] - x_c)

    def preshapes(self) -> dict[str, float]:
        """Named preshapes (rad of the fourth motor), §6.3."""
        return {
            "power": 0.0,
            "spherical": self.spherical_preshape(),
            "pinch": float(self.params["preshape"]["max"]),
        }

    def _build_info(self) -> HandInfo:
        g, sp, td = self.params["geometry"], self.params["springs"], self.params["tendon"]
        sn, sv = self.params["sensors"], self.params["servo"]
        half_flex = g["flexure_length"] / 2.0
        links: list[LinkInfo] = []
        for f in FINGERS:
            n_p, n_d = int(sn["taxels_proximal"]), int(sn["taxels_distal"])
            links.append(LinkInfo(
                name=f"{f}_proximal", finger=f, index=0, length_m=g["proximal_length"] + half_flex,
                taxels=tuple(f"{f}_proximal_{k}" for k in range(n_p)),
                taxel_positions_m=taxel_positions(n_p, 0.0, g["proximal_length"]),
            ))
            links.append(LinkInfo(
                name=f"{f}_distal", finger=f, index=1, length_m=half_flex + self._l_tip,
                taxels=tuple(f"{f}_distal_{k}" for k in range(n_d)),
                taxel_positions_m=taxel_positions(n_d, half_flex, self._l_tip),
            ))
        n_palm = int(sn["taxels_palm"])
        links.append(LinkInfo(
            name="palm", finger="", index=-1, length_m=g["palm_width"],
            taxels=tuple(f"palm_{k}" for k in range(n_palm)),
            taxel_positions_m=taxel_positions(n_palm, 0.0, g["palm_width"]),
        ))
        params: dict[str, Any] = {
            # the numbers the contact detector needs for the distal deflection (§6.3):
            # q_d = (s - r_prox * q_p - T / k_tendon) / r_dist, with T from the servo load
            # key names as grasp_nodes.core.deflection_contact.IhyFingerModel reads them
            "r_prox_m": td["r_prox"], "r_dist_m": td["r_dist"],
            "k_prox_nm_per_rad": sp["k_prox"], "k_dist_nm_per_rad": sp["k_dist"],
            # a preload against the open stop = a spring whose rest angle lies beyond the stop
            "prox_rest_rad": -sp["preload_prox"] / sp["k_prox"],
            "dist_rest_rad": -sp["preload_dist"] / sp["k_dist"],
            "preload_prox_nm": sp["preload_prox"], "preload_dist_nm": sp["preload_dist"],
            "k_tendon_n_per_m": td["k_tendon"], "r_spool_m": sv["r_spool"],
            # the tendon is just taut at zero spool travel with the finger on its open stop
            # (e = s - r_prox q_p - r_dist q_d above): its zero is q_p = 0, not the spring rest
            "tendon_zero_prox_rad": 0.0, "prox_open_rad": 0.0,
            "prox_length_m": g["proximal_length"] + half_flex,  # pin joint to flexure axis
            "finger_actuator": {f: f"{f}_tendon" for f in FINGERS},
            "finger_encoder": {f: f"{f}_proximal" for f in FINGERS},
            "servo_resolution_rad": math.radians(sv["resolution_deg"]),
            "servo_rate_hz": sv["rate_hz"], "servo_position_unit": "m",
            "servo_effort_unit": "N*m (servo load)",
            "encoder_bits": int(sn["encoder_bits"]), "encoder_rate_hz": sn["encoder_rate_hz"],
            "travel_min": sv["travel_min"], "travel_max": sv["travel_max"],
            "proximal_max": g["proximal_max"], "distal_max": g["distal_max"],
            "preshapes": self.preshapes(),
            "finger_frame": "+y along the open finger, closes towards -x, flexion axis +z",
            "mounting": self.params["mounting"],
            "palm_normal": self.palm_normal(),
            "palm_rpy_in_flange": self.palm_rpy_in_flange(),
            "open_finger_reach_m": self.open_finger_reach(),
            # the free finger's shape (grasp_nodes.core.skills.ihy_common.free_fingertip):
            # pin joints at palm x = +-finger_base_x_m on the palm surface, the straight finger
            # tilted outward by open_splay_rad at the open stop
            "finger_base_x_m": g["finger_x"], "open_splay_rad": g["open_splay"],
            "finger_length_m": g["proximal_length"] + g["distal_length"],
            "finger_thickness_m": g["finger_thickness"], "distal_length_m": g["distal_length"],
        }
        return HandInfo(
            name=self.name, fingers=FINGERS, links=tuple(links), actuators=self.actuator_names(),
            actuator_mode="position", encoder_joints=tuple(f"{f}_proximal" for f in FINGERS),
            flexure_joints=self._flex_bank.joints if self._flex_bank else (),
            flexure_sensor_type=self._flex_bank.sensor_type if self._flex_bank else "",
            stiff=self.stiff, params=params,
        )

    def info(self) -> HandInfo:
        return self._info

    def _setup_flexure_sensors(self) -> None:
        """§3.3 / Fig. 3.13: an optical-fibre sensor in every distal flexure (none when stiff)."""
        joints = tuple(self._flex)
        cfg = parse_flexure_sensor(self.params["sensors"].get("flexure"), self.base_name,
                                   tuple(f"{f}_distal_flex" for f in FINGERS))
        self.flexure_config = cfg
        self._flex_bank: FlexureSensorBank | None = None
        if cfg is None or not joints:
            self.flexure_rate_hz = None
            return
        self.flexure_rate_hz = cfg["rate_hz"]
        self._flex_bank = FlexureSensorBank(cfg["type"], cfg["unit_seeds"], cfg["rate_hz"],
                                            self.rng)

    def palm_normal(self) -> str:
        """"down" for the overhead mounting (§5.4.1, §6.3), "horizontal" for the side one."""
        return "down" if self.params["mounting"] == "overhead" else "horizontal"

    def open_finger_reach(self) -> float:
        """How far the open fingertips reach along the palm normal (m): with the overhead
        mounting, the palm height above the table at which the open fingers touch it."""
        g = self.params["geometry"]
        return (g["proximal_length"] + g["distal_length"]) * math.cos(g["open_splay"])

    def joint_names(self) -> list[str]:
        return self._preshape_joints + self._spring_joints

    def link_axis(self, link_name: str) -> np.ndarray:
        if link_name == "palm":
            return np.array([1.0, 0.0, 0.0])  # palm taxels run across the palm from its -x edge
        return np.array([0.0, 1.0, 0.0])

    # ----------------------------------------------------------------- geometry (URDF)
    def urdf_fragment(self, parent: str) -> str:
        g = self.params["geometry"]
        w, h, t = g["palm_width"], g["palm_height"], g["palm_thickness"]
        parts = [
            # palm link frame at the palm's -x edge so palm taxel positions run 0..palm_width;
            # turned so the palm normal points down for the overhead mounting (hands/base.py)
            joint_xml("palm_mount", "fixed", parent, "palm", xyz=(-w / 2, 0.0, 0.0),
                      rpy=self.palm_rpy_in_flange()),
            link_xml("palm", g["palm_mass"],
                     [Shape("box", size=(w, t, h), xyz=(w / 2, -t / 2, 0.0),
                            rgba=(0.3, 0.3, 0.35, 1.0))]),
        ]
        for f in FINGERS:
            parts.extend(self._finger_urdf(f))
        return "".join(parts)

    def bind(
        self, client: int, body_id: int, joint_index: dict[str, int], link_index: dict[str, int]
    ) -> None:
        """Base binding, then the rubber friction of the palm and finger surfaces (§5.3)."""
        import pybullet as p

        super().bind(client, body_id, joint_index, link_index)
        mu = self.params["contact"]
        for lk in self.info().links:
            value = mu["palm_mu"] if lk.name == "palm" else mu["finger_mu"]
            p.changeDynamics(body_id, link_index[lk.name], lateralFriction=float(value),
                             physicsClientId=client)

    def _finger_urdf(self, f: str) -> list[str]:
        g = self.params["geometry"]
        w = g["palm_width"]
        x = g["finger_x"] if f != THUMB else -g["finger_x"]
        z = {"f0": g["finger_z"], "f1": -g["finger_z"], THUMB: 0.0}[f]
        base = (x + w / 2, 0.0, z)  # in the palm link frame (origin at the palm's -x edge)
        # thumb frame turned by pi about the palm normal so that it, too, closes towards -x
        rpy = (0.0, math.pi, 0.0) if f == THUMB else (0.0, 0.0, 0.0)
        fw, ft = g["finger_width"], g["finger_thickness"]
        lp, lf, ftk = g["proximal_length"], g["flexure_length"], g["flexure_thickness"]
        grey, pad = (0.75, 0.75, 0.7, 1.0), (0.2, 0.2, 0.2, 1.0)
        knuckle = Shape("box", size=(0.012, 0.006, fw), xyz=(0.0, -0.003, 0.0), rgba=grey)
        parts = []
        if f in PRESHAPE_FINGERS:
            pmin, pmax = self.params["preshape"]["min"], self.params["preshape"]["max"]
            lo, hi = sorted((PRESHAPE_SIGN[f] * pmin, PRESHAPE_SIGN[f] * pmax))
            parts.append(joint_xml(f"{f}_preshape", "revolute", "palm", f"{f}_knuckle", xyz=base,
                                   rpy=rpy, axis=(0.0, 1.0, 0.0), lower=lo, upper=hi))
        else:
            parts.append(joint_xml(f"{f}_mount", "fixed", "palm", f"{f}_knuckle", xyz=base,
                                   rpy=rpy))
        parts.append(link_xml(f"{f}_knuckle", g["knuckle_mass"], [knuckle], collide=False))
        # proximal pin joint; the open stop (q = 0) tilts the finger outward by open_splay
        parts.append(joint_xml(f"{f}_proximal", "revolute", f"{f}_knuckle", f"{f}_proximal",
                               xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, -g["open_splay"]),
                               axis=(0.0, 0.0, 1.0), lower=0.0, upper=g["proximal_max"]))
        parts.append(link_xml(f"{f}_proximal", g["proximal_mass"], [
            Shape("box", size=(ft, lp, fw), xyz=(0.0, lp / 2, 0.0), rgba=grey),
            Shape("box", size=(ftk, lf / 2, fw * 0.9), xyz=(0.0, lp + lf / 4, 0.0), rgba=pad),
        ]))
        flex_origin = (0.0, lp + lf / 2, 0.0)
        distal_shapes = [
            Shape("box", size=(ftk, lf / 2, fw * 0.9), xyz=(0.0, lf / 4, 0.0), rgba=pad),
            Shape("box", size=(ft, self._l_tip, fw), xyz=(0.0, lf / 2 + self._l_tip / 2, 0.0),
                  rgba=grey),
        ]
        if self.stiff:
            # rigid block across the distal joint (§5.4.2, Fig. 5.7): one fixed joint
            parts.append(joint_xml(f"{f}_distal_flex", "fixed", f"{f}_proximal", f"{f}_distal",
                                   xyz=flex_origin))
        else:
            # flexure = flexion joint -> tiny carrier -> twist joint (its softest modes, §3.3)
            tiny = Shape("box", size=(0.004, 0.004, 0.004))
            parts.append(joint_xml(f"{f}_distal_flex", "revolute", f"{f}_proximal",
                                   f"{f}_flex_mid", xyz=flex_origin, axis=(0.0, 0.0, 1.0),
                                   lower=g["distal_min"], upper=g["distal_max"]))
            parts.append(link_xml(f"{f}_flex_mid", 0.002, [tiny], collide=False))
            parts.append(joint_xml(f"{f}_distal_twist", "revolute", f"{f}_flex_mid",
                                   f"{f}_distal", axis=(0.0, 1.0, 0.0), lower=-g["twist_limit"],
                                   upper=g["twist_limit"]))
        # the inertia of the distal link is that of its fingertip block
        tip = distal_shapes[1]
        parts.append(link_xml(f"{f}_distal", g["distal_mass"], distal_shapes,
                              inertia=tip.inertia(g["distal_mass"]), com=tip.xyz))
        return parts

    # ----------------------------------------------------------------- commands
    def reset(self) -> None:
        for servo in self._servos.values():
            servo.reset(0.0)
        self._preshape_target = 0.0
        self._preshape_cmd = 0.0
        self._tension = dict.fromkeys(FINGERS, 0.0)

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
        return self._tension[finger]

    def servo_travel(self, finger: str) -> float:
        """True spool travel (m) of a finger's servo."""
        return self._servos[finger].travel

    def preshape_angle(self) -> float:
        """The fourth motor's current (rate-limited) position command, rad."""
        return self._preshape_cmd

    def apply_actuation(self, dt: float) -> None:
        import pybullet as p

        sp, td = self.params["springs"], self.params["tendon"]
        q, qd = self.joint_states(self._spring_joints)
        n = len(FINGERS)
        qp, qpd = q[:n], qd[:n]
        if self.stiff:
            qf = qfd = np.zeros(n)
        else:
            qf, qfd = q[n:2 * n], qd[n:2 * n]
            qt, qtd = q[2 * n:], qd[2 * n:]
        r_p, r_d, k_t, c_t = td["r_prox"], td["r_dist"], td["k_tendon"], td["c_tendon"]
        tension = np.zeros(n)
        for i, f in enumerate(FINGERS):
            servo = self._servos[f]
            stretch = servo.travel - r_p * qp[i] - r_d * qf[i]
            rate = servo.travel_rate - r_p * qpd[i] - r_d * qfd[i]
            # a slack tendon transmits nothing; a taut one never pushes (T >= 0)
            tension[i] = max(0.0, k_t * stretch + c_t * rate) if stretch > 0.0 else 0.0
            self._tension[f] = float(tension[i])
            servo.step(dt, float(tension[i]))
        tau_p = r_p * tension - (sp["k_prox"] * qp + sp["preload_prox"]) - sp["c_prox"] * qpd
        torques = [tau_p]
        if not self.stiff:
            torques.append(r_d * tension - (sp["k_dist"] * qf + sp["preload_dist"])
                           - sp["c_dist"] * qfd)
            torques.append(-sp["k_twist"] * qt - sp["c_twist"] * qtd)
        self.apply_torques(self._spring_joints, np.concatenate(torques))
        # fourth motor: rate-limited position servo, torque-limited (pybullet motor constraint)
        ps = self.params["preshape"]
        step = ps["max_speed"] * dt
        self._preshape_cmd += float(np.clip(self._preshape_target - self._preshape_cmd,
                                            -step, step))
        for f in PRESHAPE_FINGERS:
            p.setJointMotorControl2(
                self.body, self.joint_index[f"{f}_preshape"], p.POSITION_CONTROL,
                targetPosition=PRESHAPE_SIGN[f] * self._preshape_cmd, force=ps["torque_limit"],
                maxVelocity=ps["max_speed"], physicsClientId=self.client,
            )

    # ----------------------------------------------------------------- sensing
    def sample_servos(self, t: float) -> JointSample | None:
        """Servo encoders (0.3 deg, §6.3) as spool travel (m) and servo load (N*m) at 20 Hz."""
        sv = self.params["servo"]
        res = math.radians(sv["resolution_deg"])
        angles = np.array([self._servos[f].angle for f in FINGERS])
        load = np.array([self._servos[f].load for f in FINGERS])
        return JointSample(
            names=self.actuator_names(),
            t=float(t),
            position=quantize(angles, res) * sv["r_spool"],
            effort=quantize(load, sv["stall_torque"] / 1023.0),  # RX-28 load register: 10 bit
        )

    def flexure_channels(self) -> tuple[str, ...]:
        return self._flex_bank.channels if self._flex_bank else ()

    def flexure_angles(self) -> np.ndarray:
        """True (θx flexion, θy lateral, θz twist) of each sensed flexure, (3, 3) rad.

        The flexure's joint frame (flexure_kinematics: z along the joint, x flexion) is the
        finger frame with finger z (flexion axis) -> x, finger y (along the finger) -> z; the
        simulated flexure has no lateral DOF (the stiff axis, §3.3.1), so θy = 0.
        """
        q = self.joint_states(self._flex + self._twist)[0]
        n = len(self._flex)
        return np.stack([q[:n], np.zeros(n), q[n:]], axis=1)

    def sample_flexure(self, t: float) -> np.ndarray | None:
        """One sample (V) of the 8 fibre channels of every distal flexure (§3.3.2, eq. 3.3)."""
        if self._flex_bank is None:
            return None
        return self._flex_bank.sample(self.flexure_angles())

    def distal_deflection_estimate(self, spool_travel: np.ndarray, proximal: np.ndarray,
                                   load: np.ndarray | None = None) -> np.ndarray:
        """Distal angle from spool travel and proximal encoder (§6.3), tendon stretch removed."""
        td, sv = self.params["tendon"], self.params["servo"]
        stretch = 0.0 if load is None else np.asarray(load) / sv["r_spool"] / td["k_tendon"]
        return (np.asarray(spool_travel) - td["r_prox"] * np.asarray(proximal) - stretch) / td[
            "r_dist"
        ]
