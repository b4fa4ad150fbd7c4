"""The stand-in interface packages (msg_defs/compat/): ROS interface packages named like the
distro's, kept out of colcon's crawl, and - whichever package this environment imports, ours
or the distro's - with the distro's type hashes, so a node of either interoperates on the
wire."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
COMPAT = ROOT / "msg_defs" / "compat"
# RIHS01 type hashes of ROS 2 Jazzy's own packages (as `ros2 topic info -v` shows them for
# /tf, and control_msgs' GripperCommand as published for Jazzy bindings); a definition that
# differs from upstream in any field name or type changes its hash.
DISTRO_HASHES = {
    ("tf2_msgs", "msg/TFMessage"):
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    ("control_msgs", "msg/GripperCommand"):
        "RIHS01_57eb8f326c9889ca8bb34ead82cc94cc09bf6bc5c3b6c09546dca3a00b589890",
}

pytestmark = pytest.mark.unit


def _share(package: str) -> Path:
    """The package's share directory: from the ament index where one is set up (a sourced ROS
    environment), else the venv prefix the Makefile installs into."""
    from ament_index_python.packages import get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except (OSError, LookupError):  # no AMENT_PREFIX_PATH (the venv) / not in the index
        return Path(sys.prefix) / "share" / package


@pytest.mark.parametrize("name", ["tf2_msgs", "control_msgs"])
def test_stand_ins_are_interface_packages_of_the_distro_name(name):
    from catkin_pkg.package import parse_package

    pkg = parse_package(str(COMPAT / name / "package.xml"))
    assert pkg.name == name and pkg.package_format == 3
    assert pkg.get_build_type() == "ament_cmake"
    assert "rosidl_interface_packages" in {g.name for g in pkg.member_of_groups}
    deps = {d.name for d in parse_package(str(ROOT / "package.xml")).exec_depends}
    assert name in deps  # grasp_nodes declares the distro package


def test_colcon_and_ament_skip_the_stand_ins():
    assert (COMPAT / "COLCON_IGNORE").is_file() and (COMPAT / "AMENT_IGNORE").is_file()


@pytest.mark.parametrize("package, interface", sorted(DISTRO_HASHES))
def test_the_importable_definitions_hash_like_the_distros(package, interface):
    path = _share(package) / f"{interface}.json"
    hashes = {h["type_name"]: h["hash_string"]
              for h in json.loads(path.read_text())["type_hashes"]}
    assert hashes[f"{package}/{interface}"] == DISTRO_HASHES[package, interface]


def test_gripper_command_action_is_importable_with_upstream_fields():
    from control_msgs.action import GripperCommand
    from tf2_msgs.msg import TFMessage

    assert GripperCommand.Goal.get_fields_and_field_types() == {
        "command": "control_msgs/GripperCommand"}
    expected = {"position": "double", "effort": "double", "stalled": "boolean",
                "reached_goal": "boolean"}
    assert GripperCommand.Result.get_fields_and_field_types() == expected
    assert GripperCommand.Feedback.get_fields_and_field_types() == expected
    assert TFMessage.get_fields_and_field_types() == {
        "transforms": "sequence<geometry_msgs/TransformStamped>"}
