"""`grasp sweep / reproduce / budget` through the real CLI entry point (fake trial function)."""

import json

import pytest

from experiments.fake_trials import fake_trial
from grasp_nodes.cli.main import main
from grasp_nodes.experiments.grid import parse_grid
from grasp_nodes.experiments.sweep import SweepSpec, make_tasks, summarize

pytestmark = pytest.mark.integration
FAKE = ["--trial-fn", "experiments.fake_trials:fake_trial", "--no-progress"]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_sweep_writes_results(tmp_path, capsys):
    out = tmp_path / "s"
    code, stdout, _ = run(capsys, "sweep", "feed_forward_grasp", "--object", "pvc_tube",
                          "--hand", "sdm", "--x", "0:120:40", "--y", "-40:40:40",
                          "--workers", "2", "--out", str(out), *FAKE)
    assert code == 0
    res = json.loads((out / "results.json").read_text())
    assert len(res["trials"]) == 12
    assert res["summary"]["x_range_m"] == pytest.approx([0.0, 0.08])
    assert res["summary"]["y_range_m"] == pytest.approx([0.0, 0.04])  # -40 fails, +40 not
    assert "6/12 successful" in stdout
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 13 and csv_lines[0].startswith("trial_id,grid_index")


@pytest.mark.parametrize("args, needle", [
    (["--x", "10:0:5"], "inverted"),
    (["--x", "0:10:0"], "step must be > 0"),
    (["--x", ""], "empty"),
    (["--x", "0:nan:1"], "not a finite number"),
    (["--x", "0", "--set", "novalue"], "key=value"),
    (["--x", "0", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9"],
     "cannot reach Dask scheduler"),
    (["--x", "0", "--scheduler", "tcp://127.0.0.1:9"], "needs --executor dask"),
    (["--x", "0", "--workers", "0"], "--workers"),
])
def test_sweep_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, needle):
    out = tmp_path / "never"
    code, _, err = run(capsys, "sweep", "feed_forward_grasp", "--object", "pvc_tube",
                       *args, "--out", str(out), *FAKE)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert not out.exists()


@pytest.mark.parametrize("argv, needle", [
    (["sweep", "warp_grasp", "--object", "pvc_tube", "--x", "0"], "unknown skill"),
    (["sweep", "feed_forward_grasp", "--object", "teapot", "--x", "0"], "unknown object"),
    (["sweep", "feed_forward_grasp", "--object", "pvc_tube", "--hand", "claw", "--x", "0"],
     "unknown hand"),
    (["reproduce", "ch9-nothing"], "unknown preset"),
])
def test_unknown_names(tmp_path, capsys, argv, needle):
    out = tmp_path / "never"
    code, _, err = run(capsys, *argv, "--out", str(out), *FAKE)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_reproduce_quick_report_beside_thesis(tmp_path, capsys):
    out = tmp_path / "r"
    code, _, _ = run(capsys, "reproduce", "ch2-cylinder", "--quick", "--workers", "2",
                     "--out", str(out), *FAKE)
    assert code == 0
    report = (out / "report.md").read_text()
    assert (out / "comparison.png").stat().st_size > 1000
    # thesis' published numbers (§2.6) are in the table beside the measured ones
    assert "±80 mm" in report and "±120 mm" in report and "-30…+50 mm" in report
    # the fake basin is the thesis' feed-forward region, sampled on a 60 mm / 40 mm grid:
    # x reaches 60 mm (+-60 mirrored), y 0...+40 (-40 fails)
    assert ("| feed-forward | feed_forward_grasp / sdm | 9 | 4/9 = 44% [19%-73%] | ±60 mm | ±80 mm "
            "| +0…+40 mm | -30…+50 mm |") in report
    assert "Quick grid" in report
    assert "lower edge" in report  # generated difference sentence, not canned
    for sub in ("feed_forward", "reactive"):
        assert (out / sub / "results.json").exists()


def test_budget_from_results(tmp_path, capsys):
    # a finished sweep's results.json, built in-process from the fake trial (no processes)
    spec = SweepSpec("feed_forward_grasp", "pvc_tube", parse_grid("-100:100:10", "-60:60:10"),
                     "sdm")
    trials = [dict(fake_trial("feed_forward_grasp", "pvc_tube", "sdm", t["offset"], t["seed"]),
                   **{k: t[k] for k in ("trial_id", "grid_index", "repeat")})
              for t in make_tasks(spec)]
    sweep = tmp_path / "s"
    sweep.mkdir()
    (sweep / "results.json").write_text(json.dumps(
        {"sweep": spec.to_dict(), "summary": summarize(spec.grid, trials), "trials": trials}))
    out = tmp_path / "b"
    code, stdout, _ = run(capsys, "budget", "feed_forward_grasp", "--object", "pvc_tube",
                          "--results", str(sweep), "--centroid-sigma", "5", "--arm-sigma",
                          "5", "--out", str(out))
    assert code == 0
    rep = json.loads((out / "budget.json").read_text())
    assert rep["basin_half_width"]["y"] == pytest.approx(0.03)
    assert rep["sigma_margin"] == pytest.approx(0.04 / (2 ** 0.5 * 0.005))  # (0,-40 mm)
    assert rep["mass_dynamic_range"]["hand"] == "sdm"
    md = (out / "budget.md").read_text()
    assert "eq. 5.1-5.3" in md and "perception" in md
    assert "sigma fit" in stdout


def test_budget_needs_a_basin(tmp_path, capsys):
    code, _, err = run(capsys, "budget", "feed_forward_grasp", "--object", "pvc_tube",
                       "--out", str(tmp_path / "b"))
    assert code == 2 and "--results" in err and not (tmp_path / "b").exists()
