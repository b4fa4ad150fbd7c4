"""True object surfaces as trimesh meshes and their signed distance (map ground truth, §4.3.4),
checked against closed-form distances of the same shapes."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
import trimesh
from core.sweep_harness import box_sdf, cylinder_sdf, polygon_sdf

from grasp_nodes.core.errors import SpecError
from grasp_nodes.experiments.mapping import object_placement, truth_sdf, world_to_object
from sim_bridge.object_geometry import (
    FACET_TOL_M,
    SignedDistance,
    cylinder_sections,
    footprint,
    icosphere_subdivisions,
    true_surface,
)
from sim_bridge.objects import parse_object_spec

pytestmark = pytest.mark.unit

RNG_SEED = 3


def _points(n: int, half: float, seed: int = RNG_SEED) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-half, half, (n, 3))


def _sphere_sdf(r: float):
    return lambda q: np.linalg.norm(q, axis=1) - r


def _part_frame_sdf(sdf, pos, rpy):
    """A closed-form SDF of a part placed at pos/rpy (points taken into the part frame)."""
    R = np.array(p.getMatrixFromQuaternion(p.getQuaternionFromEuler(rpy))).reshape(3, 3)
    return lambda q: sdf((q - np.asarray(pos)) @ R)


@pytest.mark.parametrize("spec, exact, tol", [
    ("box:x=0.06,y=0.04,z=0.15", box_sdf([0, 0, 0], [0.03, 0.02, 0.075]), 1e-12),
    ("cylinder:r=0.025,h=0.15", cylinder_sdf([0, 0, 0], 0.025, 0.075), FACET_TOL_M),
    ("sphere:r=0.03", _sphere_sdf(0.03), FACET_TOL_M),
])
def test_primitives_agree_with_closed_form(spec, exact, tol):
    sd = SignedDistance(parse_object_spec(spec))
    q = _points(200, 0.09)
    got, want = sd(q), exact(q)
    # faceted round shapes: vertices on the true surface, faces at most `tol` inside it
    assert np.max(np.abs(got - want)) <= tol + 1e-12
    inside = want < -tol
    assert inside.any() and np.all(got[inside] < 0)  # sign: negative inside
    assert np.all(got[want > tol] > 0)


def test_compound_with_rotated_parts_is_min_over_parts():
    """water_bottle: three cylinders turned onto their side (the old hand-written SDF refused
    rotated parts)."""
    spec = parse_object_spec("water_bottle")
    parts = [_part_frame_sdf(cylinder_sdf([0, 0, 0], pt.dim("r"), pt.dim("h") / 2), pt.pos,
                             pt.rpy) for pt in spec.parts]
    q = _points(400, 0.16) * [1, 0.4, 0.4]
    want = np.min([f(q) for f in parts], axis=0)
    assert np.max(np.abs(SignedDistance(spec)(q) - want)) <= FACET_TOL_M + 1e-12
    assert (want < 0).sum() > 20


def test_l_shaped_compound_is_exact():
    spec = parse_object_spec("allen_wrench")
    parts = [box_sdf(pt.pos, 0.5 * np.array([pt.dim("x"), pt.dim("y"), pt.dim("z")]))
             for pt in spec.parts]
    q = _points(400, 0.07)
    want = np.min([f(q) for f in parts], axis=0)
    assert np.max(np.abs(SignedDistance(spec)(q) - want)) < 1e-12


def test_ring_is_its_collision_boxes():
    """tape_roll: the surface is the ring's boxes (what pybullet collides with): the hole's
    centre is r_in from the inner faces, the wall's middle is inside by half its thickness."""
    spec = parse_object_spec("tape_roll")
    (ring,) = spec.parts
    r_in, r_out, h = ring.dim("r_in"), ring.dim("r_out"), ring.dim("h")
    sd = SignedDistance(spec)
    mid = 0.5 * (r_in + r_out)
    got = sd(np.array([[0, 0, 0], [mid, 0, 0], [0, 0, h / 2 + 0.01]]))
    assert got[0] == pytest.approx(r_in, abs=1e-12)
    assert got[1] == pytest.approx(-min(r_out - r_in, h) / 2, abs=1e-12)
    # above the hole: nearest surface is the inner top edge of the ring
    assert got[2] == pytest.approx(math.hypot(r_in, 0.01), abs=1e-12)


def _hex_prism(radius: float, height: float) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, height=height, sections=6)


@pytest.mark.parametrize("suffix", ["obj", "stl"])
def test_mesh_file_with_scale(tmp_path, suffix):
    """A hexagonal prism written by trimesh, loaded at scale 2: distances in the side planes
    follow the scaled hexagon's outline."""
    prism = _hex_prism(0.02, 0.05)
    prism.apply_translation([0.01, 0.0, 0.025])  # the file frame need not be the centre
    path = tmp_path / f"hex.{suffix}"
    prism.export(path)
    spec = parse_object_spec(f"mesh:path={path},scale=2")
    v = 2 * prism.vertices
    hexagon = v[(v[:, 2] < 1e-9) & (np.hypot(v[:, 0] - 0.02, v[:, 1]) > 1e-9)][:, :2]
    order = np.argsort(np.arctan2(hexagon[:, 1], hexagon[:, 0] - 0.02))
    outline = polygon_sdf(hexagon[order])
    q = _points(300, 0.06) * [1, 1, 0] + [0.02, 0, 0.05]  # mid-height plane of the scaled prism
    want = outline(q[:, :2])
    near_side = np.abs(want) < 0.04  # the top/bottom faces are 50 mm away: sides are nearest
    got = SignedDistance(spec)(q)
    assert np.max(np.abs(got - want)[near_side]) < 1e-6  # trimesh closest point: ~0.3 µm
    fp = footprint(spec)
    assert np.allclose(fp.bounds, [[-0.02, -0.04 * math.cos(math.pi / 6), 0.0],
                                   [0.06, 0.04 * math.cos(math.pi / 6), 0.1]])
    assert fp.radius_xy == pytest.approx(0.04)


def test_open_mesh_has_no_signed_distance(tmp_path):
    box = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])  # one face missing
    path = tmp_path / "open.obj"
    open_box.export(path)
    spec = parse_object_spec(f"mesh:path={path}")
    with pytest.raises(SpecError, match="not watertight"):
        SignedDistance(spec)
    assert np.allclose(true_surface(spec).bounds, [[-0.02] * 3, [0.02] * 3])  # extent still


def test_bad_query_points_are_refused():
    sd = SignedDistance(parse_object_spec("box:x=0.04,y=0.04,z=0.04"))
    with pytest.raises(SpecError, match="finite"):
        sd(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(SpecError, match=r"\(n, 3\)"):
        sd(np.zeros((2, 2)))


def test_faceting_meets_its_tolerance():
    for r in (0.005, 0.025, 0.06):
        n = cylinder_sections(r)
        assert n % 4 == 0 and r * (1 - math.cos(math.pi / n)) <= FACET_TOL_M
        m = trimesh.creation.icosphere(icosphere_subdivisions(r), radius=r)
        assert r - np.linalg.norm(m.triangles_center, axis=1).min() <= FACET_TOL_M or (
            icosphere_subdivisions(r) == 5)


@pytest.mark.parametrize("spec, radius", [
    ("box:x=0.06,y=0.04,z=0.15", math.hypot(0.03, 0.02)),
    ("cylinder:r=0.025,h=0.15", 0.025),
    ("u_channel", math.hypot(0.035, 0.025)),
])
def test_exploration_extent_from_the_geometry(spec, radius):
    place = object_placement(parse_object_spec(spec))
    assert place.radius == pytest.approx(radius, abs=1e-12)
    assert np.allclose(place.target, place.origin)  # these are centred on their bounding box


def test_placement_and_truth_of_an_offset_mesh(tmp_path):
    """A mesh whose file origin is at a corner, placed with px/py/yaw: the exploration target is
    its bounding-box centre in the world, and the ground truth follows the spec's pose."""
    box = trimesh.creation.box(extents=(0.04, 0.02, 0.03))
    box.apply_translation([0.02, 0.01, 0.015])  # origin at the lower corner
    path = tmp_path / "corner.stl"
    box.export(path)
    yaw = 0.5
    spec = parse_object_spec(f"mesh:path={path},px=0.1,py=-0.05,yaw={yaw}")
    place = object_placement(spec)
    c, s = math.cos(yaw), math.sin(yaw)
    assert np.allclose(place.origin, [0.1, -0.05, 0.0])
    assert np.allclose(place.target, [0.1 + c * 0.02 - s * 0.01, -0.05 + s * 0.02 + c * 0.01,
                                      0.015])
    assert place.top == pytest.approx(0.03)
    sdf = truth_sdf(spec, world_to_object(place.origin, yaw), 2, 0.015)
    # the box's +x face centre in the world, and 3 mm outside / inside it
    n = np.array([c, s])
    face = place.target[:2] + 0.02 * n
    got = sdf(np.array([face + 0.003 * n, face - 0.003 * n]))
    assert np.allclose(got, [0.003, -0.003], atol=1e-12)


def test_any_compound_from_a_file(tmp_path):
    """A compound of the user's own (compound:path=FILE.yaml) with a part turned 30° about z
    and one tilted: extent and signed distance follow the parts as placed."""
    a = math.radians(30)
    path = tmp_path / "bracket.yaml"
    path.write_text(
        "shape: compound\nmass: 0.2\nparts:\n"
        f"  - {{shape: box, x: 0.06, y: 0.01, z: 0.04, pos: [0, 0, 0], rpy: [0, 0, {a}]}}\n"
        "  - {shape: cylinder, r: 0.005, h: 0.03, pos: [0, 0, 0.03], rpy: [1.5707963, 0, 0]}\n")
    spec = parse_object_spec(f"compound:path={path}")
    corners = np.array([[sx * 0.03, sy * 0.005] for sx in (-1, 1) for sy in (-1, 1)])
    turned = corners @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    fp = footprint(spec)
    assert fp.radius_xy == pytest.approx(np.linalg.norm(turned, axis=1).max(), abs=1e-9)
    normal = np.array([-math.sin(a), math.cos(a), 0.0])  # the turned box's +y face
    got = SignedDistance(spec)(np.array([0.007 * normal, 0.002 * normal]))
    assert np.allclose(got, [0.002, -0.003], atol=1e-12)
