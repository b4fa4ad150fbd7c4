"""`grasp map` on a user mesh (#18 part 4): an L-shaped extrusion written to an STL file.

The L is not a primitive and not convex: pybullet would collide a mesh with mass as its convex
hull (the notch filled in), so the fixed-mount object collides as its triangle mesh
(`sim_bridge.objects` docstring); the first test checks that in the physics itself. The
exploration is planned from the mesh's own bounding box (its file origin is a corner, not the
centre) and the map is judged against trimesh's signed distance to the mesh. Ground truth is
used only by these checks (probe = true finger poses; the mesh), never by the map.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
import trimesh

from grasp_nodes.core.space_sweeper import SpaceSweeper
from grasp_nodes.core.space_sweeper.map_io import load_map
from grasp_nodes.experiments.mapping import explore
from sim_bridge.object_geometry import SignedDistance
from sim_bridge.objects import parse_object_spec, spawn_object

from .test_grasp_map import TrueFinger, _contact_nodes, _contacts_csv

pytestmark = [pytest.mark.integration, pytest.mark.long(50)]

RES = 0.002  # coarse nodes to keep the run short (thesis §4.3.4: 1 mm)
ARM, SIDE, HEIGHT = 0.020, 0.060, 0.10  # L: two 20 mm wide arms, 60 x 60 mm outside, 100 mm tall
# the L's outline in its file frame (origin at the outer corner), counter-clockwise
OUTLINE = np.array([(0, 0), (SIDE, 0), (SIDE, ARM), (ARM, ARM), (ARM, SIDE), (0, SIDE)])


def write_l_mesh(path) -> str:
    """The L extruded along z from z = 0, as a binary STL; returns its object spec."""
    fan = np.array([(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 5)])  # vertex 0 sees the whole L
    mesh = trimesh.creation.extrude_triangulation(OUTLINE, fan, HEIGHT)
    assert mesh.is_watertight and not mesh.is_convex
    mesh.export(path)
    return f"mesh:path={path}"


def _face_of(points: np.ndarray) -> np.ndarray:
    """Index of the nearest outline edge for each (x, y)."""
    a, b = OUTLINE, np.roll(OUTLINE, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("pkd,kd->pk", points[:, None] - a, ab) / np.sum(ab**2, 1), 0, 1)
    return np.argmin(np.linalg.norm(points[:, None] - a - t[..., None] * ab, axis=2), axis=1)


def test_fixed_mount_mesh_keeps_its_notch(tmp_path):
    """Physics: a ray into the notch stops at the inner corner on the fixed mount (triangle
    mesh) but on the hull's diagonal for a free body; the mounted body has the solid's
    inertia (pybullet gives a triangle mesh none)."""
    spec = parse_object_spec(write_l_mesh(tmp_path / "l.stl"))
    client = p.connect(p.DIRECT)
    try:
        fixed = spawn_object(client, spec, "fixed")
        free = spawn_object(client, parse_object_spec(f"mesh:path={spec.mesh_path},px=0.3"),
                            "free")
        hits = {}
        for name, obj, ox in (("fixed", fixed, 0.0), ("free", free, 0.3)):
            hit = p.rayTest([ox + 0.05, 0.05, 0.05], [ox, 0.0, 0.05], physicsClientId=client)[0]
            assert hit[0] == obj.body_id
            hits[name] = np.array(hit[3][:2]) - [ox, 0.0]
        assert np.allclose(hits["fixed"], [ARM, ARM], atol=1e-4)  # the inner corner
        assert hits["free"][0] + hits["free"][1] > SIDE + ARM - 1e-3  # the hull: x + y = 80 mm
        inertia = p.getDynamicsInfo(fixed.body_id, -1, physicsClientId=client)[2]
        assert min(inertia) > 0
    finally:
        p.disconnect(client)


def test_l_shaped_mesh_2d(tmp_path):
    spec_text = write_l_mesh(tmp_path / "l.stl")
    truth = TrueFinger(2)
    metrics = explore(spec_text, 2, RES, seed=0, out_dir=tmp_path / "map", probe=truth,
                      params={"n_directions": 6})
    assert metrics["run"]["skill"]["outcome"] == "success"
    # planned from the mesh's bounding box: centred on the L, not on its file origin
    assert np.allclose(metrics["exploration_centre_world"], [SIDE / 2, SIDE / 2, HEIGHT / 2])
    sw = SpaceSweeper(2, metrics["volume_min"], metrics["volume_max"], RES)
    load_map(sw, tmp_path / "map" / "map.npz")
    centres, sizes = _contact_nodes(sw)
    assert len(centres) > 0
    # nothing the finger passed through is CONTACT (a contact cell only touched the surface)
    assert np.all(truth.deepest_inside(centres) <= 0.5 * sizes * math.sqrt(2) + 1e-9)

    rows = _contacts_csv(tmp_path / "map" / "contacts.csv")  # object (= file) frame
    assert len(rows) == len(centres) and np.allclose(rows[:, 2], HEIGHT / 2)
    dist = np.abs(SignedDistance(parse_object_spec(spec_text))(rows[:, :3]))
    node_error = np.maximum(dist - rows[:, 3] / 2, 0.0)  # §4.3.4: minus half the node width
    err = metrics["error"]
    assert err["n_contact_nodes"] == len(rows)
    assert np.isclose(err["max_m"], node_error.max())  # metrics.json: the same trimesh truth
    # every contact node lies within two node sizes of the true surface
    assert np.all(node_error <= 2 * RES), np.column_stack([rows[:, :2], node_error])
    assert err["max_depth_inside_m"] <= RES
    faces = set(_face_of(rows[:, :2]).tolist())
    assert len(faces) >= 2  # approaches from around the L, not one face
    print(f"\nL mesh: {len(rows)} contact nodes on faces {sorted(faces)}, error max "
          f"{err['max_m'] * 1e3:.2f} mm mean {err['mean_m'] * 1e3:.2f} mm (thesis block 0.9 mm "
          f"at 1 mm nodes), deepest inside {err['max_depth_inside_m'] * 1e3:.2f} mm, "
          f"{metrics['counts']['nodes']} nodes at {RES * 1e3:.0f} mm, sets "
          f"{metrics['contact_sets']}, sim {metrics['run']['sim_time_s']:.0f} s")
