"""The true surface of a test object as trimesh meshes, and its signed distance (ground truth).

For reports only (map error, §4.3.4; exploration extent): what the simulator collides with, in
the object frame (`sim_bridge.object_spec` docstring), built with trimesh:

- box / cylinder / sphere: `trimesh.creation` primitives. Round ones are faceted with their
  vertices on the true surface, finely enough that no face lies more than `tol_m` inside it.
- compound: one watertight mesh per part, placed with the part's pos/rpy; a ring part is its
  `segments` boxes, exactly the collision geometry pybullet gets (`object_spec.ring_boxes`).
- mesh: the file loaded by trimesh (vertices merged, so an STL triangle soup closes), scaled.

Signed distance (negative inside, the opposite of trimesh's sign) is
`trimesh.proximity.ProximityQuery.signed_distance` per part, the minimum over parts: exact
outside any union; inside overlapping parts it is the deepest part's value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p
import trimesh

from grasp_nodes.core.errors import SpecError
from sim_bridge.object_spec import ObjectSpec, Part, ring_boxes

FACET_TOL_M = 5e-5  # faceting of round primitives: 5 % of the thesis' 1 mm node (§4.3.4)
MAX_ICOSPHERE_SUBDIVISIONS = 5  # 20480 faces; trimesh's inside test (no embree) slows ~15x
# from 4 to 5 subdivisions, so finer is not worth it
ICOSPHERE_DEPTH_K3 = 0.004528  # deepest face centre of a unit icosphere, 3 subdivisions
# (each further subdivision divides it by ~4)


def _frame(pos, quat) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
    T[:3, 3] = pos
    return T


def cylinder_sections(radius: float, tol_m: float = FACET_TOL_M) -> int:
    """Sides of a polygon inscribed in a circle of `radius` whose sides lie <= tol_m inside; a
    multiple of 4, so the polygon's bounding box is centred on the axis."""
    if radius <= tol_m:
        return 8
    return max(8, 4 * math.ceil(math.pi / math.acos(1.0 - tol_m / radius) / 4))


def icosphere_subdivisions(radius: float, tol_m: float = FACET_TOL_M) -> int:
    """Subdivisions of an icosphere of `radius` whose faces lie <= tol_m inside the sphere."""
    k = 3
    while k < MAX_ICOSPHERE_SUBDIVISIONS and radius * ICOSPHERE_DEPTH_K3 / 4 ** (k - 3) > tol_m:
        k += 1
    return k


def _part_meshes(part: Part, tol_m: float) -> list[trimesh.Trimesh]:
    """Watertight meshes of one primitive part, in the object frame."""
    d = dict(part.dims)
    T = _frame(part.pos, p.getQuaternionFromEuler(part.rpy))
    if part.shape == "box":
        return [trimesh.creation.box(extents=(d["x"], d["y"], d["z"]), transform=T)]
    if part.shape == "cylinder":
        return [trimesh.creation.cylinder(radius=d["r"], height=d["h"], transform=T,
                                          sections=cylinder_sections(d["r"], tol_m))]
    if part.shape == "sphere":
        m = trimesh.creation.icosphere(icosphere_subdivisions(d["r"], tol_m), radius=d["r"])
        return [m.apply_transform(T)]
    if part.shape == "ring":  # the boxes pybullet collides with, not an ideal annulus
        return [trimesh.creation.box(extents=2 * np.asarray(half), transform=_frame(pos, q))
                for half, pos, q in ring_boxes(part)]
    raise SpecError(f"no surface for part shape {part.shape!r}")


def _file_mesh(spec: ObjectSpec) -> trimesh.Trimesh:
    try:
        mesh = trimesh.load(spec.mesh_path, force="mesh")
    except Exception as exc:  # trimesh raises many types for a bad file
        raise SpecError(f"trimesh cannot load mesh {spec.mesh_path}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SpecError(f"mesh {spec.mesh_path} holds no triangles")
    return mesh.apply_scale(spec.mesh_scale)


def surface_parts(spec: ObjectSpec, tol_m: float = FACET_TOL_M) -> list[trimesh.Trimesh]:
    """The object's surface as one mesh per solid part, in the object frame."""
    if spec.shape == "mesh":
        return [_file_mesh(spec)]
    parts = spec.parts or (Part(spec.shape, spec.dims),)
    return [m for part in parts for m in _part_meshes(part, tol_m)]


def true_surface(spec: ObjectSpec, tol_m: float = FACET_TOL_M) -> trimesh.Trimesh:
    """The whole surface as one mesh (parts concatenated: overlaps keep inner faces, so use it
    for extents and unsigned distance, `SignedDistance` for inside/outside)."""
    return trimesh.util.concatenate(surface_parts(spec, tol_m))


@dataclass(frozen=True)
class Footprint:
    """Extent of an object in its own frame, from its true surface."""

    bounds: np.ndarray  # (2, 3) min, max corner
    radius_xy: float  # farthest surface point from the bounds' centre, in the xy plane

    @property
    def centre(self) -> np.ndarray:
        return self.bounds.mean(axis=0)


def footprint(spec: ObjectSpec) -> Footprint:
    verts = np.asarray(true_surface(spec).vertices)
    bounds = np.array([verts.min(axis=0), verts.max(axis=0)])
    centre = bounds.mean(axis=0)
    return Footprint(bounds, float(np.linalg.norm(verts[:, :2] - centre[:2], axis=1).max()))


class SignedDistance:
    """Signed distance to the object's true surface, object frame, metres, negative inside."""

    def __init__(self, spec: ObjectSpec, tol_m: float = FACET_TOL_M) -> None:
        parts = surface_parts(spec, tol_m)
        for mesh in parts:
            if not mesh.is_watertight:
                raise SpecError(f"{spec.name}: the surface is not closed (not watertight), so "
                                "inside and outside are undefined: no signed distance")
        self._queries = [trimesh.proximity.ProximityQuery(m) for m in parts]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(np.asarray(points, float))
        if q.ndim != 2 or q.shape[1] != 3 or not np.all(np.isfinite(q)):
            raise SpecError(f"signed distance needs finite (n, 3) points, got shape {q.shape}")
        # trimesh: positive inside; here negative inside (the SDF convention of the mapper)
        return np.min([-pq.signed_distance(q) for pq in self._queries], axis=0)


def is_convex(spec: ObjectSpec) -> bool:
    """Whether the object's surface is one convex solid (pybullet's convex hull of it is exact)."""
    parts = surface_parts(spec)
    return len(parts) == 1 and bool(parts[0].is_convex)


def solid_inertia_diagonal(spec: ObjectSpec) -> list[float]:
    """Diagonal of the inertia tensor (kg m^2, about the centre of mass, object-frame axes) of
    the closed mesh filled uniformly to `spec.mass` (products of inertia dropped: pybullet's
    inertial frame stays the body frame)."""
    (mesh,) = surface_parts(spec)
    if not mesh.is_watertight or mesh.volume <= 0:
        raise SpecError(f"{spec.name}: mesh is not a closed solid: no inertia")
    mesh.density = spec.mass / mesh.volume
    return [float(v) for v in np.diag(mesh.moment_inertia)]
