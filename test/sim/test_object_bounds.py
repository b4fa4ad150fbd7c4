"""Object specs are bounded before they reach pybullet (sim_bridge.object_bounds), and file
names in specs from the graph stay inside mesh_dirs (sim_bridge.spec_paths)."""

from __future__ import annotations

import os

import pytest

from grasp_nodes.core.confined_paths import ConfinedDir
from grasp_nodes.core.errors import SpecError
from sim_bridge.object_bounds import bounding_box, check_object_bounds
from sim_bridge.objects import load_object_catalog, parse_object_spec
from sim_bridge.spec_paths import MAX_SPEC_CHARS, confine_spec_paths, spec_roots

CUBE_OBJ = "\n".join([f"v {x} {y} {z}" for x in (-0.5, 0.5) for y in (-0.5, 0.5)
                      for z in (-0.5, 0.5)] + ["f 1 3 4 2", "f 5 6 8 7", "f 1 2 6 5",
                                               "f 3 7 8 4", "f 1 5 7 3", "f 2 4 8 6"]) + "\n"


def bounded(spec: str) -> None:
    check_object_bounds(parse_object_spec(spec))


@pytest.mark.unit
@pytest.mark.parametrize("spec, needle", [
    ("sphere:r=1e9", "outside the workspace"),
    ("sphere:r=0.3", "outside the workspace"),  # 0.6 m across
    ("box:x=0.6,y=0.05,z=0.05", "outside the workspace"),
    ("box:x=0.0005,y=0.05,z=0.05", "outside the workspace"),
    ("cylinder:r=0.01,h=2", "outside the workspace"),
    ("pvc_tube:h=0.7", "outside the workspace"),
    ("sphere:r=0.03,mass=50", "mass"),
    ("sphere:r=0.03,mass=0.0001", "mass"),
    ("sphere:r=0.03,mass=1e300", "mass"),
    ("sphere:r=0.03,mu=2.5", "friction"),
    ("sphere:r=0.03,px=0.8", "off the table"),
    ("sphere:r=0.03,py=-1e6", "off the table"),
    ("sphere:r=0.03,pz=0.01", "into the table"),
    ("sphere:r=0.03,pz=0.7", "arm's reach"),
])
def test_out_of_range_objects_are_refused_with_the_reason(spec, needle):
    with pytest.raises(SpecError, match=needle):
        bounded(spec)


@pytest.mark.unit
@pytest.mark.parametrize("spec", [
    "box:x=0.05,y=0.05,z=0.001",  # the perception test's flat sheet: 1 mm is allowed
    "sphere:r=0.25", "sphere:r=0.03,mass=0.001,mu=0", "sphere:r=0.03,mass=10,mu=2",
    "sphere:r=0.03,px=0.75,py=-0.75,yaw=12.0", "sphere:r=0.03,pz=0.03", "sphere:r=0.03,pz=0.6",
])
def test_objects_at_the_limits_are_accepted(spec):
    bounded(spec)


@pytest.mark.unit
def test_every_catalog_object_is_within_bounds():
    for spec in load_object_catalog().values():
        check_object_bounds(spec)
    wrench = load_object_catalog()["allen_wrench"]
    low, high = bounding_box(wrench)
    assert list(high - low) == pytest.approx([0.1145, 0.0335, 0.029])  # §6.3.1


@pytest.mark.unit
def test_mesh_scale_sets_the_size_that_is_checked(tmp_path):
    (tmp_path / "cube.obj").write_text(CUBE_OBJ)  # a 1 m cube in its file
    with pytest.raises(SpecError, match="outside the workspace"):
        bounded(f"mesh:path={tmp_path / 'cube.obj'}")
    bounded(f"mesh:path={tmp_path / 'cube.obj'},scale=0.04")
    with pytest.raises(SpecError, match="outside the workspace"):
        bounded(f"mesh:path={tmp_path / 'cube.obj'},scale=1e-4")


@pytest.fixture
def mesh_dirs(tmp_path):
    meshes, outside = tmp_path / "meshes", tmp_path / "outside"
    meshes.mkdir()
    outside.mkdir()
    (meshes / "cube.obj").write_text(CUBE_OBJ)
    (outside / "secret.obj").write_text(CUBE_OBJ)
    os.symlink(outside / "secret.obj", meshes / "link.obj")
    return [ConfinedDir.at(meshes, "mesh_dirs")]


@pytest.mark.unit
def test_spec_file_names_resolve_inside_mesh_dirs(mesh_dirs):
    root = mesh_dirs[0].root
    out = confine_spec_paths("mesh:path=cube.obj,scale=0.04,px=0.1", mesh_dirs)
    assert out == f"mesh:path={root / 'cube.obj'},scale=0.04,px=0.1"
    assert parse_object_spec(out).mesh_path == str(root / "cube.obj")
    for spec in ("sphere:r=0.03", "allen_wrench", "pvc_tube:mu=0.3", "none", "mesh:scale=2"):
        assert confine_spec_paths(spec, mesh_dirs) == spec  # no file named: unchanged


@pytest.mark.unit
@pytest.mark.parametrize("spec, needle", [
    ("mesh:path=/etc/passwd", "absolute"),
    ("mesh:path=../outside/secret.obj", "'..'"),
    ("mesh:path=link.obj", "leads outside"),
    ("mesh:path=missing.obj", "no file"),
    ("mesh:path=cube.ply", "must end in"),
    ("compound:path=/etc/shadow.yaml", "absolute"),
    ("mesh:path=", "empty"),
    ("mesh:path=cube.obj,path=x.obj", "twice"),
    ("mesh:" + "x" * MAX_SPEC_CHARS, "longer than"),
])
def test_spec_file_names_outside_mesh_dirs_are_refused(mesh_dirs, spec, needle):
    with pytest.raises(SpecError, match=needle):
        confine_spec_paths(spec, mesh_dirs)


@pytest.mark.unit
def test_mesh_dirs_that_do_not_exist_are_skipped(tmp_path):
    roots, skipped = spec_roots([str(tmp_path), "", str(tmp_path / "missing")])
    assert [r.root for r in roots] == [tmp_path.resolve()] and len(skipped) == 1
    with pytest.raises(SpecError, match="no directory is configured"):
        confine_spec_paths("mesh:path=cube.obj", [])


@pytest.mark.integration
def test_a_refused_scene_leaves_the_running_scene_untouched():
    from sim_bridge.world import SimWorld

    with SimWorld() as world:
        world.load_scene("ihy", "allen_wrench", "free")
        before = (world.scene, world.obj.body_id, world.obj.pose().tolist())
        for spec, pose in (("sphere:r=1e9", None), ("sphere:r=0.03,mass=1e4", None),
                           ("allen_wrench", (5.0, 0.0, 0.0))):
            with pytest.raises(SpecError):
                world.load_scene("ihy", spec, "free", object_pose=pose)
            assert (world.scene, world.obj.body_id, world.obj.pose().tolist()) == before
