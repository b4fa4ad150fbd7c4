"""Hand descriptions as data: ``config/hands/<hand>.yaml`` -> `HandInfo`, with no simulator.

One file per hand holds everything a consumer of the hand needs to know about it: its finger,
actuator and joint names, the numbers of its mechanics and sensors, where it is mounted. The
file names a ``model``: the rules (here, in core) that turn those names and numbers into links,
pads, taxels and derived geometry. Three models exist: ``sdm`` (tendon differential, a piezo
pad on every link, §2.2/§2.4), ``ihy`` (servo-driven tendon fingers with taxels, §6.3) and
``test_finger`` (the passive two-link finger of §4.3.4). A second hand of an existing model is
a new file only.

Both sides read the same description: the contact detector, mapper and skill executor get
their `HandInfo` from `hand_info(name)` without importing the simulator (which imports
pybullet), and `sim_bridge.hands` builds its bodies from `HandDescription.data` /
`HandDescription.mechanics` - no number of a hand is written down twice.

A malformed file (missing key, non-number, NaN, a negative length, an unknown key - a typo must
not silently fall back to something) raises ConfigError naming the file and the key; an
unknown hand name raises SpecError.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import yaml

from grasp_nodes.core.config_files import config_dir
from grasp_nodes.core.errors import ConfigError, SpecError
from grasp_nodes.core.hand_port import HandInfo, LinkInfo
from grasp_nodes.core.yaml_load import safe_load


def hands_dir() -> Path:
    """config/hands of the source tree, else of an installed package (core/config_files)."""
    return config_dir("hands")


HANDS_DIR = hands_dir()
STIFF_SUFFIX = "_stiff"
NOTE_KEYS = ("source", "sources", "notes")  # prose in a description, not parameters
COMMON_KEYS = ("model", "fingers", "arm", "arm_start", *NOTE_KEYS)
FLEXURE_TYPES = ("fibre", "phototransistor")
MOUNTINGS = ("overhead", "side")


# ------------------------------------------------------------------------------ names, files
def split_hand_name(name: str) -> tuple[str, bool]:
    """'sdm_stiff' -> ('sdm', True); 'ihy' -> ('ihy', False)."""
    if not isinstance(name, str) or not name:
        raise SpecError(f"hand name must be a non-empty string, got {name!r}")
    if name.endswith(STIFF_SUFFIX):
        return name[: -len(STIFF_SUFFIX)], True
    return name, False


def known_hands(directory: Path | None = None) -> tuple[str, ...]:
    """Base names of the described hands (the files in config/hands/)."""
    return tuple(sorted(p.stem for p in (directory or HANDS_DIR).glob("*.yaml")))


def deep_merge(base: Mapping, override: Mapping) -> dict:
    """``base`` with ``override`` merged in, mappings key by key (inputs unchanged)."""
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def read_description_file(path: Path) -> dict:
    """The mapping in a description file; ConfigError if it is missing or not YAML."""
    try:
        data = safe_load(Path(path).read_text())  # libyaml: ~100x the pure-Python parse
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"hand description {path}: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"hand description {path}: expected a mapping, got {type(data).__name__}")
    return data


# ------------------------------------------------------------------------------ field checks
def _where(path: Path, key: str) -> str:
    return f"hand description {path}: {key}"


def number(value: Any, where: str, *, positive: bool = True, may_be_zero: bool = False,
           may_be_negative: bool = False) -> float:
    """A finite float (bools refused); ConfigError naming ``where`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{where} must be finite, got {value}")
    if positive and not may_be_negative and value < 0:
        raise ConfigError(f"{where} must be >= 0, got {value}")
    if positive and not may_be_zero and value == 0:
        raise ConfigError(f"{where} must be > 0")
    return value


def _names(value: Any, where: str, *, min_len: int = 1) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or len(value) < min_len:
        raise ConfigError(f"{where} must be a list of at least {min_len} name(s), got {value!r}")
    names = tuple(value)
    if not all(isinstance(n, str) and n for n in names) or len(set(names)) != len(names):
        raise ConfigError(f"{where} must be distinct non-empty names, got {value!r}")
    return names


def _mapping(data: Mapping, key: str, path: Path) -> dict:
    value = data.get(key)
    if not isinstance(value, dict):
        raise ConfigError(f"{_where(path, key)} missing or not a mapping")
    return value


def _no_unknown_keys(data: Mapping, allowed: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(data) - set(allowed) - set(NOTE_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; known: {sorted(allowed)}")


def parse_start_pose(value: Any, hand: str) -> tuple[float, float, float, float] | None:
    """A configured start pose [x, y, z, yaw] (None if not configured); ConfigError if bad."""
    if value is None:
        return None
    try:
        pose = tuple(float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"hand {hand}: arm_start must be [x, y, z, yaw], got {value!r}") from exc
    if len(pose) != 4 or not all(math.isfinite(v) for v in pose):
        raise ConfigError(f"hand {hand}: arm_start must be 4 finite numbers, got {value!r}")
    return pose


def parse_flexure_sensor(section: object, hand: str, joints: tuple[str, ...]) -> dict | None:
    """Validated flexure-sensor config {type, rate_hz, unit_seeds} of a hand (None: no sensor).

    ``unit_seeds`` maps each sensed joint to the seed of its unit: the manufacturing variation
    of a physical unit is fixed (its calibration is stored per unit), only the noise differs.
    """
    if section is None:
        return None
    if not isinstance(section, dict):
        raise ConfigError(f"hand {hand}: flexure sensor section must be a mapping")
    kind = section.get("type")
    if kind not in FLEXURE_TYPES:
        raise ConfigError(f"hand {hand}: flexure sensor type must be fibre|phototransistor, "
                          f"got {kind!r}")
    rate = section.get("rate_hz")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (
            math.isfinite(rate) and rate > 0):
        raise ConfigError(f"hand {hand}: flexure rate_hz must be > 0, got {rate!r}")
    seeds = section.get("unit_seeds")
    if not isinstance(seeds, dict) or set(seeds) != set(joints):
        raise ConfigError(f"hand {hand}: flexure unit_seeds must map exactly {list(joints)}, "
                          f"got {seeds!r}")
    for joint, seed in seeds.items():
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"hand {hand}: unit seed of {joint} must be an int >= 0")
    return {"type": kind, "rate_hz": float(rate), "unit_seeds": {j: seeds[j] for j in joints}}


def taxel_positions(n: int, start: float, length: float) -> tuple[float, ...]:
    """Centres of ``n`` equally spaced taxels covering [start, start + length] along a link."""
    return tuple(start + (k + 0.5) * length / n for k in range(n))


# ------------------------------------------------------------------------------ the description
@dataclass(frozen=True)
class HandDescription:
    """One hand's validated description (file content with any overrides merged in).

    ``data`` is the merged file content (the simulation reads its mechanics from it);
    ``mechanics`` the hand's numbers as floats with the derived ones added (models with a flat
    ``mechanics`` section: sdm, test_finger; the ihy model keeps its numbers in sections).
    """

    name: str  # base name, no "_stiff"
    model: str
    path: Path
    data: dict
    fingers: tuple[str, ...]
    mechanics: dict
    flexure: dict | None  # parse_flexure_sensor result over every joint that may carry one

    def info(self, stiff: bool = False) -> HandInfo:
        """The `HandInfo` of this hand (``stiff``: the ``_stiff`` variant, same geometry)."""
        return MODELS[self.model].info(self, bool(stiff))

    @property
    def default_arm(self) -> str | None:
        """Arm profile (config/sim.yaml ``arms``) the hand is mounted on unless a scene says."""
        return self.data.get("arm")

    def arm_start(self) -> tuple[float, float, float, float] | None:
        """Palm pose [x, y, z, yaw] at load (per mounting if the file gives a mapping)."""
        start = self.data.get("arm_start")
        if isinstance(start, dict):
            start = start.get(self.data.get("mounting"))
        return parse_start_pose(start, self.name)

    def flexure_joints(self, stiff: bool) -> tuple[str, ...]:
        """Joints with a flexure sensor in this variant (a locked joint has none)."""
        if self.flexure is None:
            return ()
        locked = set(MODELS[self.model].locked_joints(self)) if stiff else set()
        return tuple(j for j in self.flexure["unit_seeds"] if j not in locked)


def load_hand_description(name: str, overrides: Mapping | None = None,
                          path: Path | None = None) -> HandDescription:
    """The description of hand ``name`` (a base name; "_stiff" is accepted and ignored).

    ``overrides`` is merged into the file's content key by key before validation (e.g.
    ``{"mounting": "side"}``, ``{"arm": "ideal"}``). SpecError for a hand without a file,
    ConfigError for a malformed file or override.
    """
    base, _ = split_hand_name(name)
    if path is None:
        if not HANDS_DIR.is_dir():
            raise ConfigError(f"no hand descriptions: {HANDS_DIR} is missing")
        path = HANDS_DIR / f"{base}.yaml"
        if not path.exists():
            raise SpecError(f"unknown hand {name!r}; known: {list(known_hands())} (+ '_stiff')")
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ConfigError(f"hand {base}: overrides must be a mapping, got {overrides!r}")
    data = deep_merge(read_description_file(path), overrides or {})
    model_name = data.get("model")
    model = MODELS.get(model_name)
    if model is None:
        raise ConfigError(f"{_where(path, 'model')} must be one of {sorted(MODELS)}, "
                          f"got {model_name!r}")
    _no_unknown_keys(data, (*COMMON_KEYS, *model.keys), f"hand description {path}")
    arm = data.get("arm")
    if arm is not None and (not isinstance(arm, str) or not arm):
        raise ConfigError(f"hand {base}: arm must be a profile name, got {arm!r}")
    fingers = _names(data.get("fingers"), _where(path, "fingers"))
    mechanics, flexure = model.validate(base, path, data, fingers)
    description = HandDescription(name=base, model=model_name, path=Path(path), data=data,
                                  fingers=fingers, mechanics=mechanics, flexure=flexure)
    description.arm_start()  # checked now, not when a scene loads
    return description


def hand_info(name: str, overrides: Mapping | None = None) -> HandInfo:
    """`HandInfo` of a described hand by name ("sdm", "ihy_stiff", ...), no simulator needed."""
    base, stiff = split_hand_name(name)
    return load_hand_description(base, overrides).info(stiff)


# ------------------------------------------------------------------------------ models
class _Model:
    """The rules of one hand model: which keys it needs and how they become a HandInfo."""

    keys: tuple[str, ...] = ()

    def validate(self, hand: str, path: Path, data: dict,
                 fingers: tuple[str, ...]) -> tuple[dict, dict | None]:
        raise NotImplementedError

    def info(self, d: HandDescription, stiff: bool) -> HandInfo:
        raise NotImplementedError

    def locked_joints(self, d: HandDescription) -> tuple[str, ...]:
        """Joints the stiff variant locks (§5.4: a rigid block across the distal joint)."""
        return ()


def _flat_mechanics(path: Path, data: dict, required: tuple[str, ...],
                    may_be_zero: tuple[str, ...] = ()) -> dict:
    section = _mapping(data, "mechanics", path)
    _no_unknown_keys(section, required, _where(path, "mechanics"))
    missing = [k for k in required if k not in section]
    if missing:
        raise ConfigError(f"{_where(path, 'mechanics')} lacks {missing}")
    return {k: number(section[k], _where(path, f"mechanics.{k}"), may_be_zero=k in may_be_zero)
            for k in required}


class _SdmModel(_Model):
    """The SDM Hand (Fig. 1.3, §2.2, §2.4): two links per finger, each with a piezo pad, one
    tendon through a pulley differential. Fingers on the -x side of the palm and the +x side
    (``finger_sides``), two per side stacked in z."""

    keys = ("finger_sides", "actuators", "mechanics", "flexure_sensor")
    SEGMENTS = ("proximal", "distal")
    MECHANICS = (
        "grasper_width_m", "finger_spacing_z_m", "palm_mass_kg", "proximal_length_m",
        "distal_length_m", "link_thickness_m", "link_height_m", "proximal_mass_kg",
        "distal_mass_kg", "proximal_rest_rad", "distal_rest_rad", "proximal_range_rad",
        "distal_range_rad", "proximal_backbend_rad", "distal_backbend_rad",
        "proximal_k_nm_per_rad", "distal_k_nm_per_rad", "proximal_damping_nms_per_rad",
        "distal_damping_nms_per_rad", "proximal_pulley_r_m", "distal_pulley_r_m",
        "max_tension_n", "tension_tau_s", "series_k_n_per_m", "spool_speed_m_s", "pad_friction",
        "palm_friction", "contact_stiffness_n_per_m", "contact_damping_ns_per_m",
        "servo_rate_hz",
    )

    @staticmethod
    def base_spacing(k: dict) -> float:
        """Centre-to-centre spacing of the two sides' finger bases (m), derived from the grasper
        width: §2.6 "the width of the grasper (100mm)" read as the inner aperture between the
        open fingertips (the widest object that passes them; the thesis' reactive basin on the
        block is "limited by the width of the grasper"). Each side's tip sits
        l1 sin(a) + l2 sin(a - b) further out than its base (a = proximal splay, b = distal
        rest, inwards)."""
        a, b = k["proximal_rest_rad"], k["distal_rest_rad"]
        reach = k["proximal_length_m"] * math.sin(a) + k["distal_length_m"] * math.sin(a - b)
        return k["grasper_width_m"] + k["link_thickness_m"] - 2.0 * reach

    def joints(self, fingers: tuple[str, ...], segment: str) -> list[str]:
        return [f"{f}_{segment}_joint" for f in fingers]

    def locked_joints(self, d: HandDescription) -> tuple[str, ...]:
        return tuple(self.joints(d.fingers, "distal"))

    def validate(self, hand, path, data, fingers):
        k = _flat_mechanics(path, data, self.MECHANICS)
        k["palm_width_m"] = self.base_spacing(k)
        if k["palm_width_m"] <= k["link_thickness_m"]:
            raise ConfigError(f"{hand} hand: grasper_width_m too small for the splayed fingers")
        sides = _mapping(data, "finger_sides", path)
        if set(sides) != set(fingers) or any(sides[f] not in (-1, 1) for f in fingers):
            raise ConfigError(f"{_where(path, 'finger_sides')} must give every finger "
                              f"{list(fingers)} a side -1 or 1, got {sides!r}")
        _names(data.get("actuators"), _where(path, "actuators"))
        every = tuple(self.joints(fingers, "proximal") + self.joints(fingers, "distal"))
        return k, parse_flexure_sensor(data.get("flexure_sensor"), hand, every)

    def info(self, d, stiff):
        k = d.mechanics
        links = [LinkInfo("palm", "", -1, 0.0)]
        for f in d.fingers:
            links.append(LinkInfo(f"{f}_proximal", f, 0, k["proximal_length_m"],
                                  piezo_pad=f"{f}_proximal"))
            links.append(LinkInfo(f"{f}_distal", f, 1, k["distal_length_m"],
                                  piezo_pad=f"{f}_distal"))
        params = dict(k)
        # which fingers share a side of the palm (f0, f1 stacked at -x; f2, f3 at +x): read by
        # the §2.3 truth table (contact_truth_table.py) and the reactive skill's bound searches
        params["finger_sides"] = {f: int(d.data["finger_sides"][f]) for f in d.fingers}
        params["palm_normal"] = "horizontal"  # side mounting (§2.4): the palm faces +y
        flex = d.flexure_joints(stiff)
        return HandInfo(
            name=d.name + (STIFF_SUFFIX if stiff else ""), fingers=d.fingers, links=tuple(links),
            actuators=tuple(d.data["actuators"]), actuator_mode="tension", stiff=stiff,
            params=params, flexure_joints=flex,
            flexure_sensor_type=d.flexure["type"] if flex else "",
        )


class _TestFingerModel(_Model):
    """The §4.3.4 test finger: a base link held by the arm and a distal link on one sprung
    joint ``<finger>_joint`` read by an angle encoder; no actuator."""

    keys = ("mechanics",)
    MECHANICS = (
        "base_length_m", "distal_length_m", "link_width_m", "link_mass_kg",
        "joint_k_nm_per_rad", "joint_damping_nms_per_rad", "joint_range_rad",
        "encoder_resolution_rad", "friction",
    )

    def locked_joints(self, d):
        return (f"{d.fingers[0]}_joint",)

    def validate(self, hand, path, data, fingers):
        if len(fingers) != 1:
            raise ConfigError(f"{_where(path, 'fingers')}: the test finger model has one finger")
        return _flat_mechanics(path, data, self.MECHANICS), None

    def info(self, d, stiff):
        k, f = d.mechanics, d.fingers[0]
        params = dict(k)
        params["palm_normal"] = "horizontal"  # side mounting on the planar arm (§4.3.4)
        return HandInfo(
            name=d.name + (STIFF_SUFFIX if stiff else ""), fingers=d.fingers,
            links=(LinkInfo(f"{f}_base", f, 0, k["base_length_m"]),
                   LinkInfo(f"{f}_distal", f, 1, k["distal_length_m"])),
            actuators=(), actuator_mode="none",
            encoder_joints=() if stiff else (f"{f}_joint",), stiff=stiff, params=params,
        )


class _IhyModel(_Model):
    """The i-HY variant of §6.3: fingers with a proximal pin joint and a distal flexure, one
    servo-wound tendon each, taxel strips on both links and the palm; ``preshape_fingers``
    turn about the palm normal (the fourth motor), ``thumb`` opposes them."""

    keys = ("thumb", "preshape_fingers", "mounting", "geometry", "springs", "tendon", "servo",
            "preshape", "sensors", "contact")
    REQUIRED: ClassVar[dict[str, tuple[str, ...]]] = {
        "geometry": (
            "palm_width", "palm_height", "palm_thickness", "palm_mass", "finger_x", "finger_z",
            "finger_width", "finger_thickness", "proximal_length", "distal_length",
            "flexure_length", "flexure_thickness", "proximal_mass", "distal_mass",
            "knuckle_mass", "open_splay", "proximal_max", "distal_min", "distal_max",
            "twist_limit",
        ),
        "springs": (
            "k_prox", "preload_prox", "c_prox", "k_dist", "preload_dist", "c_dist", "k_twist",
            "c_twist",
        ),
        "tendon": ("r_prox", "r_dist", "k_tendon", "c_tendon"),
        "servo": (
            "r_spool", "stall_torque", "no_load_speed", "torque_limit", "kp", "kd",
            "rotor_inertia", "resolution_deg", "rate_hz", "travel_min", "travel_max",
        ),
        "preshape": ("torque_limit", "max_speed", "min", "max"),
        "sensors": (
            "encoder_bits", "encoder_rate_hz", "taxels_proximal", "taxels_distal",
            "taxels_palm",
        ),
        "contact": ("finger_mu", "palm_mu"),
    }
    # mappings inside a section, checked on their own
    SUBSECTIONS: ClassVar[dict[str, tuple[str, ...]]] = {"sensors": ("flexure",)}
    MAY_BE_ZERO = frozenset({"preload_prox", "preload_dist", "c_prox", "c_dist", "c_twist",
                             "c_tendon", "kd", "travel_min", "min", "open_splay", "distal_min"})
    MAY_BE_NEGATIVE = frozenset({"distal_min"})
    COUNTS = ("taxels_proximal", "taxels_distal", "taxels_palm", "encoder_bits")

    def locked_joints(self, d):
        return tuple(f"{f}_distal_flex" for f in d.fingers)

    def validate(self, hand, path, data, fingers):
        data.setdefault("mounting", "overhead")
        if data["mounting"] not in MOUNTINGS:
            raise ConfigError(f"i-HY hand: mounting must be one of {MOUNTINGS}, "
                              f"got {data['mounting']!r}")
        if not isinstance(data.get("arm"), str) or not data["arm"]:
            raise ConfigError(f"i-HY hand: arm must be an arm profile name, got "
                              f"{data.get('arm')!r}")
        start = data.get("arm_start")
        if start is not None and not isinstance(start, (dict, list, tuple)):
            raise ConfigError(f"i-HY hand: arm_start must be a pose or a mapping, got {start!r}")
        for section, keys in self.REQUIRED.items():
            sec = data.get(section)
            if not isinstance(sec, dict):
                raise ConfigError(f"i-HY hand: section {section!r} missing or not a mapping")
            _no_unknown_keys(sec, (*keys, *self.SUBSECTIONS.get(section, ())),
                             _where(path, section))
            for key in keys:
                sec[key] = self._checked(sec.get(key), section, key)
        g, s = data["geometry"], data["servo"]
        if g["flexure_length"] >= g["distal_length"]:
            raise ConfigError("i-HY hand: flexure_length must be shorter than distal_length")
        if s["travel_max"] <= s["travel_min"]:
            raise ConfigError("i-HY hand: servo.travel_max must exceed servo.travel_min")
        if data["preshape"]["max"] <= data["preshape"]["min"]:
            raise ConfigError("i-HY hand: preshape.max must exceed preshape.min")
        thumb = data.get("thumb")
        pre = _names(data.get("preshape_fingers"), _where(path, "preshape_fingers"), min_len=2)
        if len(fingers) != 3 or thumb not in fingers or len(pre) != 2 or thumb in pre \
                or not set(pre) <= set(fingers):
            raise ConfigError(f"{path}: the ihy model has three fingers, two preshape_fingers "
                              f"and the thumb opposite (got fingers {list(fingers)}, "
                              f"preshape_fingers {list(pre)}, thumb {thumb!r})")
        every = tuple(f"{f}_distal_flex" for f in fingers)
        return {}, parse_flexure_sensor(data["sensors"].get("flexure"), hand, every)

    def _checked(self, value: Any, section: str, key: str) -> float | int:
        """The number as the file gives it (an int stays an int), after the checks."""
        where = f"i-HY hand: {section}.{key}"
        checked = number(value, where, may_be_zero=key in self.MAY_BE_ZERO,
                         may_be_negative=key in self.MAY_BE_NEGATIVE)
        if section == "sensors" and key in self.COUNTS and checked != int(checked):
            raise ConfigError(f"{where} must be a whole number, got {value!r}")
        return value

    @staticmethod
    def palm_normal(d: HandDescription) -> str:
        """"down" for the overhead mounting (§5.4.1, §6.3), "horizontal" for the side one."""
        return "down" if d.data["mounting"] == "overhead" else "horizontal"

    @classmethod
    def palm_rpy_in_flange(cls, d: HandDescription) -> tuple[float, float, float]:
        """Fixed rotation (URDF rpy) from the flange frame to the palm frame."""
        return (-math.pi / 2, 0.0, 0.0) if cls.palm_normal(d) == "down" else (0.0, 0.0, 0.0)

    @staticmethod
    def spherical_preshape(g: dict) -> float:
        """Preshape angle at which f0/f1 close towards the centroid of the three finger bases."""
        x_c = g["finger_x"] / 3.0  # two bases at +x, one at -x
        return math.atan2(g["finger_z"], g["finger_x"] - x_c)

    @staticmethod
    def open_finger_reach(g: dict) -> float:
        """How far the open fingertips reach along the palm normal (m): with the overhead
        mounting, the palm height above the table at which the open fingers touch it."""
        return (g["proximal_length"] + g["distal_length"]) * math.cos(g["open_splay"])

    def info(self, d, stiff):
        data = d.data
        g, sp, td = data["geometry"], data["springs"], data["tendon"]
        sn, sv = data["sensors"], data["servo"]
        half_flex = g["flexure_length"] / 2.0
        l_tip = g["distal_length"] - g["flexure_length"]
        links: list[LinkInfo] = []
        for f in d.fingers:
            n_p, n_d = int(sn["taxels_proximal"]), int(sn["taxels_distal"])
            links.append(LinkInfo(
                name=f"{f}_proximal", finger=f, index=0, length_m=g["proximal_length"] + half_flex,
                taxels=tuple(f"{f}_proximal_{k}" for k in range(n_p)),
                taxel_positions_m=taxel_positions(n_p, 0.0, g["proximal_length"]),
            ))
            links.append(LinkInfo(
                name=f"{f}_distal", finger=f, index=1, length_m=half_flex + l_tip,
                taxels=tuple(f"{f}_distal_{k}" for k in range(n_d)),
                taxel_positions_m=taxel_positions(n_d, half_flex, l_tip),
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
            "finger_actuator": {f: f"{f}_tendon" for f in d.fingers},
            "finger_encoder": {f: f"{f}_proximal" for f in d.fingers},
            "servo_resolution_rad": math.radians(sv["resolution_deg"]),
            "servo_rate_hz": sv["rate_hz"], "servo_position_unit": "m",
            "servo_torque_limit_nm": sv["torque_limit"],  # PD output limit (GripperCommand)
            "servo_effort_unit": "N*m (servo load)",
            "encoder_bits": int(sn["encoder_bits"]), "encoder_rate_hz": sn["encoder_rate_hz"],
            "travel_min": sv["travel_min"], "travel_max": sv["travel_max"],
            "proximal_max": g["proximal_max"], "distal_max": g["distal_max"],
            "preshapes": {"power": 0.0, "spherical": self.spherical_preshape(g),
                          "pinch": float(data["preshape"]["max"])},
            "finger_frame": "+y along the open finger, closes towards -x, flexion axis +z",
            "mounting": data["mounting"],
            "palm_normal": self.palm_normal(d),
            "palm_rpy_in_flange": self.palm_rpy_in_flange(d),
            "open_finger_reach_m": self.open_finger_reach(g),
            # the free finger's shape (grasp_nodes.core.skills.ihy_common.free_fingertip):
            # pin joints at palm x = +-finger_base_x_m on the palm surface, the straight finger
            # tilted outward by open_splay_rad at the open stop
            "finger_base_x_m": g["finger_x"], "open_splay_rad": g["open_splay"],
            "finger_length_m": g["proximal_length"] + g["distal_length"],
            "finger_thickness_m": g["finger_thickness"], "distal_length_m": g["distal_length"],
            # where the two preshape fingers sit (palm z = +-finger_z_m, f0 at +z) and how wide
            # they are: the travel at which they meet in a preshape
            # (ihy_common.preshape_meeting_travel)
            "preshape_fingers": tuple(data["preshape_fingers"]),
            "finger_z_m": g["finger_z"], "finger_width_m": g["finger_width"],
        }
        flex = d.flexure_joints(stiff)
        return HandInfo(
            name=d.name + (STIFF_SUFFIX if stiff else ""), fingers=d.fingers, links=tuple(links),
            actuators=tuple(f"{f}_tendon" for f in d.fingers), actuator_mode="position",
            encoder_joints=tuple(f"{f}_proximal" for f in d.fingers),
            flexure_joints=flex, flexure_sensor_type=d.flexure["type"] if flex else "",
            stiff=stiff, params=params,
        )


MODELS: dict[str, _Model] = {"sdm": _SdmModel(), "ihy": _IhyModel(),
                             "test_finger": _TestFingerModel()}
