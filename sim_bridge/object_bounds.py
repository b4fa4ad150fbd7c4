"""Sane ranges for an object before it enters a scene: size, mass, friction, pose.

A spec arrives from a request on the graph (`/sim/load_scene`), the CLI or a sweep; an absurd
value (`sphere:r=1e9`, a mass in grams typed as kilograms) must be refused with a reason, not
handed to pybullet. `SimWorld.load_scene` calls `check_object_bounds` on the final spec (after
any pose override) before anything in the scene changes.

Where the limits come from (all assumed; the thesis gives no limits, they bracket its objects):
- size: every extent of the object's bounding box in [1 mm, 0.5 m]. The thesis' objects span
  29 mm (allen wrench height, §6.3.1) to ~0.3 m (the 1.5 L bottle lying down, §5.4.2); 0.5 m is
  what fits the arm's reach (|x|, |y| <= 0.6 m, z <= 0.6 m, config/sim.yaml) and the overhead
  camera's view with room for the hand; 1 mm is the thinnest sheet the perception test lays
  on the table and the mapper's finest cells (§4.3.4).
- mass: [1 g, 10 kg]. The heaviest thesis object is the 1.5 kg bottle (§5.4.2), the lightest
  ~0.1 kg (tape roll); the range is an order of magnitude wider on either side, for "too
  heavy" experiments, yet catches grams typed as kilograms.
- friction mu: [0, 2]. Dry friction of everyday materials stays below ~1.5 (rubber on rubber);
  above 2 a contact no longer behaves like friction.
- pose: finite; the object's centre over the table top (|x|, |y| <= its 0.75 m half size), its
  lowest point not below the table top (1 mm tolerance), its centre at most 0.6 m up (the arm's
  z reach); yaw finite.
"""

from __future__ import annotations

import math

import numpy as np

from grasp_nodes.core.errors import SpecError
from sim_bridge.object_spec import mesh_vertices

MIN_EXTENT_M = 0.001
MAX_EXTENT_M = 0.5
MIN_MASS_KG = 0.001
MAX_MASS_KG = 10.0
MU_RANGE = (0.0, 2.0)
TABLE_HALF_XY_M = 0.75  # sim_bridge.objects.TABLE_HALF_EXTENTS
MAX_CENTRE_Z_M = 0.6
TABLE_TOLERANCE_M = 0.001


def _rotation(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _part_box(shape: str, dims: dict, pos, rpy) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) corners of one primitive's bounding box in the object frame."""
    rot = _rotation(rpy)
    if shape == "sphere":
        half = np.full(3, dims["r"])
    elif shape == "box":
        half = np.abs(rot) @ (np.array([dims["x"], dims["y"], dims["z"]]) / 2)
    else:  # cylinder or ring: axis = local z
        radius = dims["r"] if shape == "cylinder" else dims["r_out"]
        axis = rot[:, 2]
        half = np.abs(axis) * dims["h"] / 2 + np.sqrt(np.clip(1 - axis**2, 0, 1)) * radius
    centre = np.asarray(pos, float)
    return centre - half, centre + half


def bounding_box(spec) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) corners of an ObjectSpec's geometry in its own frame (m)."""
    if spec.shape == "mesh":
        verts = mesh_vertices(spec.mesh_path) * spec.mesh_scale
        return verts.min(axis=0), verts.max(axis=0)
    parts = spec.parts or ()
    if not parts:
        boxes = [_part_box(spec.shape, dict(spec.dims), (0, 0, 0), (0, 0, 0))]
    else:
        boxes = [_part_box(pt.shape, dict(pt.dims), pt.pos, pt.rpy) for pt in parts]
    lows, highs = zip(*boxes, strict=True)
    return np.min(lows, axis=0), np.max(highs, axis=0)


def check_object_bounds(spec) -> None:
    """SpecError naming the first value out of range (module docstring); None if sane."""
    name = spec.name or spec.shape
    if spec.shape == "mesh" and not (math.isfinite(spec.mesh_scale) and spec.mesh_scale > 0):
        raise SpecError(f"{name}: mesh scale {spec.mesh_scale} must be positive and finite")
    low, high = bounding_box(spec)
    size = high - low
    if not np.all(np.isfinite(size)) or np.any(size < MIN_EXTENT_M - 1e-12) or np.any(
            size > MAX_EXTENT_M + 1e-12):
        dims = " x ".join(f"{v:.4g}" for v in size)
        raise SpecError(f"{name}: size {dims} m is outside the workspace: every extent must be "
                        f"within [{MIN_EXTENT_M}, {MAX_EXTENT_M}] m")
    if not (math.isfinite(spec.mass) and MIN_MASS_KG <= spec.mass <= MAX_MASS_KG):
        raise SpecError(f"{name}: mass {spec.mass} kg must be within [{MIN_MASS_KG}, "
                        f"{MAX_MASS_KG}] kg")
    lo_mu, hi_mu = MU_RANGE
    if not (math.isfinite(spec.mu) and lo_mu <= spec.mu <= hi_mu):
        raise SpecError(f"{name}: friction mu {spec.mu} must be within [{lo_mu}, {hi_mu}]")
    _check_pose(name, spec.pose, float(low[2]))


def _check_pose(name: str, pose, lowest_z: float) -> None:
    x, y, z, yaw = pose
    values = [x, y, yaw] + ([] if z is None else [z])
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        raise SpecError(f"{name}: pose {pose} must be finite")
    if abs(x) > TABLE_HALF_XY_M or abs(y) > TABLE_HALF_XY_M:
        raise SpecError(f"{name}: position ({x}, {y}) is off the table (|x|, |y| <= "
                        f"{TABLE_HALF_XY_M} m)")
    if z is not None:
        if z + lowest_z < -TABLE_TOLERANCE_M:
            raise SpecError(f"{name}: pz={z} puts the object {-(z + lowest_z) * 1e3:.1f} mm into "
                            "the table (omit pz to rest it on the table)")
        if z > MAX_CENTRE_Z_M:
            raise SpecError(f"{name}: pz={z} is above the arm's reach ({MAX_CENTRE_Z_M} m)")
