"""`grasp map`: the exploration skill on the simulated §4.3.4 compliant finger maps objects.

Thesis §4.3.4 (manual strokes, miniBIRD trackers ±0.5 mm / 0.5°, 1 mm quadtree): error 0.9 mm
on the block, 0.5 mm on the cylinder, ~3000 nodes. Here: 2 mm nodes and fewer approaches to
keep the suite short; the measured numbers are printed beside the thesis'. Ground truth is used
only by these checks (the run's probe records the TRUE finger poses), never by the map.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from grasp_nodes.cli.main import main as grasp_main
from grasp_nodes.core.space_sweeper import CONTACT, SpaceSweeper
from grasp_nodes.core.space_sweeper.finger_state import kinematics_for
from grasp_nodes.core.space_sweeper.map_io import load_map
from grasp_nodes.experiments.mapping import explore

pytestmark = [pytest.mark.integration, pytest.mark.long(60)]

THESIS = {"block": (0.0009, 3000), "cylinder": (0.0005, 3000)}  # §4.3.4: error (m), nodes
BLOCK = "box:x=0.06,y=0.04,z=0.15,px=0.01,py=0.02,yaw=0.3"
CYLINDER = "cylinder:r=0.025,h=0.15"
RES = 0.002


class TrueFinger:
    """Records the TRUE finger poses (ground truth) for the 'never CONTACT where the finger
    went' check."""

    def __init__(self, dims: int) -> None:
        self.dims, self.poses, self.kin = dims, [], None

    def __call__(self, world, batch) -> None:
        gt = world.ground_truth
        if self.kin is None:
            self.kin = kinematics_for(world.hand.info())
        q = np.array([0.0, gt.hand_joint_angles().get("tf_joint", 0.0)])
        self.poses.append(self.kin.pose(gt.arm_pose(), q, self.dims))

    def deepest_inside(self, points: np.ndarray) -> np.ndarray:
        """Per point: the deepest any true finger pose ever had it inside (m, > 0 inside)."""
        depth = np.full(len(points), -np.inf)
        for pose in self.poses:
            depth = np.maximum(depth, -pose.sdf(points))
        return depth


def _contact_nodes(sw: SpaceSweeper):
    centres, sizes, states = sw.leaves()
    m = states == CONTACT
    return centres[m], sizes[m]


def _check_map(tmp, metrics: dict, truth: TrueFinger, name: str) -> None:
    sw = SpaceSweeper(metrics["dims"], metrics["volume_min"], metrics["volume_max"], RES)
    load_map(sw, tmp / "map.npz")  # map.npz reloads into an empty mapper
    counts = sw.counts()
    assert counts[CONTACT] == metrics["counts"]["CONTACT"] > 0
    centres, sizes = _contact_nodes(sw)
    # nothing the finger passed through is CONTACT: no contact-node centre was ever deeper
    # inside the true finger than the cell's half diagonal (the cell touched the surface only)
    depth = truth.deepest_inside(centres)
    assert np.all(depth <= 0.5 * sizes * math.sqrt(metrics["dims"]) + 1e-9), depth.max()
    err = metrics["error"]
    # no CONTACT node lies inside the object by more than its size
    assert err["max_depth_inside_m"] <= RES
    # encoder 0.5° over the 60 mm distal link (≈0.5 mm) + one node: the map's error bound
    assert err["max_m"] <= 0.06 * math.radians(0.5) + RES
    thesis_err, thesis_nodes = THESIS.get(name, (float("nan"), 0))
    print(f"\n{name}: error max {err['max_m'] * 1e3:.2f} mm mean {err['mean_m'] * 1e3:.2f} mm "
          f"(thesis {thesis_err * 1e3:.1f} mm at 1 mm), deepest inside "
          f"{err['max_depth_inside_m'] * 1e3:.2f} mm, {metrics['counts']['nodes']} nodes at "
          f"{RES * 1e3:.0f} mm (thesis ~{thesis_nodes} at 1 mm), {counts[CONTACT]} contact "
          f"nodes, sets {metrics['contact_sets']}, {metrics['memory_bytes']} B, "
          f"{metrics['run']['contact_onsets']} onsets, sim {metrics['run']['sim_time_s']:.0f} s")


def _contacts_csv(path) -> np.ndarray:
    lines = path.read_text().splitlines()
    assert lines[0] == "x,y,z,size"
    return np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]]).reshape(-1, 4)


def test_block_2d_through_the_cli(tmp_path, monkeypatch, capsys):
    truth = TrueFinger(2)
    import grasp_nodes.experiments.mapping as mapping

    real = mapping.explore
    monkeypatch.setattr(mapping, "explore", lambda *a, **k: real(*a, probe=truth, **k))
    # 6 approach directions (was 8: 112 s of simulated exploration, now 85 s): every check
    # below still holds, contacts on >= 3 faces included; the mapper's thesis accuracy on the
    # block is test/core/test_space_sweeper.py's (16 touches, 1 mm nodes)
    rc = grasp_main(["map", "--object", BLOCK, "--dims", "2", "--resolution", str(RES),
                     "--directions", "6", "--out", str(tmp_path)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["outcome"] == "success"
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "map.png").stat().st_size > 0
    _check_map(tmp_path, metrics, truth, "block")
    # contacts.csv is in the object frame: every row lies on the 60 x 40 mm block's outline
    # (within the error bound) at the finger height relative to the object centre
    rows = _contacts_csv(tmp_path / "contacts.csv")
    assert len(rows) == metrics["counts"]["CONTACT"]
    q = np.abs(rows[:, :2]) - [0.03, 0.02]
    outline = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
    assert np.all(np.abs(outline) <= rows[:, 3] / 2 * math.sqrt(2) + 0.0006)
    assert np.allclose(rows[:, 2], metrics["finger_height_m"] - 0.075)
    assert np.allclose(rows[:, 3], RES)
    # contacts on at least three of the four faces (approaches from all around)
    faces = {int(np.argmax(np.abs(r[:2]) / [0.03, 0.02])) * 2 + int(r[int(np.argmax(
        np.abs(r[:2]) / [0.03, 0.02]))] > 0) for r in rows}
    assert len(faces) >= 3


def test_cylinder_2d(tmp_path):
    truth = TrueFinger(2)
    metrics = explore(CYLINDER, 2, RES, seed=1, out_dir=tmp_path, probe=truth,
                      params={"n_directions": 6})
    assert metrics["run"]["skill"]["outcome"] == "success"
    _check_map(tmp_path, metrics, truth, "cylinder")
    rows = _contacts_csv(tmp_path / "contacts.csv")
    r = np.linalg.norm(rows[:, :2], axis=1)
    assert np.all(np.abs(r - 0.025) <= RES / 2 * math.sqrt(2) + 0.0006)
    angles = np.arctan2(rows[:, 1], rows[:, 0])
    spread = np.ptp(np.unwrap(np.sort(angles)))
    assert spread > math.pi  # contacts all around, not on one side


def test_box_3d(tmp_path):
    truth = TrueFinger(3)
    res = 0.005
    metrics = explore("box:x=0.05,y=0.04,z=0.1", 3, res, seed=2, out_dir=tmp_path,
                      probe=truth, params={"n_directions": 3, "n_layers": 1})
    assert metrics["run"]["skill"]["outcome"] == "success"
    sw = SpaceSweeper(3, metrics["volume_min"], metrics["volume_max"], res)
    load_map(sw, tmp_path / "map.npz")
    centres, sizes = _contact_nodes(sw)
    assert len(centres) > 0
    assert np.all(truth.deepest_inside(centres) <= 0.5 * sizes * math.sqrt(3) + 1e-9)
    err = metrics["error"]
    assert err["max_depth_inside_m"] <= res
    # every classified set (a contact location, or a bounding surface closed by finalize(),
    # Alg. 1 l.6-7) still holds a cell at the true contact: the object stops the finger there
    located = [s for s in sw.contact_sets() if s.status in ("location", "bounding")]
    assert located
    from grasp_nodes.core.space_sweeper.metrics import node_errors
    from grasp_nodes.experiments.mapping import truth_sdf, world_to_object
    from sim_bridge.objects import parse_object_spec

    sdf = truth_sdf(parse_object_spec("box:x=0.05,y=0.04,z=0.1"),
                    world_to_object(np.array(metrics["object_centre_world"]), 0.0), 3, 0.0)
    for s in located:
        cells = sw._member_centres(s.id)
        assert node_errors(cells, np.full(len(cells), res), sdf).min() <= 0.06 * math.radians(
            0.5) + 0.001
    rows = _contacts_csv(tmp_path / "contacts.csv")
    assert np.all(np.abs(rows[:, 2]) < 0.05)  # object frame: z about the box centre
    print(f"\n3D box: error max {err['max_m'] * 1e3:.2f} mm, {metrics['counts']} nodes, "
          f"{metrics['memory_bytes']} B, sets {metrics['contact_sets']}")


@pytest.mark.parametrize("argv, message", [
    (["--resolution", "0"], "--resolution"),
    (["--resolution", "nan"], "--resolution"),
    (["--object", "no_such_object"], "unknown object"),
])
def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, message):
    base = {"--object": "box:x=0.05,y=0.04,z=0.1", "--out": str(tmp_path / "o")}
    args = dict(base)
    args.update(dict(zip(argv[::2], argv[1::2], strict=True)))
    rc = grasp_main(["map", *[v for kv in args.items() for v in kv]])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("grasp map: error:") and message in err[0]
    assert not (tmp_path / "o").exists()  # nothing was run
