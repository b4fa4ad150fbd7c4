"""Sweep engine with a deterministic fake trial: executors agree, resume, summaries, errors."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments.fake_trials import fake_trial
from grasp_nodes.core.errors import ConfigError, GraspNodesError, SkillError
from grasp_nodes.experiments.grid import parse_grid
from grasp_nodes.experiments.sweep import (
    SweepError,
    SweepSpec,
    comparable_trials,
    derive_seed,
    load_results,
    make_tasks,
    run_sweep,
    summarize,
)

pytestmark = pytest.mark.integration
FAKE = "experiments.fake_trials:fake_trial"


def small_spec(**kw):
    grid = parse_grid(kw.pop("x", "0:100:50"), kw.pop("y", "-40:40:40"))
    return SweepSpec("feed_forward_grasp", "pvc_tube", grid, "sdm", **kw)


@pytest.fixture(scope="module")
def dask_client():
    import logging

    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_one_two_workers_and_dask_give_identical_trials(tmp_path, dask_client):
    spec = small_spec(seeds=2, base_seed=7)
    one = run_sweep(spec, tmp_path / "w1", workers=1, trial_fn=FAKE, progress=False)
    two = run_sweep(spec, tmp_path / "w2", workers=2, trial_fn=FAKE, progress=False)
    dask = run_sweep(spec, tmp_path / "dask", workers=2, executor="dask", client=dask_client,
                     trial_fn=FAKE, progress=False)
    # the CLI's path (`--executor dask --scheduler tcp://...`): by address, its own client
    by_address = run_sweep(spec, tmp_path / "dask_tcp", workers=2, executor="dask",
                           scheduler=dask_client.scheduler.address, trial_fn=FAKE,
                           progress=False)
    assert by_address.ran == dask.ran
    trials = [comparable_trials(load_results(tmp_path / d))
              for d in ("w1", "w2", "dask", "dask_tcp")]
    assert trials[0] == trials[1] == trials[2] == trials[3]
    assert len(trials[0]) == spec.grid.size * 2 == one.ran == two.ran == dask.ran
    # ...and they are what the trial function gives for the derived seeds
    for t in trials[0]:
        expect = fake_trial("feed_forward_grasp", "pvc_tube", "sdm", tuple(t["offset"]),
                            derive_seed(7, t["grid_index"], t["repeat"]))
        assert {k: t[k] for k in expect} == json.loads(json.dumps(expect))
    assert len({t["seed"] for t in trials[0]}) == len(trials[0])  # repeats get their own seeds
    workers = {t["worker"] for t in load_results(tmp_path / "w2")["trials"]}
    assert len(workers) == 2  # two long-lived workers ran every trial (issue #17)
    for d in ("w1", "w2", "dask"):
        assert {p.name for p in (tmp_path / d).iterdir()} == {
            "sweep.json", "trials.jsonl", "results.json", "results.csv", "basin.png"}


def test_seeds_depend_only_on_base_seed_and_index():
    spec = small_spec(seeds=3, base_seed=1)
    a, b = make_tasks(spec), make_tasks(small_spec(seeds=3, base_seed=1))
    assert a == b
    assert make_tasks(small_spec(seeds=3, base_seed=2))[0]["seed"] != a[0]["seed"]


def test_failed_trials_resume_without_redoing_finished_ones(tmp_path):
    marker, calls = tmp_path / "fail", tmp_path / "calls.log"
    marker.write_text("x")
    spec = small_spec(params={"fail_marker": str(marker), "fail_above_dx": 0.05,
                              "calls_log": str(calls)})
    out = tmp_path / "sweep"
    with pytest.raises(SweepError, match="re-run the same command"):
        run_sweep(spec, out, workers=2, trial_fn=FAKE, progress=False)
    assert not (out / "results.json").exists() and not (out / "basin.png").exists()
    first = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    n_ok = sum(1 for p in spec.grid.points() if p[0] <= 0.05)
    assert len(first) == n_ok and all(t["offset"][0] <= 0.05 for t in first)
    marker.unlink()
    res = run_sweep(spec, out, workers=2, trial_fn=FAKE, progress=False)
    assert res.skipped == n_ok and res.ran == spec.grid.size - n_ok
    assert len(res.results["trials"]) == spec.grid.size
    done_first = {tuple(t["offset"]) for t in first}
    call_counts = {}
    for line in calls.read_text().splitlines():
        dx, dy, dyaw, _ = line.split(",")
        key = (float(dx), float(dy), float(dyaw))
        call_counts[key] = call_counts.get(key, 0) + 1
    for off in done_first:
        assert call_counts[tuple(round(v, 6) for v in off)] == 1  # never re-run
    # a third run has nothing to do
    again = run_sweep(spec, out, workers=1, trial_fn=FAKE, progress=False)
    assert again.ran == 0


def test_torn_last_line_is_dropped_and_rerun(tmp_path):
    spec = small_spec(x="0:20:10", y="0")
    out = tmp_path / "s"
    run_sweep(spec, out, workers=1, trial_fn=FAKE, progress=False, plot=False)
    log = out / "trials.jsonl"
    lines = log.read_text().splitlines()
    log.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    (out / "results.json").unlink()
    res = run_sweep(spec, out, workers=1, trial_fn=FAKE, progress=False, plot=False)
    assert res.ran == 1 and len(res.results["trials"]) == 3
    assert all(json.loads(line) for line in log.read_text().splitlines())


def test_summary_on_known_synthetic_basin():
    grid = parse_grid("-100:100:10", "-60:60:10")
    trials = [dict(fake_trial("s", "o", offset=p, seed=i), grid_index=i)
              for i, p in enumerate(grid.points())]
    s = summarize(grid, trials)
    # |x| <= 80 mm: 17 columns; -30..+50 mm: 9 rows; cell 10 x 10 mm
    assert s["cells_inside"] == 17 * 9
    assert s["basin_area_m2"] == pytest.approx(17 * 9 * 1e-4)
    assert s["x_range_m"] == pytest.approx([-0.08, 0.08])
    assert s["y_range_m"] == pytest.approx([-0.03, 0.05])
    assert s["success_fraction"] == pytest.approx(17 * 9 / grid.size)
    forces = [t["max_planar_force_n"] for t in trials if t["success"]]
    assert s["max_force_n"]["max"] == pytest.approx(max(forces))
    assert s["max_force_n"]["n"] == len(forces)


def test_contiguous_range_stops_at_a_hole_and_yaw_range():
    grid = parse_grid("-30:30:10", "0", "-60:60:30")
    trials = []
    for i, (x, _y, yaw) in enumerate(grid.points()):
        ok = abs(x) <= 0.03 and not math.isclose(x, 0.02) and abs(yaw) <= math.radians(30)
        trials.append({"grid_index": i, "success": ok, "max_planar_force_n": None})
    s = summarize(grid, trials)
    assert s["x_range_m"] == pytest.approx([-0.03, 0.01])  # the hole at +20 mm ends the run
    assert s["yaw_range_rad"] == pytest.approx([-math.radians(30), math.radians(30)])
    assert s["basin_area_m2"] is None and s["max_force_n"] is None


def _grid_trials(grid, held) -> list[dict]:
    return [{"grid_index": i, "success": bool(held(x, y)), "max_planar_force_n": None}
            for i, (x, y, _yaw) in enumerate(grid.points())]


def test_region_extent_goes_round_a_hole_and_leaves_out_islands():
    grid = parse_grid("0:100:10", "-50:50:10")

    def held(x, y):  # a region x <= 60, |y| <= 30 mm with a hole at (20, 0) on the x line,
        hole = math.isclose(x, 0.02) and abs(y) < 1e-9
        island = math.isclose(x, 0.09) and math.isclose(y, 0.05)  # and a detached cell
        return (x <= 0.06 + 1e-9 and abs(y) <= 0.03 + 1e-9 and not hole) or island

    s = summarize(grid, _grid_trials(grid, held))
    assert s["x_range_m"] == pytest.approx([0.0, 0.01])  # the line through 0 stops at the hole
    assert s["x_region_m"] == pytest.approx([0.0, 0.06])  # the region goes round it
    assert s["y_region_m"] == pytest.approx([-0.03, 0.03])  # the island is not part of it
    failed_origin = summarize(grid, _grid_trials(grid, lambda x, y: x > 0.005))
    assert failed_origin["x_region_m"] is None and failed_origin["y_region_m"] is None


def test_results_written_before_region_extents_get_them_from_their_trials(tmp_path):
    spec = small_spec()
    out = tmp_path / "old"
    run_sweep(spec, out, workers=1, trial_fn=FAKE, progress=False, plot=False)
    res = json.loads((out / "results.json").read_text())
    fresh = {k: res["summary"].pop(k) for k in ("x_region_m", "y_region_m")}
    (out / "results.json").write_text(json.dumps(res))
    again = load_results(out)["summary"]
    assert {k: again[k] for k in fresh} == fresh


def test_unreachable_scheduler_is_one_clear_error(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match="cannot reach Dask scheduler") as info:
        run_sweep(small_spec(), out, executor="dask", scheduler="tcp://127.0.0.1:9",
                  trial_fn=FAKE, progress=False)
    assert "\n" not in str(info.value)
    assert not out.exists()


@pytest.mark.parametrize("change, err", [
    ({"skill": "no_such_skill"}, SkillError),
    ({"hand": "robotiq"}, GraspNodesError),
    ({"object_spec": "no_such_object"}, GraspNodesError),
    ({"seeds": 0}, ConfigError),
    ({"mount": "clamp"}, GraspNodesError),
])
def test_bad_spec_rejected_before_writing(tmp_path, change, err):
    base = {"skill": "feed_forward_grasp", "object_spec": "pvc_tube", "grid": parse_grid("0"),
            "hand": "sdm"}
    base.update(change)
    spec = SweepSpec(**base)
    with pytest.raises(err):
        run_sweep(spec, tmp_path / "out", trial_fn=FAKE, progress=False)
    assert not (tmp_path / "out").exists()


def test_mount_reaches_every_trial_and_keeps_old_fingerprints(tmp_path):
    plain = small_spec(x="0", y="0")
    mounted = SweepSpec(plain.skill, plain.object_spec, plain.grid, plain.hand, mount="fixed")
    assert "mount" not in plain.to_dict()  # sweep dirs written before the field still resume
    assert SweepSpec.from_dict(mounted.to_dict()) == mounted
    assert mounted.fingerprint() != plain.fingerprint()
    res = run_sweep(mounted, tmp_path / "m", trial_fn=FAKE, progress=False).results
    assert {t["mount"] for t in res["trials"]} == {"fixed"}
    res = run_sweep(plain, tmp_path / "p", trial_fn=FAKE, progress=False).results
    assert {t["mount"] for t in res["trials"]} == {"default"}  # no mount passed on


def test_other_sweep_in_same_dir_is_refused(tmp_path):
    run_sweep(small_spec(x="0", y="0"), tmp_path / "s", trial_fn=FAKE, progress=False,
              plot=False)
    with pytest.raises(SweepError, match="different sweep"):
        run_sweep(small_spec(x="0:10:10", y="0"), tmp_path / "s", trial_fn=FAKE,
                  progress=False)


def test_killed_sweep_resumes(tmp_path):
    """SIGKILL the whole `grasp sweep` process group after k trials, then re-run it."""
    repo = Path(__file__).resolve().parents[2]
    out, calls = tmp_path / "s", tmp_path / "calls.log"
    argv = [sys.executable, "-m", "grasp_nodes.cli.main", "sweep", "feed_forward_grasp",
            "--object", "pvc_tube", "--x", "0:70:10", "--workers", "1", "--no-progress",
            "--out", str(out), "--trial-fn", FAKE, "--set", "sleep_s=0.3",
            "--set", f"calls_log={calls}"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(repo / "test"), str(repo)]))
    proc = subprocess.Popen(argv, cwd=repo, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = out / "trials.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if log.exists() and len(log.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    k = len(log.read_text().splitlines())
    assert 2 <= k < 8 and not (out / "results.json").exists()
    done_before = {json.loads(line)["trial_id"] for line in log.read_text().splitlines()}
    n_calls_before = len(calls.read_text().splitlines())
    rerun = subprocess.run(argv, cwd=repo, env=env, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert f"resumed {k})" in rerun.stdout
    res = load_results(out)
    assert sorted(t["trial_id"] for t in res["trials"]) == list(range(8))
    # exactly the unfinished trials ran again (at most the one killed mid-run ran twice)
    assert len(calls.read_text().splitlines()) - n_calls_before == 8 - len(done_before)
