"""Objects drawn from a skill's object class (config/object_classes.yaml) for the generality
benchmark (issue #18; thesis §6.2: a skill is judged over the variation around its template).

Each sampled object is an object spec string `run_trial` accepts, with its true extents:
box, standing cylinder, sphere, mesh (a convex prism with a random polygon footprint, built
with trimesh and written as OBJ) and compound (L / T profiles, a lying rod, a ring, a stacked
cylinder pair; written as a one-entry YAML in config/objects.yaml syntax and loaded with the
`compound:path=` spec). Files go to a cache directory, named by their content's hash, so the
same draw writes the same file.

Sizes are uniform in the class ranges (length >= width; a shape's tied extents equal, e.g. a
cylinder's width = length = diameter: object_classes.EQUAL_EXTENTS); mass is log-uniform
(§5.2: masses span orders of magnitude) between the class range and what the size allows at
the sampling densities, its top at the class' friction limit for the object's mu where the
hand's payload has one (mu is drawn before the mass; for a class without one the draws are
those of a mass range independent of mu); mu and yaw uniform. Shapes are stratified: every
block of as many objects as the class has shapes holds each shape once, in a seeded order.
Object i depends only on (seed, class name, i): the first N objects of a larger N are the same
objects.

Object frame: length along x, width along y, origin at the centre of the bounding box (as the
catalog compounds, docs/design.md "Frames").
"""

from __future__ import annotations

import hashlib
import math
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.object_classes import EQUAL_EXTENTS, ObjectClass, Range
from grasp_nodes.experiments.sweep import write_atomic

MAX_DRAWS = 500  # rejection sampling: attempts before a class is declared unsatisfiable
LENGTH_DIGITS, MASS_DIGITS = 4, 4  # spec rounding: 0.1 mm, 0.1 g
MIN_GAP_FRACTION = 0.3  # mesh footprint: no polygon side shorter than this x the mean angle


@dataclass(frozen=True)
class SampledObject:
    """One object of a class: its spec string and its true geometry."""

    index: int
    class_name: str
    kind: str  # box | cylinder | sphere | mesh | compound:<L|T|rod|ring|stack>
    length_m: float
    width_m: float
    height_m: float
    mass_kg: float
    mu: float
    yaw_rad: float
    across_m: float  # extent along world x at this yaw (the SDM palm's x)
    spec: str
    description: str
    # convex hull of the footprint in the object's frame (m, 0.1 mm): what the computed offset
    # basins (experiments.basin_rules) measure the object's extent along the fingers with
    footprint_m: tuple[tuple[float, float], ...] = ()

    def to_dict(self) -> dict:
        d = asdict(self)
        d["footprint_m"] = [list(pt) for pt in self.footprint_m]  # as JSON gives it back
        return d


def stable_key(text: str) -> int:
    """A process-independent integer for a name (Python's hash() is salted per process)."""
    return zlib.crc32(text.encode())


def object_rng(seed: int, class_name: str, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(
        int(seed), spawn_key=(stable_key(class_name), *(int(k) for k in key))))


def kinds_of(cls: ObjectClass) -> tuple[str, ...]:
    return cls.shapes


def kind_for(cls: ObjectClass, seed: int, index: int) -> str:
    """Stratified shape: block `index // K` is a seeded permutation of the K shapes."""
    kinds = kinds_of(cls)
    block, pos = divmod(index, len(kinds))
    order = object_rng(seed, cls.name, 1, block).permutation(len(kinds))
    return kinds[int(order[pos])]


# ----------------------------------------------------------------------------- sizes


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(lo if hi <= lo else rng.uniform(lo, hi))


def _tied_range(cls: ObjectClass, tied: tuple[str, ...],
                kind: str = "") -> tuple[float, float] | None:
    lo = max(cls.extent_for(e, kind).lo for e in tied)
    hi = min(cls.extent(e).hi for e in tied)
    return (lo, hi) if lo <= hi else None


def draw_extents(cls: ObjectClass, kind: str, rng: np.random.Generator) -> dict[str, float]:
    """width, length, height in the class, with `kind`'s tied extents equal (length >= width);
    the width from the kind's own minimum where the class gives one (shape_min_m)."""
    tied = EQUAL_EXTENTS.get(kind.removeprefix("compound:"), ())
    out: dict[str, float] = {}
    if tied:
        lo, hi = _tied_range(cls, tied, kind)
        out.update(dict.fromkeys(tied, _uniform(rng, lo, hi)))
    if "width" not in out:
        w = cls.extent_for("width", kind)
        out["width"] = _uniform(rng, w.lo, min(w.hi, cls.length.hi))
    if "length" not in out:
        out["length"] = _uniform(rng, max(cls.length.lo, out["width"]), cls.length.hi)
    if "height" not in out:
        out["height"] = _uniform(rng, cls.height.lo, cls.height.hi)
    return {k: round(v, LENGTH_DIGITS) for k, v in out.items()}


# ----------------------------------------------------------------------------- shapes


@dataclass(frozen=True)
class Geometry:
    """A shape ready to write: spec head (without common keys), footprint, volume."""

    head: str
    footprint: np.ndarray  # [n, 2] object-frame outline points (convex hull suffices)
    volume_m3: float
    file_text: str = ""  # mesh OBJ or compound YAML, written to the cache
    suffix: str = ""


def _box_outline(lx: float, ly: float, cx: float = 0.0, cy: float = 0.0) -> np.ndarray:
    return np.array([[cx + sx * lx / 2, cy + sy * ly / 2] for sx in (-1, 1) for sy in (-1, 1)])


def _circle_outline(r: float, n: int = 32) -> np.ndarray:
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def _primitive(kind: str, e: dict[str, float]) -> Geometry:
    length, width, height = e["length"], e["width"], e["height"]
    if kind == "box":
        return Geometry(f"box:x={length:g},y={width:g},z={height:g}",
                        _box_outline(length, width), length * width * height)
    r = width / 2
    if kind == "cylinder":
        return Geometry(f"cylinder:r={r:g},h={height:g}", _circle_outline(r),
                        math.pi * r * r * height)
    return Geometry(f"sphere:r={r:g}", _circle_outline(r), 4.0 / 3.0 * math.pi * r ** 3)


def _polygon(rng: np.random.Generator, sides: tuple[int, int]) -> np.ndarray:
    """A random convex polygon (points on a circle, no side too short), unit bounding box."""
    n = int(rng.integers(sides[0], sides[1] + 1))
    for _ in range(MAX_DRAWS):
        a = np.sort(rng.uniform(0, 2 * math.pi, n))
        gaps = np.diff(np.append(a, a[0] + 2 * math.pi))
        if gaps.min() >= MIN_GAP_FRACTION * 2 * math.pi / n:
            break
    pts = np.stack([np.cos(a), np.sin(a)], axis=1)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return (pts - (lo + hi) / 2) / (hi - lo)


def _mesh(e: dict[str, float], rng: np.random.Generator, sides: tuple[int, int]) -> Geometry:
    import trimesh  # ~1 s of import, only for the mesh shapes

    outline = _polygon(rng, sides) * np.array([e["length"], e["width"]])
    h = e["height"]
    pts = np.array([[x, y, z] for x, y in outline for z in (-h / 2, h / 2)])
    mesh = trimesh.convex.convex_hull(pts)
    text = mesh.export(file_type="obj")
    return Geometry("mesh", outline, float(mesh.volume), text, ".obj")


def _part(shape: str, pos=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), **dims: float) -> dict:
    out = {"shape": shape, **{k: round(v, LENGTH_DIGITS + 1) for k, v in dims.items()}}
    out["pos"] = [round(v, LENGTH_DIGITS + 1) for v in pos]
    if any(rpy):
        out["rpy"] = list(rpy)
    return out


def _compound_parts(kind: str, e: dict[str, float], rng: np.random.Generator):
    """(parts, outline, volume) of a compound whose bounding box is length x width x height."""
    length, width, height = e["length"], e["width"], e["height"]
    if kind in ("L", "T"):
        t1 = rng.uniform(0.25, 0.5) * width  # the bar along x
        t2 = rng.uniform(0.15, 0.35) * length  # the arm along y
        y_bar = -width / 2 + t1 / 2 if kind == "L" else width / 2 - t1 / 2
        x_arm = length / 2 - t2 / 2 if kind == "L" else 0.0
        y_arm = t1 / 2 if kind == "L" else -t1 / 2
        parts = [_part("box", (0, y_bar, 0), x=length, y=t1, z=height),
                 _part("box", (x_arm, y_arm, 0), x=t2, y=width - t1, z=height)]
        outline = np.vstack([_box_outline(length, t1, 0, y_bar),
                             _box_outline(t2, width - t1, x_arm, y_arm)])
        return parts, outline, (length * t1 + t2 * (width - t1)) * height
    if kind == "rod":  # lying along x: width = height = its diameter
        r = width / 2
        parts = [_part("cylinder", rpy=(0.0, math.pi / 2, 0.0), r=r, h=length)]
        return parts, _box_outline(length, width), math.pi * r * r * length
    r_out = width / 2
    if kind == "ring":
        r_in = rng.uniform(0.5, 0.8) * r_out
        parts = [_part("ring", r_out=r_out, r_in=r_in, h=height)]
        return parts, _circle_outline(r_out), math.pi * (r_out ** 2 - r_in ** 2) * height
    # stack: a body cylinder with a narrower one on top (a bottle or a cup standing)
    h_body = rng.uniform(0.5, 0.8) * height
    r_neck = rng.uniform(0.3, 0.6) * r_out
    h_neck = height - h_body
    parts = [_part("cylinder", (0, 0, -height / 2 + h_body / 2), r=r_out, h=h_body),
             _part("cylinder", (0, 0, height / 2 - h_neck / 2), r=r_neck, h=h_neck)]
    vol = math.pi * (r_out ** 2 * h_body + r_neck ** 2 * h_neck)
    return parts, _circle_outline(r_out), vol


def _compound(kind: str, e: dict[str, float], rng: np.random.Generator) -> Geometry:
    parts, outline, vol = _compound_parts(kind, e, rng)
    return Geometry("compound", outline, float(vol), yaml.safe_dump({"parts": parts}), ".yaml")


def _geometry(cls: ObjectClass, kind: str, e: dict[str, float],
              rng: np.random.Generator) -> Geometry:
    if kind == "mesh":
        return _mesh(e, rng, cls.mesh_sides)
    if kind.startswith("compound:"):
        return _compound(kind.removeprefix("compound:"), e, rng)
    return _primitive(kind, e)


def footprint_hull(outline: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The outline's convex hull (counter-clockwise), rounded to the spec's 0.1 mm."""
    from scipy.spatial import ConvexHull  # scipy.spatial only for footprints (import time)

    pts = np.asarray(outline, dtype=float)
    hull = pts[ConvexHull(pts).vertices]
    return tuple((round(float(x), LENGTH_DIGITS), round(float(y), LENGTH_DIGITS)) for x, y in hull)


def _across(outline: np.ndarray, yaw: float) -> float:
    x = outline[:, 0] * math.cos(yaw) - outline[:, 1] * math.sin(yaw)
    return float(x.max() - x.min())


def _mass(rng: np.random.Generator, cls: ObjectClass, density: Range, volume: float,
          mu: float) -> float | None:
    """Log-uniform in the class' mass range for this mu (a friction-limited payload lowers
    its top: ObjectClass.mass_for) and what the volume allows at the sampling densities."""
    m_range = cls.mass_for(mu)
    top = m_range.hi
    if top < cls.mass.hi:  # the friction limit: down to the spec's 0.1 g, so a spec stays in
        top = math.floor(top * 10 ** MASS_DIGITS) / 10 ** MASS_DIGITS
    lo = max(m_range.lo, density.lo * volume)
    hi = min(top, density.hi * volume)
    if lo > hi:
        return None
    m = math.exp(rng.uniform(math.log(lo), math.log(hi))) if hi > lo else lo
    return float(np.clip(round(m, MASS_DIGITS), lo, hi))


# ----------------------------------------------------------------------------- objects


def _write_cached(cache_dir: Path, text: str, suffix: str) -> Path:
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = cache_dir / f"{'mesh' if suffix == '.obj' else 'compound'}_{digest}{suffix}"
    if not path.exists():
        cache_dir.mkdir(parents=True, exist_ok=True)
        write_atomic(path, text)  # parallel trials may write the same file
    return path


def _describe(kind: str, e: dict[str, float], mass: float, mu: float, yaw: float) -> str:
    return (f"{kind} {e['length'] * 1e3:.0f}x{e['width'] * 1e3:.0f}x{e['height'] * 1e3:.0f} mm "
            f"{mass * 1e3:.0f} g mu {mu:.2f} yaw {math.degrees(yaw):.0f}°")


def sample_object(cls: ObjectClass, density: Range, seed: int, index: int,
                  cache_dir: str | Path) -> SampledObject:
    """Object `index` of class `cls` for `seed` (module docstring); files into cache_dir."""
    kind = kind_for(cls, seed, index)
    rng = object_rng(seed, cls.name, 0, index)
    if kind == "compound":
        kind = f"compound:{cls.compounds[int(rng.integers(len(cls.compounds)))]}"
    for _ in range(MAX_DRAWS):
        e = draw_extents(cls, kind, rng)
        yaw = float(np.clip(round(_uniform(rng, cls.yaw.lo, cls.yaw.hi), 3), cls.yaw.lo,
                            cls.yaw.hi))
        mu = round(_uniform(rng, cls.mu.lo, cls.mu.hi), 2)
        geo = _geometry(cls, kind, e, rng)
        across = _across(geo.footprint, yaw)
        if cls.across is not None and not cls.across.contains(across):
            continue
        mass = _mass(rng, cls, density, geo.volume_m3, mu)  # mu is drawn first
        if mass is None:
            continue
        break
    else:
        raise ConfigError(f"class {cls.name!r}: no {kind} within its ranges after "
                          f"{MAX_DRAWS} draws (sizes, across_m, mass vs density)")
    spec = geo.head
    if geo.file_text:
        text = geo.file_text
        if kind.startswith("compound:"):  # a compound entry carries its own mass and mu
            text = yaml.safe_dump({"shape": "compound", "mass": mass, "mu": mu,
                                   **yaml.safe_load(text)})
        path = _write_cached(Path(cache_dir), text, geo.suffix)
        spec = f"{geo.head}:path={path.resolve()}"
    spec += f",mass={mass:g},mu={mu:g},yaw={yaw:g}"
    return SampledObject(index, cls.name, kind, e["length"], e["width"], e["height"], mass, mu,
                         yaw, across, spec, _describe(kind, e, mass, mu, yaw),
                         footprint_hull(geo.footprint))


def sample_objects(cls: ObjectClass, density: Range, n: int, seed: int,
                   cache_dir: str | Path) -> list[SampledObject]:
    if not isinstance(n, int) or n < 1:
        raise ConfigError(f"--n must be an integer >= 1 (got {n!r})")
    return [sample_object(cls, density, seed, i, cache_dir) for i in range(n)]
