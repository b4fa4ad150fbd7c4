"""The object class each grasping skill is meant for, as data (thesis §6.2-6.3, §5.4, §2.4).

§6.2: a grasping skill is "a grasp affordance (matched to the basin of attraction) detected by
the perception & modeling system, and a template grasp"; its basin covers a class of objects,
not one object. `config/object_classes.yaml` writes each class down (shapes, width / length /
height ranges, mass from `mass_min_kg` to the hand's payload for the grasp type, friction, yaw),
every number with its source, and maps each skill to its class and to the offset basin the
generality benchmark draws from. `load_object_classes` validates the file (ConfigError, naming
the field); `class_for_skill` gives a skill's class (None: no class declared, nothing refused).

`ObjectClass.admits(estimate)` compares a perceived ObjectEstimate (§5.4.1: centroid and the
equivalent ellipse of the segmented blob, optionally the height) with the class and says why
not. The ellipse's axes are not the object's extents (1.155 x for a rectangle, 0.82 x for a
triangle: `perception.ellipse_factor`), so only an estimate whose whole plausible extent
interval lies outside the class (beyond `perception.tolerance`) is refused.

A hand's payload for a grasp type may be friction-limited (`friction_grip_n`: the summed
contact normal force its close was measured to press with, grasp_nodes.experiments.
sdm_grip_force): an object of friction mu is then in the class only up to
m_max(mu) = min(payload, mu F_grip / g) (`mass_for`), since friction is all that holds it in
the hand. The sampler draws mu before the mass and the mass up to that bound; perception
carries no mass, so `admits` does not refuse on it.

`shape_min_m` (optional): a larger minimum width for one shape, where the mechanism bounds that
shape alone (sdm_grasper: spheres, grasp_nodes.experiments.sdm_reach). It binds the true
geometry (`contains(shape=...)`, the benchmark's sampler, `describe`); a perceived blob carries
no shape (a sphere and a squat cylinder give the same ellipse and height), so `admits` cannot
tell and does not refuse on it.

ROS-free: numpy + yaml.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import ConfigError

DEFAULT_PATH = CONFIG_DIR / "object_classes.yaml"
SHAPES = ("box", "cylinder", "sphere", "mesh", "compound")
COMPOUND_KINDS = ("L", "T", "rod", "ring", "stack")
# Shapes whose extents are tied: a standing cylinder's width = length = its diameter, a
# sphere's all three, a lying rod's width = height, a ring's / stack's width = length.
EQUAL_EXTENTS: dict[str, tuple[str, ...]] = {
    "cylinder": ("width", "length"), "sphere": ("width", "length", "height"),
    "ring": ("width", "length"), "stack": ("width", "length"), "rod": ("width", "height"),
}
EXTENTS = ("width", "length", "height")
FRAMES = ("object", "hand")
BASIN_FRAMES = (*FRAMES, "grasp")  # grasp: along / across the closing fingers (basin_rules)
BASIN_SHAPES = ("box", "cross")
# Basins computed per object from the mechanism (grasp_nodes.experiments.basin_rules); a
# "measured" basin is a fixed grid from `grasp reproduce`, offsets drawn from its outer band.
BASIN_RULES = ("surface_straddle", "open_hand_enclose", "pinch_bracket", "fingerwalk_pinch",
               "measured")
COMPUTED_RULES = tuple(r for r in BASIN_RULES if r != "measured")
DEFAULT_MESH_SIDES = (3, 8)
G = 9.81  # m/s^2, as the simulator (sim_bridge.world)


@dataclass(frozen=True)
class Range:
    """An inclusive [lo, hi] with the source of its numbers."""

    lo: float
    hi: float
    source: str

    def contains(self, v: float, tol: float = 1e-9) -> bool:
        return self.lo - tol <= v <= self.hi + tol

    def overlap(self, other: Range) -> tuple[float, float] | None:
        lo, hi = max(self.lo, other.lo), min(self.hi, other.hi)
        return (lo, hi) if lo <= hi else None


@dataclass(frozen=True)
class Payload:
    """The heaviest object a hand holds in one grasp type; with `friction_grip_n` (N) also at
    most mu F / g for an object of friction mu (the module docstring)."""

    value: float
    source: str
    friction_grip_n: float | None = None

    def max_kg(self, mu: float) -> float:
        if self.friction_grip_n is None:
            return self.value
        return min(self.value, mu * self.friction_grip_n / G)


@dataclass(frozen=True)
class Admission:
    """Whether an object (estimate) is inside a class; `reasons` say why not."""

    admitted: bool
    reasons: tuple[str, ...] = ()

    def __bool__(self) -> bool:
        return self.admitted

    @property
    def reason(self) -> str:
        return "; ".join(self.reasons)


@dataclass(frozen=True)
class PerceptionTolerance:
    """How far a perceived extent may be from the true one (see the module docstring)."""

    ellipse_factor: Range  # perceived ellipse axis / true extent
    tolerance: float
    height_tolerance_m: float

    def true_interval(self, perceived: float) -> tuple[float, float]:
        """Plausible true extents for a perceived ellipse axis length."""
        return perceived / self.ellipse_factor.hi, perceived / self.ellipse_factor.lo


@dataclass(frozen=True)
class ObjectClass:
    """The objects one or more skills are meant for (config/object_classes.yaml)."""

    name: str
    summary: str
    section: str
    hand: str
    grasp: str
    frame: str
    shapes: tuple[str, ...]
    compounds: tuple[str, ...]
    mesh_sides: tuple[int, int]
    width: Range
    length: Range
    height: Range
    across: Range | None
    mass: Range
    mu: Range
    yaw: Range
    perception: PerceptionTolerance = field(repr=False)
    shape_min: Mapping[str, Range] = field(default_factory=dict)  # kind -> width minimum
    payload: Payload | None = None  # None: `mass` alone (classes built by hand in tests)

    def mass_for(self, mu: float) -> Range:
        """The mass range of an object of friction `mu`: `mass`, its top lowered to the
        payload's friction limit mu F_grip / g where the payload has one."""
        if self.payload is None or self.payload.friction_grip_n is None:
            return self.mass
        hi = min(self.mass.hi, self.payload.max_kg(mu))
        return Range(self.mass.lo, hi, f"{self.mass.source}; friction limit mu x "
                     f"{self.payload.friction_grip_n:g} N / g")

    def describe_mass(self) -> str:
        p = self.payload
        if p is None or p.friction_grip_n is None:
            return f"{self.mass.lo * 1e3:g} g-{self.mass.hi:g} kg"
        return (f"{self.mass.lo * 1e3:g} g-min({self.mass.hi:g} kg, mu x "
                f"{p.friction_grip_n / G:.2f} kg)")

    def extent(self, name: str) -> Range:
        return getattr(self, name)

    def extent_for(self, name: str, kind: str) -> Range:
        """`extent(name)` for an object of `kind` (e.g. "sphere", "compound:L"): the width
        raised to the kind's `shape_min_m` where the class gives one."""
        r = self.extent(name)
        low = self.shape_min.get(kind.removeprefix("compound:"))
        if name != "width" or low is None or low.lo <= r.lo:
            return r
        return Range(low.lo, r.hi, f"{low.source}; max: {r.source}")

    def describe(self) -> str:
        """One line: summary, section, the ranges in mm / g."""
        def mm(r: Range) -> str:
            return f"{r.lo * 1e3:g}-{r.hi * 1e3:g} mm"

        across = f", across the palm <= {self.across.hi * 1e3:g} mm" if self.across else ""
        mins = "".join(f"; {k} width >= {r.lo * 1e3:g} mm" for k, r in self.shape_min.items())
        return (f"{self.summary} ({self.section}): width {mm(self.width)}, length "
                f"{mm(self.length)}, height {mm(self.height)}{across}; mass "
                f"{self.describe_mass()}; mu {self.mu.lo:g}-{self.mu.hi:g}; "
                f"shapes {', '.join(self.shapes)}{mins}")

    # ------------------------------------------------------------------ true geometry
    def contains(self, width: float, length: float, height: float, mass: float, mu: float,
                 across: float | None = None, shape: str | None = None) -> Admission:
        """Whether an object of these true extents / mass / friction (and shape, when given:
        `shape_min_m`) is in the class."""
        reasons = []
        if shape is not None and shape.removeprefix("compound:") in self.shape_min:
            low = self.shape_min[shape.removeprefix("compound:")]
            if width < low.lo - 1e-9:
                reasons.append(f"a {shape} {width * 1e3:.1f} mm wide is below "
                               f"{low.lo * 1e3:g} mm: {low.source}")
        for what, v in (("width", width), ("length", length), ("height", height)):
            r = self.extent(what)
            if not r.contains(v):
                reasons.append(f"{what} {v * 1e3:.1f} mm outside {r.lo * 1e3:g}-{r.hi * 1e3:g} mm")
        if self.across is not None and across is not None and not self.across.contains(across):
            reasons.append(f"extent across the palm {across * 1e3:.1f} mm outside "
                           f"{self.across.lo * 1e3:g}-{self.across.hi * 1e3:g} mm")
        m = self.mass_for(mu)
        if not m.contains(mass):
            why = "" if m.hi == self.mass.hi else f" (friction limit at mu {mu:g})"
            reasons.append(f"mass {mass:.3f} kg outside {m.lo:g}-{m.hi:.3g} kg{why}")
        if not self.mu.contains(mu):
            reasons.append(f"mu {mu:g} outside {self.mu.lo:g}-{self.mu.hi:g}")
        return Admission(not reasons, tuple(reasons))

    # ------------------------------------------------------------------ perception
    def admits(self, estimate: Any) -> Admission:
        """Whether a perceived object (perception.ObjectEstimate) may be in the class.

        Refused only when the estimate is clearly outside: every true extent the perceived
        ellipse axis allows is beyond the class range by more than the tolerance. A blob cut
        off by the image border only bounds its extents from below, so only "too large" is
        concluded from it; a non-finite value is not judged.
        """
        p = self.perception
        cut_off = bool(getattr(estimate, "touches_border", False))
        reasons = []
        minor = float(estimate.minor_axis_length_m)
        major = float(estimate.major_axis_length_m)
        for what, perceived in (("width", minor), ("length", major)):
            reasons += self._extent_reasons(what, perceived, self.extent(what), cut_off)
        if self.across is not None:
            reasons += self._extent_reasons("extent across the palm",
                                            _across_extent(estimate), self.across, cut_off)
        h = float(getattr(estimate, "height_m", math.nan))
        if math.isfinite(h):
            tol = p.height_tolerance_m
            if h < self.height.lo - tol and not cut_off:
                reasons.append(f"height {h * 1e3:.0f} mm < {self.height.lo * 1e3:g} mm")
            elif h > self.height.hi + tol:
                reasons.append(f"height {h * 1e3:.0f} mm > {self.height.hi * 1e3:g} mm")
        if not reasons:
            return Admission(True)
        return Admission(False, (f"outside the class '{self.summary}' ({self.section}): "
                                 + "; ".join(reasons),))

    def _extent_reasons(self, what: str, perceived: float, r: Range, cut_off: bool) -> list[str]:
        if not math.isfinite(perceived):
            return []
        lo_true, hi_true = self.perception.true_interval(perceived)
        tol = self.perception.tolerance
        if hi_true < r.lo * (1 - tol) and not cut_off:
            return [f"{what} perceived {perceived * 1e3:.0f} mm (at most {hi_true * 1e3:.0f} mm "
                    f"true) < {r.lo * 1e3:g} mm"]
        if lo_true > r.hi * (1 + tol):
            return [f"{what} perceived {perceived * 1e3:.0f} mm (at least {lo_true * 1e3:.0f} mm "
                    f"true) > {r.hi * 1e3:g} mm"]
        return []


def _across_extent(estimate: Any, hand_yaw: float = 0.0) -> float:
    """Extent of the estimate's ellipse along the palm x axis at `hand_yaw` (world x at 0)."""
    a = float(estimate.major_axis_length_m) / 2
    b = float(estimate.minor_axis_length_m) / 2
    th = float(estimate.major_axis_yaw) - hand_yaw
    return 2.0 * math.sqrt((a * math.cos(th)) ** 2 + (b * math.sin(th)) ** 2)


@dataclass(frozen=True)
class Basin:
    """Where the benchmark's offset trials are drawn (trial offsets: m, m, rad).

    Without a rule: uniform in the box / cross x, y, yaw. With a computed rule (frame
    "grasp") the bounds come from the mechanism and each object (basin_rules); x, y, yaw are
    unused (0). "measured": the x, y grid, offsets from its outer band (basin_rules)."""

    name: str
    frame: str  # "object": rotated by the object's yaw; "hand": the trial's own frame
    shape: str  # "box" | "cross"
    x: tuple[float, float]
    y: tuple[float, float]
    yaw: tuple[float, float]
    source: str
    rule: str | None = None


@dataclass(frozen=True)
class SkillClass:
    skill: str
    object_class: str
    basin: str


@dataclass(frozen=True)
class ClassCatalog:
    """Everything in config/object_classes.yaml, validated."""

    classes: Mapping[str, ObjectClass]
    basins: Mapping[str, Basin]
    skills: Mapping[str, SkillClass]
    payload_sources: Mapping[tuple[str, str], str]
    density_kg_m3: Range
    path: str = ""
    payloads: Mapping[tuple[str, str], Payload] = field(default_factory=dict)

    def for_skill(self, skill: str) -> ObjectClass | None:
        entry = self.skills.get(skill)
        return None if entry is None else self.classes[entry.object_class]

    def basin_for_skill(self, skill: str) -> Basin | None:
        entry = self.skills.get(skill)
        return None if entry is None else self.basins[entry.basin]


# ----------------------------------------------------------------------------- loading


def _mapping(d: Any, where: str) -> dict:
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected a mapping, got {d!r}")
    return d


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _pair(v: Any, where: str) -> tuple[float, float]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise ConfigError(f"{where}: expected [lo, hi], got {v!r}")
    lo, hi = (_number(x, where) for x in v)
    if lo > hi:
        raise ConfigError(f"{where}: lo {lo} > hi {hi}")
    return lo, hi


def _source(d: dict, where: str) -> str:
    src = d.get("source")
    if not isinstance(src, str) or not src.strip():
        raise ConfigError(f"{where}: every number needs a non-empty 'source'")
    return src.strip()


def _range(d: Any, where: str, positive: bool = False) -> Range:
    d = _mapping(d, where)
    lo, hi = _pair(d.get("value"), f"{where}.value")
    if positive and lo <= 0:
        raise ConfigError(f"{where}: must be > 0, got {lo}")
    return Range(lo, hi, _source(d, where))


def _scalar(d: Any, where: str) -> tuple[float, str]:
    d = _mapping(d, where)
    return _number(d.get("value"), f"{where}.value"), _source(d, where)


def _names(v: Any, allowed: tuple[str, ...], where: str, required: bool = True) -> tuple:
    if v is None and not required:
        return ()
    if not isinstance(v, list) or (required and not v) or any(x not in allowed for x in v):
        raise ConfigError(f"{where}: expected a list of {', '.join(allowed)}, got {v!r}")
    return tuple(v)


def _payloads(hands: dict) -> dict[tuple[str, str], Payload]:
    out = {}
    for hand, entry in _mapping(hands, "hands").items():
        grasps = _mapping(_mapping(entry, f"hands.{hand}").get("payload_kg"),
                          f"hands.{hand}.payload_kg")
        for grasp, q in grasps.items():
            where = f"hands.{hand}.payload_kg.{grasp}"
            value, src = _scalar(q, where)
            if value <= 0:
                raise ConfigError(f"{where}: must be > 0")
            grip = q.get("friction_grip_n")
            if grip is not None:
                grip = _number(grip, f"{where}.friction_grip_n")
                if grip <= 0:
                    raise ConfigError(f"{where}.friction_grip_n: must be > 0, got {grip}")
            out[(str(hand), str(grasp))] = Payload(value, src, grip)
    return out


def _check_feasible(c: ObjectClass) -> None:
    """Every listed shape must be able to exist in the class (its tied extents overlap)."""
    kinds = [s for s in c.shapes if s != "compound"] + list(c.compounds)
    for kind in c.shape_min:
        if kind not in kinds:
            raise ConfigError(f"class {c.name!r}: shape_min_m.{kind}: not a shape of the class "
                              f"({kinds})")
        if c.extent_for("width", kind).lo > c.width.hi:
            raise ConfigError(f"class {c.name!r}: shape_min_m.{kind} above the width range")
    for kind in kinds:
        tied = EQUAL_EXTENTS.get(kind, ())
        lo = max((c.extent_for(e, kind).lo for e in tied), default=0.0)
        hi = min((c.extent(e).hi for e in tied), default=math.inf)
        if tied and lo > hi:
            raise ConfigError(f"class {c.name!r}: shape {kind!r} needs {' = '.join(tied)}, "
                              "but those ranges do not overlap")
    if c.length.hi < c.width.lo:
        raise ConfigError(f"class {c.name!r}: length range below the width range")
    if "compound" in c.shapes and not c.compounds:
        raise ConfigError(f"class {c.name!r}: shape 'compound' needs a 'compounds' list")


def _shape_min(d: Any, where: str) -> dict[str, Range]:
    """{kind: Range(min width, inf)} from `shape_min_m: {kind: {value, source}}`."""
    out = {}
    for kind, entry in _mapping(d, where).items():
        value, src = _scalar(entry, f"{where}.{kind}")
        if not value > 0:
            raise ConfigError(f"{where}.{kind}: must be > 0")
        out[str(kind)] = Range(value, math.inf, src)
    return out


def _class(name: str, d: dict, defaults: dict, payloads: dict,
           perception: PerceptionTolerance) -> ObjectClass:
    where = f"classes.{name}"
    d = _mapping(d, where)
    hand, grasp = d.get("hand"), d.get("grasp")
    if (hand, grasp) not in payloads:
        raise ConfigError(f"{where}: hand/grasp {hand!r}/{grasp!r} has no payload in 'hands' "
                          f"(known: {sorted(payloads)})")
    for key in ("summary", "section"):
        if not isinstance(d.get(key), str) or not d[key].strip():
            raise ConfigError(f"{where}.{key}: expected a non-empty string")
    frame = d.get("frame", "object")
    if frame not in FRAMES:
        raise ConfigError(f"{where}.frame: expected one of {FRAMES}, got {frame!r}")
    sides = tuple(int(v) for v in _pair(d.get("mesh_sides", list(DEFAULT_MESH_SIDES)),
                                        f"{where}.mesh_sides"))
    if sides[0] < 3:
        raise ConfigError(f"{where}.mesh_sides: a polygon has at least 3 sides")
    mass_min, _ = _scalar(defaults.get("mass_min_kg"), "defaults.mass_min_kg")
    payload = payloads[(hand, grasp)]
    if not 0 < mass_min <= payload.value:
        raise ConfigError(f"{where}: mass_min_kg {mass_min} not in (0, payload "
                          f"{payload.value}]")
    mu = _range(d.get("mu", defaults.get("mu")), f"{where}.mu")
    yaw = _range(d.get("yaw_rad", defaults.get("yaw_rad")), f"{where}.yaw_rad")
    if mu.lo < 0 or yaw.lo < -math.pi - 1e-9 or yaw.hi > math.pi + 1e-9:
        raise ConfigError(f"{where}: mu must be >= 0 and yaw within [-pi, pi]")
    if payload.max_kg(mu.lo) < mass_min:
        raise ConfigError(f"{where}: at its lowest mu {mu.lo:g} the friction limit "
                          f"{payload.max_kg(mu.lo):.3g} kg of hands.{hand}.payload_kg.{grasp} is "
                          f"below mass_min_kg {mass_min}")
    c = ObjectClass(
        name=name, summary=d["summary"].strip(), section=d["section"].strip(), hand=hand,
        grasp=grasp, frame=frame, shapes=_names(d.get("shapes"), SHAPES, f"{where}.shapes"),
        compounds=_names(d.get("compounds"), COMPOUND_KINDS, f"{where}.compounds", False),
        mesh_sides=sides,
        width=_range(d.get("width_m"), f"{where}.width_m", positive=True),
        length=_range(d.get("length_m"), f"{where}.length_m", positive=True),
        height=_range(d.get("height_m"), f"{where}.height_m", positive=True),
        across=(_range(d["across_m"], f"{where}.across_m", positive=True)
                if "across_m" in d else None),
        mass=Range(mass_min, payload.value,
                   f"10 g: defaults.mass_min_kg; payload: {payload.source}"),
        mu=mu, yaw=yaw, perception=perception,
        shape_min=_shape_min(d.get("shape_min_m", {}), f"{where}.shape_min_m"),
        payload=payload)
    _check_feasible(c)
    return c


def _basin(name: str, d: dict) -> Basin:
    where = f"basins.{name}"
    d = _mapping(d, where)
    rule = d.get("rule")
    if rule is not None and rule not in BASIN_RULES:
        raise ConfigError(f"{where}.rule: expected one of {BASIN_RULES}, got {rule!r}")
    if rule in COMPUTED_RULES:
        if d.get("frame") != "grasp":
            raise ConfigError(f"{where}: a computed rule is in the 'grasp' frame")
        return Basin(name, "grasp", "box", (0.0, 0.0), (0.0, 0.0), (0.0, 0.0),
                     _source(d, where), rule)
    if d.get("frame") not in FRAMES or d.get("shape") not in BASIN_SHAPES:
        raise ConfigError(f"{where}: frame must be one of {FRAMES} and shape one of "
                          f"{BASIN_SHAPES}, got {d.get('frame')!r} / {d.get('shape')!r}")
    x, y, yaw = (_pair(d.get(k), f"{where}.{k}") for k in ("x_m", "y_m", "yaw_rad"))
    for k, (lo, hi) in (("x_m", x), ("y_m", y), ("yaw_rad", yaw)):
        if not lo <= 0.0 <= hi:
            raise ConfigError(f"{where}.{k}: a basin contains the nominal offset 0")
    return Basin(name, d["frame"], d["shape"], x, y, yaw, _source(d, where), rule)


def _perception(d: Any) -> PerceptionTolerance:
    d = _mapping(d, "perception")
    factor = _range(d.get("ellipse_factor"), "perception.ellipse_factor", positive=True)
    tol, _ = _scalar(d.get("tolerance"), "perception.tolerance")
    htol, _ = _scalar(d.get("height_tolerance_m"), "perception.height_tolerance_m")
    if not (0 <= tol < 1 and htol >= 0):
        raise ConfigError("perception: tolerance must be in [0, 1), height_tolerance_m >= 0")
    return PerceptionTolerance(factor, tol, htol)


def parse_object_classes(doc: Any, path: str = "") -> ClassCatalog:
    """Validate a parsed object_classes.yaml document (ConfigError naming the field)."""
    doc = _mapping(doc, path or "object classes")
    payloads = _payloads(doc.get("hands"))
    defaults = _mapping(doc.get("defaults", {}), "defaults")
    perception = _perception(doc.get("perception"))
    density = _range(_mapping(doc.get("sampling"), "sampling").get("density_kg_m3"),
                     "sampling.density_kg_m3", positive=True)
    classes = {str(n): _class(str(n), d, defaults, payloads, perception)
               for n, d in _mapping(doc.get("classes"), "classes").items()}
    basins = {str(n): _basin(str(n), d) for n, d in _mapping(doc.get("basins"), "basins").items()}
    skills = {}
    for skill, d in _mapping(doc.get("skills"), "skills").items():
        d = _mapping(d, f"skills.{skill}")
        if d.get("class") not in classes or d.get("basin") not in basins:
            raise ConfigError(f"skills.{skill}: unknown class {d.get('class')!r} or basin "
                              f"{d.get('basin')!r}")
        basin, cls = basins[d["basin"]], classes[d["class"]]
        if basin.frame != cls.frame and not (basin.frame == "grasp" and cls.frame == "object"):
            raise ConfigError(f"skills.{skill}: basin frame {basin.frame!r} differs from the "
                              f"class frame {cls.frame!r}")
        skills[str(skill)] = SkillClass(str(skill), d["class"], d["basin"])
    return ClassCatalog(classes, basins, skills,
                        {k: v.source for k, v in payloads.items()}, density, path, payloads)


def load_object_classes(path: str | Path | None = None) -> ClassCatalog:
    """Read and validate config/object_classes.yaml (or `path`); ConfigError if it is bad."""
    if path is None:
        return _default_catalog()
    return _read(Path(path))


def _read(path: Path) -> ClassCatalog:
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read object classes {path}: {exc}") from exc
    return parse_object_classes(doc, str(path))


@lru_cache(maxsize=1)
def _default_catalog() -> ClassCatalog:
    return _read(DEFAULT_PATH)


def class_for_skill(skill: str) -> ObjectClass | None:
    """The class `skill` is meant for (config/object_classes.yaml); None if none declared."""
    return load_object_classes().for_skill(skill)
