"""/space_sweeper/save_map and load_map stay inside maps_dir: absolute paths, `..`, symlinks
leading out and files that are not maps are refused, and nothing is written outside."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import launch_fixtures
import pytest
from grasp_interfaces.srv import MapFile

from grasp_nodes.launch import GraphSpec, NodeSpec

pytestmark = pytest.mark.integration

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_graph = launch_fixtures.start_graph

CONFIG = launch_fixtures.TEST_DIR.parent / "config" / "space_sweeper.yaml"


def tree(root: Path) -> dict[str, str]:
    """Every file under root (symlinks not followed) with a hash of its content."""
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        for name in files:
            path = Path(dirpath) / name
            if path.is_symlink():
                out[str(path)] = "-> " + os.readlink(path)
            else:
                out[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def test_map_files_stay_inside_maps_dir(start_graph, ros_probe, tmp_path):
    maps, outside = tmp_path / "maps", tmp_path / "outside"
    maps.mkdir()
    outside.mkdir()
    passwd = outside / "passwd"  # stands for /etc/passwd: a file the node's user may write
    passwd.write_text("root:x:0:0:root:/root:/bin/bash\n")
    (outside / "victim.npz").write_bytes(b"not a map")
    os.symlink(outside, maps / "escape")
    os.symlink(outside / "victim.npz", maps / "victim_link.npz")
    (maps / "notes.npz").write_text("my notes, not a map")
    start_graph(GraphSpec(nodes=(NodeSpec(
        "space_sweeper", "grasp_nodes.nodes.space_sweeper_node:main", param_files=(CONFIG,),
        parameters={"maps_dir": str(maps)},
        wait_services=("~/save_map", "~/load_map")),)))
    before = tree(tmp_path)

    def call(service: str, path: str) -> MapFile.Response:
        resp = ros_probe.call(MapFile, f"/space_sweeper/{service}", MapFile.Request(path=path))
        assert resp is not None, f"{service} {path!r} was not answered"
        return resp

    refused = {
        str(passwd): "absolute",
        str(outside / "new.npz"): "absolute",
        f"{tmp_path}/../x.npz": "absolute",
        "../x.npz": "'..'",
        "../outside/passwd": "'..'",
        "sub/../../outside/new.npz": "'..'",
        "escape/new.npz": "leads outside",
        "escape/victim.npz": "leads outside",
        "victim_link.npz": "leads outside",
        "notes.npz": "not a space-sweeper map",
        "": "empty",
        "map.txt": "must end in .npz",
        "nodir/map.npz": "no directory",
    }
    for path, needle in refused.items():
        resp = call("save_map", path)
        assert not resp.success and needle in resp.message, (path, resp.message)
    for path in (str(passwd), "../x.npz", "escape/victim.npz", "victim_link.npz"):
        resp = call("load_map", path)
        assert not resp.success and "load failed" in resp.message, (path, resp.message)
    assert tree(tmp_path) == before  # nothing written, replaced or created anywhere

    ok = call("save_map", "good.npz")
    assert ok.success, ok.message
    assert call("save_map", "good.npz").success  # a map may be replaced by a map
    assert call("load_map", "good.npz").success
    after = tree(tmp_path)
    assert set(after) - set(before) == {str(maps / "good.npz")}
    assert {k: v for k, v in after.items() if k in before} == before
