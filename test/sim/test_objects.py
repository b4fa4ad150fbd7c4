"""Object specs, the thesis object catalog and spawning in pybullet."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from grasp_nodes.core.errors import ConfigError, SpecError
from sim_bridge.objects import (
    load_object_catalog,
    parse_object_spec,
)

CUBE_V = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
CUBE_F = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]


def _write_obj(path, faces=CUBE_F):
    lines = [f"v {x} {y} {z}" for x, y, z in CUBE_V] + ["f " + " ".join(map(str, f))
                                                         for f in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def _cube_triangles():
    tris = []
    for f in CUBE_F:
        a, b, c, d = (CUBE_V[i - 1] for i in f)
        tris += [(a, b, c), (a, c, d)]
    return tris


def _write_stl_binary(path):
    tris = _cube_triangles()
    data = b"\0" * 80 + struct.pack("<I", len(tris))
    for t in tris:
        data += struct.pack("<12fH", 0, 0, 0, *[c for v in t for c in v], 0)
    path.write_bytes(data)
    return path


def _write_stl_ascii(path):
    out = ["solid cube"]
    for t in _cube_triangles():
        out += ["facet normal 0 0 0", "outer loop"] + [f"vertex {x} {y} {z}" for x, y, z in t]
        out += ["endloop", "endfacet"]
    path.write_text("\n".join([*out, "endsolid cube"]) + "\n")
    return path


# ----------------------------------------------------------------------------- parsing


@pytest.mark.unit
def test_primitives_parse_with_defaults_and_pose():
    box = parse_object_spec("box:x=0.05,y=0.03,z=0.1,mass=0.3,mu=0.7,px=0.1,py=-0.2,yaw=0.5")
    assert box.shape == "box" and box.dims_dict == {"x": 0.05, "y": 0.03, "z": 0.1}
    assert (box.mass, box.mu) == (0.3, 0.7)
    assert box.pose == (0.1, -0.2, None, 0.5)  # z None: rests on the table
    assert box.z_extent() == pytest.approx((-0.05, 0.05))
    cyl = parse_object_spec("cylinder: r=0.02 , h=0.2, pz=0.3")
    assert cyl.dim("r") == 0.02 and cyl.pose[2] == 0.3 and cyl.height_m == pytest.approx(0.2)
    sph = parse_object_spec("sphere:r=0.03")
    assert sph.mass > 0 and sph.z_extent() == pytest.approx((-0.03, 0.03))


@pytest.mark.unit
@pytest.mark.parametrize("spec, match", [
    ("", "empty"),
    ("box:x=0.1,y=0.1", "missing z"),
    ("box:x=0.1,y=0.1,z=0.1,colour=3", "unknown key"),
    ("box:x=0.1,y=0.1,z=nan", "finite"),
    ("box:x=0.1,y=-0.1,z=0.1", "positive"),
    ("sphere:r=0", "positive"),
    ("sphere:r=0.1,mass=0", "positive"),
    ("sphere:r=0.1,mu=-1", "mu"),
    ("sphere:r=abc", "not a number"),
    ("sphere:r=0.1,r=0.2", "twice"),
    ("sphere:r", "key=value"),
    ("box:", "empty field"),
    ("teapot", "unknown object"),
    ("mesh:scale=2", "path"),
    ("mesh:path=/nonexistent/file.obj", "does not exist"),
])
def test_bad_specs_raise_spec_error(spec, match):
    with pytest.raises(SpecError, match=match):
        parse_object_spec(spec)


@pytest.mark.unit
def test_catalog_holds_the_thesis_objects():
    cat = load_object_catalog()
    assert set(cat) >= {"pvc_tube", "wood_block", "tape_roll", "water_bottle", "allen_wrench",
                        "cylinder_107"}
    assert 2 * cat["pvc_tube"].dim("r") == pytest.approx(0.048)  # §2.4
    assert sorted((cat["wood_block"].dim("x"), cat["wood_block"].dim("y"))) == [0.038, 0.089]
    assert cat["wood_block"].dim("x") == 0.089  # wide face normal = object y (palm-facing)
    assert cat["water_bottle"].mass == 1.5  # §5.4.2
    assert 2 * cat["cylinder_107"].dim("r") == pytest.approx(0.107)  # §5.4.4
    for spec in cat.values():
        assert spec.mass > 0 and spec.mu >= 0 and spec.source


@pytest.mark.unit
def test_allen_wrench_bounding_box_is_the_thesis_figure():
    wrench = load_object_catalog()["allen_wrench"]
    lows, highs = [], []
    for part in wrench.parts:
        half = np.array([part.dim("x"), part.dim("y"), part.dim("z")]) / 2
        lows.append(np.array(part.pos) - half)
        highs.append(np.array(part.pos) + half)
    size = np.max(highs, axis=0) - np.min(lows, axis=0)
    assert size == pytest.approx([0.1145, 0.0335, 0.029])  # §6.3.1
    assert np.max(highs, axis=0) == pytest.approx(-np.min(lows, axis=0))  # centred origin
    assert len(wrench.parts) == 2


@pytest.mark.unit
def test_catalog_names_take_overrides():
    tube = parse_object_spec("pvc_tube:mu=0.3,h=0.2,px=0.05")
    assert tube.name == "pvc_tube" and tube.mu == 0.3 and tube.dim("h") == 0.2
    assert tube.dim("r") == 0.024 and tube.pose[0] == 0.05
    with pytest.raises(SpecError, match="unknown key"):
        parse_object_spec("pvc_tube:x=0.1")
    with pytest.raises(SpecError, match="unknown key"):
        parse_object_spec("allen_wrench:h=0.1")
    assert parse_object_spec("allen_wrench:mass=0.3").mass == 0.3


@pytest.mark.unit
def test_bad_catalog_file_raises_config_error(tmp_path):
    bad = tmp_path / "objects.yaml"
    for text in ("objects: [1, 2", "nothing: {}",
                 "objects:\n  thing: {shape: box, x: 0.1, y: 0.1}\n",
                 "objects:\n  thing: {shape: compound, mass: 1, parts: [{shape: cone}]}\n"):
        bad.write_text(text)
        with pytest.raises(ConfigError):
            load_object_catalog(bad)
    with pytest.raises(ConfigError):
        load_object_catalog(tmp_path / "missing.yaml")
    bad.write_text("objects:\n  brick: {shape: box, x: 0.2, y: 0.1, z: 0.05, mass: 2}\n")
    brick = parse_object_spec("brick:mu=0.9", catalog=load_object_catalog(bad))
    assert brick.mass == 2 and brick.mu == 0.9


@pytest.mark.unit
def test_mesh_files_are_validated(tmp_path):
    good = _write_obj(tmp_path / "cube.obj")
    spec = parse_object_spec(f"mesh:path={good},scale=0.04")
    assert spec.shape == "mesh" and spec.z_extent() == pytest.approx((-0.02, 0.02))
    stl_b = parse_object_spec(f"mesh:path={_write_stl_binary(tmp_path / 'b.stl')},scale=0.04")
    stl_a = parse_object_spec(f"mesh:path={_write_stl_ascii(tmp_path / 'a.stl')},scale=0.04")
    assert stl_b.z_extent() == pytest.approx((-0.02, 0.02))
    assert stl_a.z_extent() == pytest.approx((-0.02, 0.02))
    broken = _write_obj(tmp_path / "broken.obj", faces=[(1, 2, 99)])
    garbage = tmp_path / "garbage.stl"
    garbage.write_bytes(b"\x00\xff" * 100)
    truncated = tmp_path / "trunc.stl"
    truncated.write_bytes(_write_stl_binary(tmp_path / "full.stl").read_bytes()[:200])
    ply = tmp_path / "cube.ply"
    ply.write_text("ply\n")
    for path in (broken, garbage, truncated, ply):
        with pytest.raises(SpecError):
            parse_object_spec(f"mesh:path={path}")
    with pytest.raises(SpecError, match="positive"):
        parse_object_spec(f"mesh:path={good},scale=-1")


# ----------------------------------------------------------------------------- spawning


@pytest.fixture
def client():
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        pb.setTimeStep(1e-3, physicsClientId=cid)
        yield cid
    finally:
        pb.disconnect(cid)


def _settle(client, seconds=0.3):
    import pybullet as pb

    for _ in range(int(seconds * 1000)):
        pb.stepSimulation(physicsClientId=client)


@pytest.mark.integration
@pytest.mark.parametrize("name", ["pvc_tube", "wood_block", "tape_roll", "water_bottle",
                                  "allen_wrench", "cylinder_107"])
def test_catalog_objects_rest_on_the_table(client, name):
    from sim_bridge.objects import spawn_object

    spec = parse_object_spec(f"{name}:px=0.1,py=-0.05,yaw=0.3")
    obj = spawn_object(client, spec, "free", np.random.default_rng(0))
    start = obj.pose()
    assert start[2] == pytest.approx(-spec.z_extent()[0])  # placed touching z = 0
    _settle(client)
    end = obj.pose()
    assert np.abs(end[:3] - start[:3]).max() < 2e-3  # rests: neither sinks nor tumbles
    assert abs(end[5] - 0.3) < 0.01 and abs(end[3]) < 0.01 and abs(end[4]) < 0.01


@pytest.mark.integration
@pytest.mark.parametrize("yaw", [0.0, 0.7, 2.916])
def test_a_lying_rod_stays_where_it_lies(client, tmp_path, yaw):
    """Without rolling resistance Bullet's box-cylinder contact rolled a rod lying off the
    table's axes away from rest (31-36 mm in 3 s at yaw 0.7 / 2.9 rad, session 6)."""
    from sim_bridge.objects import spawn_object

    path = tmp_path / "rod.yaml"
    path.write_text("shape: compound\nmass: 0.0164\nmu: 0.87\nparts:\n"
                    "- {shape: cylinder, r: 0.01875, h: 0.108, rpy: [0.0, 1.5707963, 0.0]}\n")
    obj = spawn_object(client, parse_object_spec(f"compound:path={path},yaw={yaw}"), "free")
    start = obj.pose()
    _settle(client, 3.0)
    assert np.linalg.norm(obj.pose()[:2] - start[:2]) < 1e-3


@pytest.mark.integration
def test_a_pushed_sphere_rolls_and_slows_by_its_rolling_resistance(client):
    """Rolling resistance b: a rolling sphere decelerates at (5/7) g b / r, not faster (it
    still rolls when pushed: the fix above must not glue objects to the table)."""
    import pybullet as pb

    from sim_bridge.objects import ROLLING_RESISTANCE_M, spawn_object

    r, v0 = 0.02, 0.2
    obj = spawn_object(client, parse_object_spec(f"sphere:r={r},mass=0.05"), "free")
    _settle(client, 0.2)
    pb.resetBaseVelocity(obj.body_id, [v0, 0, 0], [0, v0 / r, 0], physicsClientId=client)
    _settle(client, 1.0)
    v = pb.getBaseVelocity(obj.body_id, physicsClientId=client)[0][0]
    expected = v0 - 5 / 7 * 9.81 * ROLLING_RESISTANCE_M / r
    assert 0.7 * v0 < v <= expected + 0.01


@pytest.mark.integration
def test_tape_roll_has_a_real_hole(client):
    import pybullet as pb

    from sim_bridge.objects import spawn_object

    obj = spawn_object(client, parse_object_spec("tape_roll"), "free")
    centre = pb.rayTest([0, 0, 0.5], [0, 0, -0.01], physicsClientId=client)[0]
    rim = pb.rayTest([0.048, 0, 0.5], [0.048, 0, -0.01], physicsClientId=client)[0]
    assert centre[0] != obj.body_id  # the ray through the core reaches the table
    assert rim[0] == obj.body_id and rim[3][2] == pytest.approx(0.024, abs=1e-3)


@pytest.mark.integration
def test_meshes_spawn_and_rest(client, tmp_path):
    from sim_bridge.objects import spawn_object

    objs = [spawn_object(client, parse_object_spec(f"mesh:path={path},scale=0.04,px={x}"), "free")
            for x, path in ((0.0, _write_obj(tmp_path / "c.obj")),
                            (0.2, _write_stl_binary(tmp_path / "c.stl")))]
    _settle(client)
    for obj in objs:
        assert obj.pose()[2] == pytest.approx(0.02, abs=2e-3)


@pytest.mark.integration
def test_remove_and_bad_mount(client):
    import pybullet as pb

    from sim_bridge.objects import make_table, spawn_object

    table = make_table(client)
    assert make_table(client) == table  # one table per client
    n = pb.getNumBodies(physicsClientId=client)
    obj = spawn_object(client, parse_object_spec("sphere:r=0.03,pz=0.2"), "free")
    assert obj.pose()[2] == pytest.approx(0.2)
    assert pb.getNumBodies(physicsClientId=client) == n + 1
    obj.remove()
    obj.remove()  # idempotent
    assert pb.getNumBodies(physicsClientId=client) == n
    with pytest.raises(SpecError, match="mount"):
        spawn_object(client, parse_object_spec("sphere:r=0.03"), "glued")
    assert math.isfinite(parse_object_spec("sphere:r=0.03").height_m)
