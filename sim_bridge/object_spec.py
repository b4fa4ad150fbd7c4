"""Object specs: the spec-string grammar, the named catalog (config/objects.yaml), and the
spec's own geometry (z extent, ring segments, mesh files). No physics: `sim_bridge.objects`
spawns a spec in pybullet, `sim_bridge.object_geometry` builds its true surface (trimesh);
both import this module, which imports neither.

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
"""

from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pybullet as p  # its rotation maths only: the same matrices as the bodies it builds
import yaml

from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import ConfigError, SpecError
from grasp_nodes.core.text_numbers import finite_number
from grasp_nodes.core.yaml_load import safe_load

PRIMITIVE_DIMS = {"box": ("x", "y", "z"), "cylinder": ("r", "h"), "sphere": ("r",)}
PART_DIMS = {**PRIMITIVE_DIMS, "ring": ("r_out", "r_in", "h")}
SHAPES = ("box", "cylinder", "sphere", "mesh", "compound")
POSE_KEYS = ("px", "py", "pz", "yaw")
COMMON_KEYS = ("mass", "mu", *POSE_KEYS)
DEFAULT_MASS = {"box": 0.2, "cylinder": 0.2, "sphere": 0.1, "mesh": 0.2}  # kg, when not given
DEFAULT_MU = 0.5
DEFAULT_RGBA = (0.90, 0.45, 0.10, 1.0)  # orange: far from the table colour (segmentation)
DEFAULT_CATALOG = CONFIG_DIR / "objects.yaml"  # the source tree's, else the installed one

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
            verts = mesh_vertices(self.mesh_path) * self.mesh_scale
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
    return finite_number(text, f"{key} in {spec!r}", SpecError)


def split_keys(body: str, spec: str) -> dict[str, str]:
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


def positive(key: str, value: float, what: str) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise SpecError(f"{key}={value} for {what} must be a positive finite number")
    return value


def _apply_common(base: ObjectSpec, keys: dict[str, str], spec: str) -> ObjectSpec:
    """Apply mass/mu/pose keys (already checked to be allowed) to a spec."""
    vals = {k: _number(k, v, spec) for k, v in keys.items() if k in COMMON_KEYS}
    mass = positive("mass", vals["mass"], spec) if "mass" in vals else base.mass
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
    dims = tuple((k, positive(k, _number(k, keys[k], spec), spec)) for k in needed)
    base = ObjectSpec(name=shape, shape=shape, dims=dims, mass=DEFAULT_MASS[shape])
    return _apply_common(base, keys, spec)


def _parse_mesh(keys: dict[str, str], spec: str, base_dir: Path | None) -> ObjectSpec:
    _reject_unknown(keys, ("path", "scale", *COMMON_KEYS), spec)
    if "path" not in keys or not keys["path"]:
        raise SpecError(f"mesh spec {spec!r} needs path=FILE.obj|FILE.stl")
    path = Path(keys["path"]).expanduser()
    if not path.is_absolute() and base_dir is not None and not path.exists():
        path = base_dir / path
    scale = positive("scale", _number("scale", keys.get("scale", "1"), spec), spec)
    mesh_vertices(str(path))  # validates the file now: a broken mesh must not reach pybullet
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
    keys = split_keys(body, text) if colon else {}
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
            dims[k] = positive(k, _number(k, keys[k], spec), spec)
    out = replace(base, dims=tuple((k, dims[k]) for k in dim_keys) if dim_keys else base.dims)
    if "scale" in keys:
        out = replace(out, mesh_scale=positive("scale", _number("scale", keys["scale"], spec),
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
            keys = split_keys(text, name) if text else {}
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
    dims = tuple((k, positive(k, float(raw[k]), f"{name} part")) for k in needed)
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


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(p.getQuaternionFromEuler(rpy))).reshape(3, 3)


def _part_z_extent(part: Part) -> tuple[float, float]:
    """z range of one part in the object frame (exact for box/cylinder/sphere/ring)."""
    d = dict(part.dims)
    r = rpy_matrix(part.rpy)
    if part.shape == "sphere":
        half = d["r"]
    elif part.shape == "box":
        half = float(np.abs(r[2]) @ np.array([d["x"], d["y"], d["z"]]) / 2)
    else:  # cylinder or ring: axis = local z
        rad = d["r"] if part.shape == "cylinder" else d["r_out"]
        axis_z = r[2, 2]
        half = abs(axis_z) * d["h"] / 2 + math.sqrt(max(0.0, 1 - axis_z**2)) * rad
    return part.pos[2] - half, part.pos[2] + half


def ring_boxes(part: Part) -> list[tuple[list[float], list[float], list[float]]]:
    """A ring as `segments` boxes: (half extents, position, quaternion) in the object frame."""
    d = dict(part.dims)
    n = part.segments
    r_mid = (d["r_out"] + d["r_in"]) / 2
    thick = d["r_out"] - d["r_in"]
    chord = 2 * d["r_out"] * math.tan(math.pi / n)  # tangent-length so segments close the ring
    out = []
    r_part = rpy_matrix(part.rpy)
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


def stl_triangles(path: Path) -> np.ndarray:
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


def mesh_vertices(path: str) -> np.ndarray:
    """Vertices of an .obj/.stl file (file frame, unscaled); validates the file."""
    file = Path(path)
    if not file.is_file():
        raise SpecError(f"mesh file {path} does not exist")
    suffix = file.suffix.lower()
    if suffix == ".obj":
        return _parse_obj_vertices(file)
    if suffix == ".stl":
        tris = stl_triangles(file)
        if len(tris) < 4:
            raise SpecError(f"mesh {path} has {len(tris)} triangles: not a solid")
        return tris.reshape(-1, 3)
    raise SpecError(f"mesh file {path}: only .obj and .stl are supported")
