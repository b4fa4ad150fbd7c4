"""Test objects: spec strings, the named catalog (config/objects.yaml), and pybullet spawning.

Spec grammar (metres, kilograms, radians)::

    box:x=..,y=..,z=..        cylinder:r=..,h=..        sphere:r=..
    mesh:path=FILE.obj|FILE.stl,scale=..
    compound:path=FILE.yaml   (one object of shape compound in config/objects.yaml entry syntax)
    NAME                      NAME:key=..   (a catalog entry with overrides, e.g. pvc_tube:mu=0.3)

each with optional ``mass=``, ``mu=`` (pybullet lateral friction) and pose keys ``px=, py=, pz=,
yaw=``. Without ``pz`` the object is placed resting on the table (z filled from the geometry).

Object frame (maps and ground truth are reported in it): origin at the geometric centre of the
primitive, z up, a cylinder's axis along z; a mesh keeps the file's own frame, scaled; a
compound (catalog only) places its parts relative to the origin, which the catalog puts at the
centre of the bounding box.

`spawn_object(client, spec, "free" | "fixed", rng)` builds the body; "fixed" holds the object in
a `FixedMount` (§2.4 square peg on a 6-axis F/T sensor, see `sim_bridge.fixed_mount`).
Mesh collision: pybullet turns a mesh into its convex hull for a body with mass. The mounted
object has mass (it stands on the sensor plate) but the peg holds it, so a non-convex mesh on
the fixed mount collides as its triangle mesh (GEOM_FORCE_CONCAVE_TRIMESH: hollows and notches
are real), with the filled solid's inertia (pybullet gives a triangle mesh none); a free mesh
keeps the convex hull, the shape Bullet simulates reliably for a moving body.
"""

from __future__ import annotations

import hashlib
import math
import os
import struct
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pybullet as p
import yaml

from grasp_nodes.core.errors import ConfigError, SpecError
from grasp_nodes.core.yaml_load import safe_load
from sim_bridge.sensors.force_torque import ForceTorqueSensorModel

PRIMITIVE_DIMS = {"box": ("x", "y", "z"), "cylinder": ("r", "h"), "sphere": ("r",)}
PART_DIMS = {**PRIMITIVE_DIMS, "ring": ("r_out", "r_in", "h")}
SHAPES = ("box", "cylinder", "sphere", "mesh", "compound")
POSE_KEYS = ("px", "py", "pz", "yaw")
COMMON_KEYS = ("mass", "mu", *POSE_KEYS)
DEFAULT_MASS = {"box": 0.2, "cylinder": 0.2, "sphere": 0.1, "mesh": 0.2}  # kg, when not given
DEFAULT_MU = 0.5
DEFAULT_RGBA = (0.90, 0.45, 0.10, 1.0)  # orange: far from the table colour (segmentation)
DEFAULT_CATALOG = Path(__file__).resolve().parent.parent / "config" / "objects.yaml"

TABLE_HALF_EXTENTS = (0.75, 0.75, 0.02)  # m; top face at z = 0 (hand_port convention)
TABLE_RGBA = (0.30, 0.45, 0.30, 1.0)  # matte green, the background for §5.4.1 segmentation
TABLE_MU = 0.5
# Rolling resistance as a lever arm b (m): a rolling object feels a torque b * N. Real contacts
# of hard plastic, wood or metal on a table have b of a few hundredths of a millimetre (rolling
# resistance coefficient b / r ~ 0.001-0.005 for r = 10-50 mm; assumed, no thesis figure).
# Without it, Bullet's box-cylinder contact lets a rod lying at a yaw off the table's axes roll
# away on its own (measured: 36 mm in 3 s from rest, session 6, docs/parameters.md).
ROLLING_RESISTANCE_M = 5e-5


@dataclass(frozen=True)
class Part:
    """One primitive of a compound, placed in the object frame."""

    shape: str  # box | cylinder | sphere | ring
    dims: tuple[tuple[str, float], ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    segments: int = 16  # ring only

    def dim(self, key: str) -> float:
        return dict(self.dims)[key]


@dataclass(frozen=True)
class ObjectSpec:
    """A parsed, validated object description. Pose z None = rest on the table."""

    name: str
    shape: str  # box | cylinder | sphere | mesh | compound
    dims: tuple[tuple[str, float], ...] = ()
    mass: float = 0.2
    mu: float = DEFAULT_MU
    pose: tuple[float, float, float | None, float] = (0.0, 0.0, None, 0.0)  # x, y, z, yaw
    mesh_path: str = ""
    mesh_scale: float = 1.0
    parts: tuple[Part, ...] = ()
    rgba: tuple[float, float, float, float] = DEFAULT_RGBA
    source: str = ""

    def dim(self, key: str) -> float:
        return dict(self.dims)[key]

    @property
    def dims_dict(self) -> dict[str, float]:
        return dict(self.dims)

    def z_extent(self) -> tuple[float, float]:
        """(lowest, highest) z of the geometry in the object frame (yaw does not change it)."""
        if self.shape == "mesh":
            verts = _mesh_vertices(self.mesh_path) * self.mesh_scale
            return float(verts[:, 2].min()), float(verts[:, 2].max())
        parts = self.parts or (Part(self.shape, self.dims),)
        lows, highs = zip(*(_part_z_extent(part) for part in parts), strict=True)
        return min(lows), max(highs)

    @property
    def height_m(self) -> float:
        low, high = self.z_extent()
        return high - low


# ----------------------------------------------------------------------------- parsing


def _number(key: str, text: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SpecError(f"{key}={text!r} in {spec!r} is not a number") from None
    if not math.isfinite(value):
        raise SpecError(f"{key}={text!r} in {spec!r} must be finite")
    return value


def _split_keys(body: str, spec: str) -> dict[str, str]:
    pairs: dict[str, str] = {}
    for item in body.split(","):
        item = item.strip()
        if not item:
            raise SpecError(f"empty field in object spec {spec!r}")
        if "=" not in item:
            raise SpecError(f"field {item!r} in {spec!r} is not key=value")
        key, value = (s.strip() for s in item.split("=", 1))
        if key in pairs:
            raise SpecError(f"key {key!r} given twice in {spec!r}")
        pairs[key] = value
    return pairs


def _positive(key: str, value: float, what: str) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise SpecError(f"{key}={value} for {what} must be a positive finite number")
    return value


def _apply_common(base: ObjectSpec, keys: dict[str, str], spec: str) -> ObjectSpec:
    """Apply mass/mu/pose keys (already checked to be allowed) to a spec."""
    vals = {k: _number(k, v, spec) for k, v in keys.items() if k in COMMON_KEYS}
    mass = _positive("mass", vals["mass"], spec) if "mass" in vals else base.mass
    mu = vals.get("mu", base.mu)
    if mu < 0.0:
        raise SpecError(f"mu={mu} in {spec!r} must be >= 0")
    x, y, z, yaw = base.pose
    pose = (vals.get("px", x), vals.get("py", y), vals.get("pz", z), vals.get("yaw", yaw))
    return replace(base, mass=mass, mu=mu, pose=pose)


def _parse_primitive(shape: str, keys: dict[str, str], spec: str) -> ObjectSpec:
    needed = PRIMITIVE_DIMS[shape]
    _reject_unknown(keys, (*needed, *COMMON_KEYS), spec)
    missing = [k for k in needed if k not in keys]
    if missing:
        raise SpecError(f"{shape} spec {spec!r} is missing {', '.join(missing)}")
    dims = tuple((k, _positive(k, _number(k, keys[k], spec), spec)) for k in needed)
    base = ObjectSpec(name=shape, shape=shape, dims=dims, mass=DEFAULT_MASS[shape])
    return _apply_common(base, keys, spec)


def _parse_mesh(keys: dict[str, str], spec: str, base_dir: Path | None) -> ObjectSpec:
    _reject_unknown(keys, ("path", "scale", *COMMON_KEYS), spec)
    if "path" not in keys or not keys["path"]:
        raise SpecError(f"mesh spec {spec!r} needs path=FILE.obj|FILE.stl")
    path = Path(keys["path"]).expanduser()
    if not path.is_absolute() and base_dir is not None and not path.exists():
        path = base_dir / path
    scale = _positive("scale", _number("scale", keys.get("scale", "1"), spec), spec)
    _mesh_vertices(str(path))  # validates the file now: a broken mesh must not reach pybullet
    base = ObjectSpec(
        name=path.stem, shape="mesh", mesh_path=str(path), mesh_scale=scale,
        mass=DEFAULT_MASS["mesh"],
    )
    return _apply_common(base, keys, spec)


def _reject_unknown(keys: dict[str, str], allowed: tuple[str, ...], spec: str) -> None:
    unknown = sorted(set(keys) - set(allowed))
    if unknown:
        raise SpecError(
            f"unknown key(s) {', '.join(unknown)} in {spec!r}; allowed: {', '.join(allowed)}"
        )


def parse_object_spec(spec: str, catalog: dict[str, ObjectSpec] | None = None) -> ObjectSpec:
    """Parse a spec string (see module docstring) into a validated ObjectSpec."""
    if not isinstance(spec, str) or not spec.strip():
        raise SpecError("object spec is empty")
    text = spec.strip()
    head, colon, body = text.partition(":")
    head = head.strip()
    keys = _split_keys(body, text) if colon else {}
    if head in PRIMITIVE_DIMS:
        return _parse_primitive(head, keys, text)
    if head == "mesh":
        return _parse_mesh(keys, text, None)
    if head == "compound":
        return _parse_compound_file(keys, text)
    if catalog is None:
        catalog = load_object_catalog()
    if head not in catalog:
        raise SpecError(
            f"unknown object {head!r} in {text!r}; shapes: box, cylinder, sphere, mesh, compound; "
            f"catalog names: {', '.join(sorted(catalog))}"
        )
    return _override(catalog[head], keys, text)


def _parse_compound_file(keys: dict[str, str], spec: str) -> ObjectSpec:
    """A compound from its own YAML file (a catalog entry without the catalog), + common keys."""
    _reject_unknown(keys, ("path", *COMMON_KEYS), spec)
    if not keys.get("path"):
        raise SpecError(f"compound spec {spec!r} needs path=FILE.yaml")
    path = Path(keys["path"]).expanduser()
    try:
        entry = safe_load(path.read_text())  # libyaml (#17)
    except (OSError, yaml.YAMLError) as exc:
        raise SpecError(f"cannot read compound {path}: {exc}") from exc
    if not isinstance(entry, dict) or entry.get("shape") != "compound":
        raise SpecError(f"compound file {path} must hold one mapping with shape: compound")
    try:
        base = _entry_to_spec(path.stem, entry, path.parent)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"compound file {path}: {exc}") from exc
    return _apply_common(base, keys, spec)


def _override(base: ObjectSpec, keys: dict[str, str], spec: str) -> ObjectSpec:
    """A catalog entry with key overrides (dims of primitives, mass, mu, pose)."""
    dim_keys = PRIMITIVE_DIMS.get(base.shape, ())
    extra = ("scale",) if base.shape == "mesh" else ()
    _reject_unknown(keys, (*dim_keys, *extra, *COMMON_KEYS), spec)
    dims = dict(base.dims)
    for k in dim_keys:
        if k in keys:
            dims[k] = _positive(k, _number(k, keys[k], spec), spec)
    out = replace(base, dims=tuple((k, dims[k]) for k in dim_keys) if dim_keys else base.dims)
    if "scale" in keys:
        out = replace(out, mesh_scale=_positive("scale", _number("scale", keys["scale"], spec),
                                                spec))
    return _apply_common(out, keys, spec)


# ----------------------------------------------------------------------------- catalog


def _entry_to_spec(name: str, entry: dict, base_dir: Path) -> ObjectSpec:
    if not isinstance(entry, dict):
        raise SpecError(f"catalog entry {name!r} is not a mapping")
    entry = dict(entry)
    shape = entry.pop("shape", None)
    if shape not in SHAPES:
        raise SpecError(f"catalog entry {name!r}: shape {shape!r} not one of {SHAPES}")
    source = str(entry.pop("source", ""))
    rgba = tuple(float(c) for c in entry.pop("rgba", DEFAULT_RGBA))
    if len(rgba) != 4:
        raise SpecError(f"catalog entry {name!r}: rgba needs 4 values")
    parts_raw = entry.pop("parts", None)
    if shape == "compound":
        if not parts_raw:
            raise SpecError(f"catalog entry {name!r}: compound needs parts")
        parts = tuple(_parse_part(name, raw) for raw in parts_raw)
        _reject_unknown({k: "" for k in entry}, COMMON_KEYS, f"catalog entry {name}")
        base = ObjectSpec(name=name, shape="compound", parts=parts, mass=1.0)
        spec = _apply_common(base, {k: str(v) for k, v in entry.items()}, name)
        if "mass" not in entry:
            raise SpecError(f"catalog entry {name!r}: compound needs mass")
    else:
        text = ",".join(f"{k}={v}" for k, v in entry.items())
        if shape == "mesh":
            keys = _split_keys(text, name) if text else {}
            spec = _parse_mesh(keys, f"{name}: {text}", base_dir)
        else:
            spec = parse_object_spec(f"{shape}:{text}" if text else shape, catalog={})
    return replace(spec, name=name, rgba=rgba, source=source)


def _parse_part(name: str, raw: dict) -> Part:
    if not isinstance(raw, dict):
        raise SpecError(f"catalog entry {name!r}: part {raw!r} is not a mapping")
    raw = dict(raw)
    shape = raw.pop("shape", None)
    if shape not in PART_DIMS:
        raise SpecError(f"catalog entry {name!r}: part shape {shape!r} not in {tuple(PART_DIMS)}")
    pos = tuple(float(v) for v in raw.pop("pos", (0, 0, 0)))
    rpy = tuple(float(v) for v in raw.pop("rpy", (0, 0, 0)))
    segments = int(raw.pop("segments", 16))
    needed = PART_DIMS[shape]
    _reject_unknown({k: "" for k in raw}, needed, f"catalog entry {name} part {shape}")
    missing = [k for k in needed if k not in raw]
    if missing or len(pos) != 3 or len(rpy) != 3 or segments < 6:
        raise SpecError(f"catalog entry {name!r}: bad {shape} part (missing {missing})")
    dims = tuple((k, _positive(k, float(raw[k]), f"{name} part")) for k in needed)
    if shape == "ring" and dict(dims)["r_in"] >= dict(dims)["r_out"]:
        raise SpecError(f"catalog entry {name!r}: ring needs r_in < r_out")
    return Part(shape, dims, pos, rpy, segments)


def load_object_catalog(path: str | os.PathLike | None = None) -> dict[str, ObjectSpec]:
    """Read config/objects.yaml (or `path`) into {name: ObjectSpec}. Bad file -> ConfigError."""
    path = Path(path) if path is not None else DEFAULT_CATALOG
    try:
        data = safe_load(path.read_text())  # libyaml (#17)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read object catalog {path}: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("objects"), dict):
        raise ConfigError(f"object catalog {path} needs a top-level 'objects:' mapping")
    catalog = {}
    for name, entry in data["objects"].items():
        if name in SHAPES:
            raise ConfigError(f"object catalog {path}: name {name!r} clashes with a shape")
        try:
            catalog[str(name)] = _entry_to_spec(str(name), entry, path.parent)
        except (SpecError, TypeError, ValueError) as exc:
            raise ConfigError(f"object catalog {path}: {exc}") from exc
    return catalog


# ----------------------------------------------------------------------------- geometry


def _rot(rpy: tuple[float, float, float]) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(p.getQuaternionFromEuler(rpy))).reshape(3, 3)


def _part_z_extent(part: Part) -> tuple[float, float]:
    """z range of one part in the object frame (exact for box/cylinder/sphere/ring)."""
    d = dict(part.dims)
    r = _rot(part.rpy)
    if part.shape == "sphere":
        half = d["r"]
    elif part.shape == "box":
        half = float(np.abs(r[2]) @ np.array([d["x"], d["y"], d["z"]]) / 2)
    else:  # cylinder or ring: axis = local z
        rad = d["r"] if part.shape == "cylinder" else d["r_out"]
        axis_z = r[2, 2]
        half = abs(axis_z) * d["h"] / 2 + math.sqrt(max(0.0, 1 - axis_z**2)) * rad
    return part.pos[2] - half, part.pos[2] + half


def _ring_boxes(part: Part) -> list[tuple[list[float], list[float], list[float]]]:
    """A ring as `segments` boxes: (half extents, position, quaternion) in the object frame."""
    d = dict(part.dims)
    n = part.segments
    r_mid = (d["r_out"] + d["r_in"]) / 2
    thick = d["r_out"] - d["r_in"]
    chord = 2 * d["r_out"] * math.tan(math.pi / n)  # tangent-length so segments close the ring
    out = []
    r_part = _rot(part.rpy)
    for k in range(n):
        a = 2 * math.pi * k / n
        local = np.array([r_mid * math.cos(a), r_mid * math.sin(a), 0.0])
        pos = (np.asarray(part.pos) + r_part @ local).tolist()
        quat = p.multiplyTransforms([0, 0, 0], p.getQuaternionFromEuler(part.rpy),
                                    [0, 0, 0], p.getQuaternionFromEuler((0, 0, a)))[1]
        out.append(([thick / 2, chord / 2, d["h"] / 2], pos, list(quat)))
    return out


# ----------------------------------------------------------------------------- meshes


def _parse_obj_vertices(path: Path) -> np.ndarray:
    verts, faces = [], 0
    try:
        lines = path.read_text(errors="strict").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"cannot read mesh {path}: {exc}") from exc
    for n, line in enumerate(lines, 1):
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            try:
                xyz = [float(v) for v in parts[1:4]]
            except ValueError:
                raise SpecError(f"mesh {path}:{n}: bad vertex {line!r}") from None
            if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
                raise SpecError(f"mesh {path}:{n}: bad vertex {line!r}")
            verts.append(xyz)
        elif parts[0] == "f":
            try:
                idx = [int(tok.split("/")[0]) for tok in parts[1:]]
            except ValueError:
                raise SpecError(f"mesh {path}:{n}: bad face {line!r}") from None
            if len(idx) < 3 or any(i == 0 or abs(i) > len(verts) for i in idx):
                raise SpecError(f"mesh {path}:{n}: face {line!r} refers to missing vertices")
            faces += 1
    if len(verts) < 4 or faces == 0:
        raise SpecError(f"mesh {path} has {len(verts)} vertices and {faces} faces: not a solid")
    return np.array(verts)


def _parse_stl_triangles(path: Path) -> np.ndarray:
    """[n, 3, 3] triangles from a binary or ASCII STL. Broken file -> SpecError."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SpecError(f"cannot read mesh {path}: {exc}") from exc
    if len(raw) >= 84:
        (n,) = struct.unpack_from("<I", raw, 80)
        if n > 0 and len(raw) == 84 + 50 * n:
            rec = np.frombuffer(raw, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                     ("a", "<u2")]), count=n, offset=84)
            tris = rec["v"].astype(float)
            if not np.all(np.isfinite(tris)):
                raise SpecError(f"mesh {path}: non-finite vertices")
            return tris
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        raise SpecError(f"mesh {path}: neither a binary nor an ASCII STL") from None
    if not text.lstrip().startswith("solid"):
        raise SpecError(f"mesh {path}: neither a binary nor an ASCII STL")
    verts = []
    for line in text.splitlines():
        tok = line.split()
        if tok and tok[0] == "vertex":
            try:
                verts.append([float(v) for v in tok[1:4]])
            except ValueError:
                raise SpecError(f"mesh {path}: bad vertex {line.strip()!r}") from None
    if not verts or len(verts) % 3 or any(len(v) != 3 for v in verts):
        raise SpecError(f"mesh {path}: ASCII STL without whole triangles")
    tris = np.array(verts).reshape(-1, 3, 3)
    if not np.all(np.isfinite(tris)):
        raise SpecError(f"mesh {path}: non-finite vertices")
    return tris


def _mesh_vertices(path: str) -> np.ndarray:
    """Vertices of an .obj/.stl file (file frame, unscaled); validates the file."""
    file = Path(path)
    if not file.is_file():
        raise SpecError(f"mesh file {path} does not exist")
    suffix = file.suffix.lower()
    if suffix == ".obj":
        return _parse_obj_vertices(file)
    if suffix == ".stl":
        tris = _parse_stl_triangles(file)
        if len(tris) < 4:
            raise SpecError(f"mesh {path} has {len(tris)} triangles: not a solid")
        return tris.reshape(-1, 3)
    raise SpecError(f"mesh file {path}: only .obj and .stl are supported")


def _obj_for_pybullet(path: str) -> str:
    """pybullet reads .obj; an .stl is converted to a cached .obj first."""
    if Path(path).suffix.lower() == ".obj":
        return path
    tris = _parse_stl_triangles(Path(path))
    digest = hashlib.sha1(Path(path).read_bytes()).hexdigest()[:16]
    out = Path(tempfile.gettempdir()) / f"grasp_nodes_stl_{digest}.obj"
    if not out.exists():
        lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in tris.reshape(-1, 3)]
        lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(len(tris))]
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text("\n".join(lines) + "\n")
        tmp.replace(out)
    return str(out)


# ----------------------------------------------------------------------------- spawning


def _collision_and_visual(client: int, spec: ObjectSpec,
                          concave: bool = False) -> tuple[int, int]:
    kw = {"physicsClientId": client}
    if spec.shape == "mesh":
        file = _obj_for_pybullet(spec.mesh_path)
        scale = [spec.mesh_scale] * 3
        flags = p.GEOM_FORCE_CONCAVE_TRIMESH if concave else 0
        col = p.createCollisionShape(p.GEOM_MESH, fileName=file, meshScale=scale, flags=flags,
                                     **kw)
        vis = p.createVisualShape(p.GEOM_MESH, fileName=file, meshScale=scale,
                                  rgbaColor=spec.rgba, **kw)
        if col < 0 or vis < 0:
            raise SpecError(f"pybullet could not load mesh {spec.mesh_path}")
        return col, vis
    boxes: list[tuple[int, dict]] = []  # (geom type, kwargs incl. frame)
    for part in spec.parts or (Part(spec.shape, spec.dims),):
        d = dict(part.dims)
        quat = list(p.getQuaternionFromEuler(part.rpy))
        if part.shape == "ring":
            for half, pos, q in _ring_boxes(part):
                boxes.append((p.GEOM_BOX, {"halfExtents": half, "pos": pos, "quat": q}))
        elif part.shape == "box":
            half = [d["x"] / 2, d["y"] / 2, d["z"] / 2]
            boxes.append((p.GEOM_BOX, {"halfExtents": half, "pos": list(part.pos), "quat": quat}))
        elif part.shape == "cylinder":
            boxes.append((p.GEOM_CYLINDER, {"radius": d["r"], "length": d["h"],
                                            "pos": list(part.pos), "quat": quat}))
        else:
            boxes.append((p.GEOM_SPHERE, {"radius": d["r"], "pos": list(part.pos),
                                          "quat": quat}))
    if len(boxes) == 1 and not spec.parts:
        geom, a = boxes[0]
        shape_kw = {k: v for k, v in a.items() if k not in ("pos", "quat")}
        # pybullet names a cylinder's length "height" for collision, "length" for visuals
        col_kw = {("height" if k == "length" else k): v for k, v in shape_kw.items()}
        col = p.createCollisionShape(geom, **col_kw, **kw)
        vis = p.createVisualShape(geom, rgbaColor=spec.rgba, **shape_kw, **kw)
        return col, vis
    col = p.createCollisionShapeArray(
        shapeTypes=[g for g, _ in boxes],
        halfExtents=[a.get("halfExtents", [0, 0, 0]) for _, a in boxes],
        radii=[a.get("radius", 0.0) for _, a in boxes],
        lengths=[a.get("length", 0.0) for _, a in boxes],
        collisionFramePositions=[a["pos"] for _, a in boxes],
        collisionFrameOrientations=[a["quat"] for _, a in boxes],
        **kw,
    )
    vis = p.createVisualShapeArray(
        shapeTypes=[g for g, _ in boxes],
        halfExtents=[a.get("halfExtents", [0, 0, 0]) for _, a in boxes],
        radii=[a.get("radius", 0.0) for _, a in boxes],
        lengths=[a.get("length", 0.0) for _, a in boxes],
        rgbaColors=[list(spec.rgba)] * len(boxes),
        visualFramePositions=[a["pos"] for _, a in boxes],
        visualFrameOrientations=[a["quat"] for _, a in boxes],
        **kw,
    )
    return col, vis


_TABLES: dict[int, int] = {}


def forget_table(client: int) -> None:
    """Drop the cached table of ``client`` (call after resetSimulation: its body is gone)."""
    _TABLES.pop(client, None)


def make_table(client: int) -> int:
    """The table (a static box, top face at z = 0); created once per client, returns its id."""
    kw = {"physicsClientId": client}
    body = _TABLES.get(client)
    alive = {p.getBodyUniqueId(i, **kw) for i in range(p.getNumBodies(**kw))}
    if body is not None and body in alive:  # client ids are reused after a disconnect
        try:
            shape = p.getCollisionShapeData(body, -1, **kw)
            if shape and np.allclose(np.array(shape[0][3]) / 2, TABLE_HALF_EXTENTS):
                return body
        except p.error:
            pass
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS, **kw)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS, rgbaColor=TABLE_RGBA,
                              **kw)
    body = p.createMultiBody(0.0, col, vis, basePosition=[0, 0, -TABLE_HALF_EXTENTS[2]], **kw)
    p.changeDynamics(body, -1, lateralFriction=TABLE_MU, **kw)
    _TABLES[client] = body
    return body


@dataclass
class SimObject:
    """A spawned object. `pose()` is ground truth: for the trial judge and metrics only."""

    client: int
    spec: ObjectSpec
    body_id: int
    mount: object | None = None  # FixedMount when spawned with mount="fixed"
    _removed: bool = field(default=False, repr=False)

    def pose(self) -> np.ndarray:
        """Ground-truth [x, y, z, roll, pitch, yaw] of the object frame in the world."""
        pos, quat = p.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)
        return np.array([*pos, *p.getEulerFromQuaternion(quat)])

    def remove(self) -> None:
        if self._removed:
            return
        if self.mount is not None:
            self.mount.remove()
        p.removeBody(self.body_id, physicsClientId=self.client)
        self._removed = True


def _mesh_is_convex(spec: ObjectSpec) -> bool:
    from sim_bridge.object_geometry import is_convex  # trimesh; imports this module

    return is_convex(spec)


def _solid_inertia(spec: ObjectSpec) -> list[float]:
    from sim_bridge.object_geometry import solid_inertia_diagonal

    return solid_inertia_diagonal(spec)


def spawn_object(client: int, spec: ObjectSpec, mount: str = "free",
                 rng: np.random.Generator | None = None) -> SimObject:
    """Create `spec` in the world: "free" resting on the table, or "fixed" in a FixedMount.

    rng seeds the mount's F/T sensor noise (unused for free objects).
    """
    if mount not in ("free", "fixed"):
        raise SpecError(f"mount {mount!r} must be 'free' or 'fixed'")
    kw = {"physicsClientId": client}
    table = make_table(client)
    x, y, z, yaw = spec.pose
    if z is None:
        z = -spec.z_extent()[0]  # lowest point on the table top (z = 0)
    concave = mount == "fixed" and spec.shape == "mesh" and not _mesh_is_convex(spec)
    col, vis = _collision_and_visual(client, spec, concave)
    body = p.createMultiBody(spec.mass, col, vis, basePosition=[x, y, z],
                             baseOrientation=p.getQuaternionFromEuler((0, 0, yaw)), **kw)
    if concave:  # pybullet gives a triangle mesh no inertia: the filled solid's
        p.changeDynamics(body, -1, localInertiaDiagonal=_solid_inertia(spec), **kw)
    # Bullet combines rolling friction as b_obj * mu_table + b_table * mu_obj; the table has
    # none, so the object's coefficient carries the pair's lever arm
    p.changeDynamics(body, -1, lateralFriction=spec.mu,
                     rollingFriction=ROLLING_RESISTANCE_M / TABLE_MU, **kw)
    obj = SimObject(client, spec, body)
    if mount == "fixed":
        obj.mount = FixedMount(client, body, table_id=table, rng=rng,
                               bottom_local_z=spec.z_extent()[0])
    return obj


# ----------------------------------------------------------------------------- fixed mount

PEG_DEPTH_M = 0.02  # assumed: the thesis gives no depth of the square peg (§2.4)
MOUNT_PLATE_HALF = (0.04, 0.04, 0.005)  # m, the sensor's tool plate the object stands on
MOUNT_PLATE_MASS = 0.1  # kg; tared out with the object's weight
PEG_MAX_FORCE_N = 1.0e4  # the peg is rigid: far above any grasp force


class FixedMount:
    """§2.4 mount: a square peg holds the object's planar position and yaw on a 6-axis F/T
    sensor, yet the object can be lifted straight up and out.

    Physics: the sensor is a fixed-base multibody whose one link (the tool plate) sits on the
    sensor through a fixed joint carrying pybullet's joint force/torque sensor. The object
    stands on the plate (real contact: weight, friction) and is tied to it by a prismatic
    constraint along the vertical (the peg: no planar motion, no rotation). Everything the
    object does to the plate (peg reaction + contact) goes through the sensed joint, as in the
    real sensor. When the object's bottom rises more than `peg_depth_m` the peg is out: the
    constraint is removed and the object is free.

    Reading (`read_wrench`): [fx, fy, fz, tx, ty, tz], the load the object puts on the mount
    (push the object towards +x -> fx > 0), in the mount frame (origin at the plate's top
    centre under the object, axes = the object's yaw at spawn, z up), minus the static weight of
    object + plate (tare), through `ForceTorqueSensorModel` (noise, 0.1 N steps, 1 kHz).
    """

    def __init__(self, client: int, object_id: int, table_id: int | None = None,
                 sensor: ForceTorqueSensorModel | None = None,
                 rng: np.random.Generator | None = None, peg_depth_m: float = PEG_DEPTH_M,
                 bottom_local_z: float | None = None):
        self.client = client
        self.object_id = object_id
        self.table_id = table_id
        self.peg_depth_m = _positive("peg_depth_m", float(peg_depth_m), "FixedMount")
        self.sensor = sensor if sensor is not None else ForceTorqueSensorModel(rng=rng)
        kw = {"physicsClientId": client}
        pos, quat = p.getBasePositionAndOrientation(object_id, **kw)
        if bottom_local_z is None:  # fall back to the (slightly padded) AABB
            bottom_local_z = p.getAABB(object_id, -1, **kw)[0][2] - pos[2]
        self._bottom_local = float(bottom_local_z)  # object's bottom in its own frame
        self._rest_bottom_z = pos[2] + self._bottom_local
        yaw = p.getEulerFromQuaternion(quat)[2]
        self.origin = np.array([pos[0], pos[1], self._rest_bottom_z])
        self.yaw = yaw
        self._rot = _rot((0.0, 0.0, yaw))
        self.body_id = self._build_sensor_body()
        self._peg = p.createConstraint(
            self.body_id, 0, object_id, -1, p.JOINT_PRISMATIC, [0, 0, 1],
            [0, 0, 0], [0, 0, self._bottom_local], **kw)
        p.changeConstraint(self._peg, maxForce=PEG_MAX_FORCE_N, **kw)
        if table_id is not None:  # the mount stands in a hole in the table
            p.setCollisionFilterPair(object_id, table_id, -1, -1, 0, **kw)
            for link in (-1, 0):
                p.setCollisionFilterPair(self.body_id, table_id, link, -1, 0, **kw)
        self._tare = self._static_load()
        self._lifted = False

    def _build_sensor_body(self) -> int:
        kw = {"physicsClientId": self.client}
        hx, hy, hz = MOUNT_PLATE_HALF
        base_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, hy, 0.02], **kw)
        # The plate's link frame is its top face centre: the sensor's reporting origin.
        plate_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, hy, hz],
                                           collisionFramePosition=[0, 0, -hz], **kw)
        quat = p.getQuaternionFromEuler((0, 0, self.yaw))
        body = p.createMultiBody(
            0.0, base_col, -1, basePosition=(self.origin - [0, 0, 2 * hz + 0.02]).tolist(),
            baseOrientation=quat, linkMasses=[MOUNT_PLATE_MASS],
            linkCollisionShapeIndices=[plate_col],
            linkVisualShapeIndices=[-1],  # flush with the table top: the camera sees the table
            linkPositions=[[0, 0, 2 * hz + 0.02]], linkOrientations=[[0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, -hz]],
            linkInertialFrameOrientations=[[0, 0, 0, 1]], linkParentIndices=[0],
            linkJointTypes=[p.JOINT_FIXED], linkJointAxis=[[0, 0, 1]], **kw)
        p.enableJointForceTorqueSensor(body, 0, True, **kw)
        return body

    def _gravity(self) -> np.ndarray:
        par = p.getPhysicsEngineParameters(physicsClientId=self.client)
        keys = ("gravityAccelerationX", "gravityAccelerationY", "gravityAccelerationZ")
        return np.array([par.get(k, 0.0) for k in keys])

    def _static_load(self) -> np.ndarray:
        """Load of the resting object + plate on the sensor, mount frame (the tare)."""
        kw = {"physicsClientId": self.client}
        g = self._gravity()
        m_obj = p.getDynamicsInfo(self.object_id, -1, **kw)[0]
        com = np.array(p.getBasePositionAndOrientation(self.object_id, **kw)[0])
        force = (m_obj + MOUNT_PLATE_MASS) * g  # plate COM is under the origin: no torque
        torque = np.cross(com - self.origin, m_obj * g)
        return np.concatenate([self._rot.T @ force, self._rot.T @ torque])

    def true_wrench(self) -> np.ndarray:
        """Noise-free, tared load on the sensor in the mount frame (ground truth)."""
        reaction = np.array(p.getJointState(self.body_id, 0, physicsClientId=self.client)[2])
        # pybullet reports the reaction on the plate's joint in the joint frame; the load the
        # plate puts on the sensor is its negative.
        return -reaction - self._tare

    def update(self) -> None:
        """Release the peg once the object is lifted past it (call after each physics step)."""
        if self._lifted:
            return
        z = p.getBasePositionAndOrientation(self.object_id, physicsClientId=self.client)[0][2]
        if z + self._bottom_local - self._rest_bottom_z > self.peg_depth_m:
            p.removeConstraint(self._peg, physicsClientId=self.client)
            if self.table_id is not None:
                p.setCollisionFilterPair(self.object_id, self.table_id, -1, -1, 1,
                                         physicsClientId=self.client)
            self._lifted = True

    def read_wrench(self) -> np.ndarray:
        """One 1 kHz F/T sample (6,) [fx, fy, fz, tx, ty, tz] N, N*m, mount frame, tared."""
        self.update()
        return self.sensor.measure(self.true_wrench())

    def lifted_out(self) -> bool:
        self.update()
        return self._lifted

    def remove(self) -> None:
        kw = {"physicsClientId": self.client}
        if not self._lifted:
            p.removeConstraint(self._peg, **kw)
            self._lifted = True
        p.removeBody(self.body_id, **kw)
