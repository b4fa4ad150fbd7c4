"""`grasp urdf HAND`: the URDF of a hand on its arm, parsed by yourdfpy (issue #14 part 3)."""

from __future__ import annotations

import pytest
import yourdfpy

from grasp_nodes.cli.main import main

pytestmark = pytest.mark.unit


def test_urdf_written_parses_with_the_hands_joints(tmp_path, capsys):
    out = tmp_path / "ihy.urdf"
    assert main(["urdf", "ihy_stiff", "--arm", "ideal", "--mounting", "side",
                 "--out", str(out)]) == 0
    urdf = yourdfpy.URDF.load(str(out), load_meshes=False, build_collision_scene_graph=False)
    assert urdf.robot.name == "ihy_stiff_on_ideal"
    assert urdf.joint_map["f0_distal_flex"].type == "fixed"  # stiff: the flexure is locked
    assert urdf.joint_map["f0_preshape"].type == "revolute"
    assert main(["urdf", "sdm"]) == 0
    assert capsys.readouterr().out.startswith('<?xml version="1.0"?>\n<robot name="sdm_on_wam">')


def test_unknown_hand_is_one_line_and_exit_2(capsys):
    assert main(["urdf", "no_such_hand"]) == 2
    err = capsys.readouterr().err
    assert "unknown hand 'no_such_hand'" in err and "Traceback" not in err
