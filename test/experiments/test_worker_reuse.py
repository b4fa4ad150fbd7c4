"""Long-lived sweep workers (issue #17): a trial run in a reused worker equals the same trial in
a fresh process, exactly, whatever ran in that worker before it."""

import pytest

from grasp_nodes.experiments.sweep import make_executor
from grasp_nodes.experiments.trial import run_trial

pytestmark = pytest.mark.integration

BOX = "box:x=0.05,y=0.04,z=0.08,mass=0.15"
# (skill, object, hand, offset, seed, params, shake): two hands and skills on their two arm
# configs (wam / baxter worlds), then the first trial again on the world the first one used;
# no shake keeps the test short
TRIALS = [
    ("feed_forward_grasp", "pvc_tube", "sdm", (0.01, 0.0, 0.0), 3, None, False),
    ("contact_relative_close", BOX, "ihy", (0.0, 0.01, 0.0), 5, None, False),
    ("feed_forward_grasp", "pvc_tube", "sdm", (0.01, 0.0, 0.0), 3, None, False),
]
FRESH = TRIALS[:2]


def _run(trials: list[tuple], reuse: bool, workers: int) -> tuple[list[dict], set[int]]:
    pool = make_executor("local", workers, reuse=reuse,
                         preload=("sim_bridge", "grasp_nodes.experiments.trial"))
    try:
        done = {}
        for args, result, exc in pool.run(_trial_with_pid, [(i, t) for i, t in enumerate(trials)]):
            assert exc is None, exc
            done[args[0]] = result
    finally:
        pool.close()
    return [done[i][0] for i in range(len(trials))], {pid for _, pid in done.values()}


def _trial_with_pid(index: int, trial: tuple) -> tuple[dict, int]:
    import os

    return run_trial(*trial), os.getpid()


def test_reused_worker_equals_fresh_processes(capfd):
    reused, reused_pids = _run(TRIALS, reuse=True, workers=1)
    fresh, fresh_pids = _run(FRESH, reuse=False, workers=2)
    assert len(reused_pids) == 1 and len(fresh_pids) == len(FRESH)
    for a, b, trial in zip(reused, fresh, FRESH, strict=False):
        assert a == b, trial  # outcome, forces, displacements, state trace: all exact
    assert reused[2] == reused[0]  # the same trial again after another one in that worker
    assert {r["hand"] for r in reused} == {"sdm", "ihy"}
    assert {r["success"] for r in reused} == {True}  # real grasps, not two equal failures
    # the workers import pybullet with its build-time banner silenced
    assert "pybullet build time" not in "".join(capfd.readouterr())
