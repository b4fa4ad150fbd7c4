"""Coarse §2.5-2.6 basin comparison: reactive alignment vs feed-forward on the SDM hand.

Thesis (§2.6): feed-forward basin ~ +-80 mm x, -30..+50 mm y (tube), +-90 mm, -30..+40 mm
(38x89 block); reactive +-120 mm x, +-50 mm y (tube), -160..+60 mm y (block): "more than
doubling" the basin; reactive unbalanced forces 3-5 N. This test samples a coarse grid only
(x symmetric, §2.4); the full-resolution maps are `grasp sweep` / `grasp reproduce`.
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import pytest

from grasp_nodes.experiments.trial import run_trial

pytestmark = [pytest.mark.integration, pytest.mark.long(110)]
SKILLS = ("feed_forward_grasp", "reactive_align_grasp")
# x >= 0 only (symmetry in x assumed, §2.4). Each object's 3 x 3 grid reaches past the
# simulated feed-forward basin on every side, so the cell counts compare basin areas rather
# than the grid's: full sweeps (docs/status.md) put the feed-forward basin at x <= 100 mm,
# y -80...+100 mm on the tube (its 107 mm long open fingers reach it from 80 mm short) and at
# x <= 60 mm, y -40...+70 mm on the block.
GRIDS = {"pvc_tube": ((0.0, 0.08, 0.16), (-0.10, 0.0, 0.08)),
         "wood_block": ((0.0, 0.08, 0.12), (-0.08, 0.0, 0.04))}
# "more than doubling" (§2.1). The thesis' own §2.6 extents give 4.2 for the block
# ((240 x 220) / (180 x 70)) but only 1.9 for the tube ((240 x 100) / (160 x 80)); in
# simulation the tube doubles too (wide sweep x 0..160, y -100..100 mm: >= 2.1).
MIN_RATIO = {"pvc_tube": 2.0, "wood_block": 2.0}


def _trial(job) -> tuple[tuple, dict]:
    skill, obj, dx, dy = job
    return job, run_trial(skill, obj, offset=(dx, dy), seed=1)


@pytest.fixture(scope="module")
def basin() -> dict:
    """Both objects' grids in one pool of 2 (the module's tests share the one run): reactive
    trials first, as they last longest (~10 s simulated vs ~5), so the two processes end
    together instead of one finishing the last long trial alone."""
    jobs = [(s, obj, x, y) for obj, (xs, ys) in GRIDS.items()
            for s in reversed(SKILLS) for x in xs for y in ys]
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        return dict(pool.map(_trial, jobs))


@pytest.mark.parametrize("obj", [
    "pvc_tube",
    "wood_block",
])
def test_reactive_basin_is_at_least_double_with_lower_force(basin, obj):
    res = {job: (bool(r["success"]), float(r["max_planar_force_n"]))
           for job, r in basin.items() if job[1] == obj}
    for (skill, _, x, y), (ok, f) in sorted(res.items()):
        print(f"{obj} {skill:22s} dx={x:+.2f} dy={y:+.2f} success={ok} max_force={f:.1f} N")
    n_ok = {s: sum(ok for (sk, *_), (ok, _) in res.items() if sk == s) for s in SKILLS}
    print(obj, "basin cells:", n_ok)
    ff, ra = n_ok["feed_forward_grasp"], n_ok["reactive_align_grasp"]
    assert ra >= MIN_RATIO[obj] * ff, n_ok
    # somewhere reactive succeeds where feed-forward fails
    xs, ys = GRIDS[obj]
    rescued = [(x, y) for x in xs for y in ys
               if res[("reactive_align_grasp", obj, x, y)][0]
               and not res[("feed_forward_grasp", obj, x, y)][0]]
    assert rescued
    # where both succeed, reactive pushes less (F/T 20-sample median, §2.4); §2.6 3-5 N
    both = [(x, y) for x in xs for y in ys
            if res[("reactive_align_grasp", obj, x, y)][0]
            and res[("feed_forward_grasp", obj, x, y)][0]]
    ra_max = max(res[("reactive_align_grasp", obj, x, y)][1] for x in xs for y in ys
                 if res[("reactive_align_grasp", obj, x, y)][0])
    ff_max = max(res[("feed_forward_grasp", obj, x, y)][1] for x, y in both)
    print(obj, f"max planar force: reactive {ra_max:.1f} N, feed-forward {ff_max:.1f} N")
    # §2.6 reports reactive forces of 3-5 N; this hand model closes at 80 N of tendon tension
    # (the 0.28 kg block needs it) and its splayed proximal links push the object outwards
    # while closing, so it measures ~8-15 N (docs/status.md): only the thesis' relation is
    # asserted here, reactive below feed-forward
    assert ra_max < ff_max


def test_both_sdm_skills_succeed_from_the_zero_position(basin):
    """§2.4: from the zero position (the grid's (0, 0) cell) both skills lift the tube."""
    for skill in SKILLS:
        r = basin[(skill, "pvc_tube", 0.0, 0.0)]
        print(skill, r["outcome"], r["max_planar_force_n"], r["object_rise_m"])
        assert r["success"], r
        assert r["object_rise_m"] > 0.05
        json.dumps(r)
