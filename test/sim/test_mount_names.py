"""The mounts are one list (grasp_nodes.core.mounts): the simulator, the sim_bridge node's
parameter, config/graph.yaml's launch argument and the CLIs' --mount all name the same three
(free, fixed, seated), and each refuses an unknown one with the list in its message."""

from __future__ import annotations

import pytest
import yaml

from grasp_nodes.cli.main import main
from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import SpecError
from grasp_nodes.core.mounts import MOUNTS, check_mount

LISTED = "free, fixed, seated"


@pytest.mark.unit
def test_every_place_that_names_a_mount_reads_the_one_list():
    from sim_bridge import objects
    from sim_bridge.node import PARAMS

    assert MOUNTS == ("free", "fixed", "seated")
    assert objects.MOUNTS is MOUNTS
    assert PARAMS["mount"].choices == MOUNTS
    # a YAML file cannot import the list: held to it here
    graph = yaml.safe_load((CONFIG_DIR / "graph.yaml").read_text())
    assert tuple(graph["arguments"]["mount"]["choices"]) == MOUNTS
    assert check_mount("seated") == "seated"
    with pytest.raises(SpecError, match=f"unknown mount 'glued'; mounts: {LISTED}"):
        check_mount("glued")


@pytest.mark.unit
@pytest.mark.parametrize("argv", [
    ["trial", "feed_forward_grasp", "--object", "pvc_tube"],
    ["sweep", "feed_forward_grasp", "--object", "pvc_tube", "--x", "0:10:10", "--out", "x"],
])
def test_the_clis_refuse_an_unknown_mount_and_offer_seated(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--mount", "glued"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'glued'" in err and "seated" in err


@pytest.mark.integration
def test_load_scene_builds_the_seated_mount_and_refuses_an_unknown_one():
    from sim_bridge.world import SimConfig, SimWorld

    with SimWorld(SimConfig.from_yaml()) as world:
        world.load_scene("sdm", "pvc_tube", "seated", seed=4)
        mount = world.obj.mount
        assert mount is not None and not mount.peg  # the F/T plate, no peg
        assert world.scene.mount == "seated" and not mount.dislodged()
        assert "mount" in world.scene_frames()  # the plate's F/T frame, as for the peg
        body, scene = world.obj.body_id, world.scene
        with pytest.raises(SpecError, match=f"unknown mount 'glued'; mounts: {LISTED}"):
            world.load_scene("sdm", "pvc_tube", "glued", seed=4)
        assert world.obj.body_id == body and world.scene is scene  # scene unchanged
        world.load_scene("sdm", "pvc_tube", "fixed", seed=4)
        assert world.obj.mount.peg


@pytest.mark.integration
@pytest.mark.parametrize(("mount", "outcome"), [
    ("seated", "pushed_away"),  # 5 mm off its rest pose: dislodged (config/sim.yaml: 2 mm)
    ("free", "missed"),  # 5 mm on the table: within PUSH_TOL_M, never touched
    ("fixed", "missed"),  # the peg pulls it back
])
def test_the_judge_names_a_dislodged_seated_object(mount, outcome):
    """Not lifted, pushed off the plate (here: moved 5 mm by hand of the test, the hand far
    away): on the seated mount that is "pushed_away" and the reason says "dislodged"."""
    import pybullet as pb

    from grasp_nodes.core.hand_port import ControlCmd
    from sim_bridge.judge import TrialJudge
    from sim_bridge.world import SimConfig, SimWorld

    with SimWorld(SimConfig.from_yaml()) as world:
        world.load_scene("sdm", "pvc_tube", mount, seed=4)
        judge = TrialJudge(world)
        for k in range(5):
            world.step_control_tick(ControlCmd(k))
            judge.observe()
        kw = {"physicsClientId": world.client}
        pos, quat = pb.getBasePositionAndOrientation(world.obj.body_id, **kw)
        pb.resetBasePositionAndOrientation(world.obj.body_id, [pos[0] + 0.005, *pos[1:]],
                                           quat, **kw)
        for k in range(5, 40):
            world.step_control_tick(ControlCmd(k))
            judge.observe()
        verdict = judge.judge()
    print(mount, verdict)
    assert verdict.outcome == outcome and not verdict.success
    assert ("dislodged" in verdict.reason) == (mount == "seated")
    if mount == "seated":
        assert verdict.reason.startswith("dislodged from the seated mount (moved 5 mm")
        assert judge.dislodged_rise_m == pytest.approx(0.0, abs=1e-3)
