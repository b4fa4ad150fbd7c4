"""Caller-named files stay inside their configured directory (core.confined_paths), and a map
save never replaces a file that is not a map (map_io.is_map_file)."""

from __future__ import annotations

import os

import pytest

from grasp_nodes.core.confined_paths import ConfinedDir, check_relative_name, first_inside
from grasp_nodes.core.errors import GraspNodesError, PathError
from grasp_nodes.core.space_sweeper import SpaceSweeper
from grasp_nodes.core.space_sweeper.map_io import is_map_file, save_map

pytestmark = pytest.mark.unit


@pytest.fixture
def root(tmp_path):
    (tmp_path / "maps" / "sub").mkdir(parents=True)
    return ConfinedDir.at(tmp_path / "maps", "maps_dir")


def test_plain_relative_names_resolve_inside_the_root(root):
    assert root.resolve("a.npz") == root.root / "a.npz"
    assert root.resolve("sub/b.npz") == root.root / "sub" / "b.npz"
    assert root.resolve("./sub//c.npz") == root.root / "sub" / "c.npz"


@pytest.mark.parametrize("name, needle", [
    ("", "empty"),
    ("   ", "empty"),
    ("/etc/passwd", "absolute"),
    ("//etc/passwd", "absolute"),
    ("~/x.npz", "not expanded"),
    ("../x.npz", "'..'"),
    ("sub/../../x.npz", "'..'"),
    ("sub/..", "'..'"),
    ("a\0.npz", "NUL"),
    ("a\n.npz", "control character"),
    ("sub/", "directory"),
    ("x" * 300 + ".npz", "longer than 255"),
    ("a/" * 600 + "x.npz", "longer than 1024"),
    (None, "string"),
    (b"a.npz", "string"),
])
def test_malformed_names_are_refused_with_a_reason(root, name, needle):
    with pytest.raises(PathError, match=needle):
        root.resolve(name)
    assert isinstance(PathError("x"), GraspNodesError)  # the nodes' handlers catch it


def test_a_symlink_leading_out_is_refused(root, tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "victim.npz").write_bytes(b"precious")
    os.symlink(outside / "victim.npz", root.root / "file_link.npz")
    os.symlink(outside, root.root / "dir_link")
    os.symlink("/etc/passwd", root.root / "passwd.npz")
    for name in ("file_link.npz", "dir_link/victim.npz", "dir_link/new.npz", "passwd.npz"):
        with pytest.raises(PathError, match="leads outside"):
            root.resolve(name)
    assert (outside / "victim.npz").read_bytes() == b"precious"


def test_a_symlink_staying_inside_resolves_to_its_target(root):
    (root.root / "sub" / "real.npz").write_bytes(b"x")
    os.symlink(root.root / "sub" / "real.npz", root.root / "alias.npz")
    assert root.resolve("alias.npz", must_exist=True) == root.root / "sub" / "real.npz"


def test_symlink_loop_suffix_directory_and_missing_file(root):
    os.symlink(root.root / "loop_b.npz", root.root / "loop_a.npz")
    os.symlink(root.root / "loop_a.npz", root.root / "loop_b.npz")
    with pytest.raises(PathError):
        root.resolve("loop_a.npz")
    with pytest.raises(PathError, match=r"must end in \.npz"):
        root.resolve("notes.txt", suffixes=(".npz",))
    assert root.resolve("UPPER.NPZ", suffixes=(".npz",)).name == "UPPER.NPZ"
    with pytest.raises(PathError, match="is a directory"):
        root.resolve("sub")
    with pytest.raises(PathError, match="no file"):
        root.resolve("missing.npz", must_exist=True)


def test_root_must_be_a_directory(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(PathError, match="not a directory"):
        ConfinedDir.at(tmp_path / "file", "maps_dir")
    with pytest.raises(PathError):
        ConfinedDir.at(tmp_path / "missing", "maps_dir")
    with pytest.raises(PathError, match="empty"):
        ConfinedDir.at("", "maps_dir")
    made = ConfinedDir.at(tmp_path / "new" / "maps", "maps_dir", create=True)
    assert made.root.is_dir()


def test_first_inside_searches_the_roots_in_order(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (b / "cube.obj").write_text("v 0 0 0\n")
    roots = [ConfinedDir.at(a, "mesh_dirs"), ConfinedDir.at(b, "mesh_dirs")]
    assert first_inside(roots, "cube.obj", (".obj", ".stl")) == b / "cube.obj"
    (a / "cube.obj").write_text("v 0 0 0\n")
    assert first_inside(roots, "cube.obj") == a / "cube.obj"
    with pytest.raises(PathError, match="no file"):
        first_inside(roots, "other.obj")
    with pytest.raises(PathError, match="absolute"):
        first_inside(roots, "/etc/passwd")
    with pytest.raises(PathError, match="no directory is configured"):
        first_inside([], "cube.obj")
    assert check_relative_name("x/y.obj", "mesh_dirs").parts == ("x", "y.obj")


def test_only_maps_count_as_replaceable(tmp_path):
    sw = SpaceSweeper(2, [-0.1, -0.1], [0.1, 0.1], 0.01)
    save_map(sw, tmp_path / "m.npz")
    assert is_map_file(tmp_path / "m.npz")
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]  # no temporary left behind
    (tmp_path / "text.npz").write_text("root:x:0:0:root:/root:/bin/bash\n")
    import numpy as np

    np.savez(tmp_path / "other.npz", format=np.array("someone.else"))
    np.save(tmp_path / "plain.npy", np.zeros(3))
    for name in ("text.npz", "other.npz", "plain.npy", "missing.npz"):
        assert not is_map_file(tmp_path / name)
    assert not is_map_file(tmp_path)


def test_save_map_does_not_follow_a_planted_temporary_symlink(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    os.symlink(victim, tmp_path / "m.npz.tmp")  # the old fixed temporary name
    save_map(SpaceSweeper(2, [-0.1, -0.1], [0.1, 0.1], 0.01), tmp_path / "m.npz")
    assert victim.read_text() == "precious" and is_map_file(tmp_path / "m.npz")
