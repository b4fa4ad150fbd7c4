"""§5.4.2 (Fig. 5.7): open-loop power grasp of the 1.5 kg water bottle, hand yawed off the
ideal axis, stiff (`ihy_stiff`) vs compliant (`ihy`) fingers.

Thesis: "with stiff fingers, the grasp was able to handle only +-30 deg of orientation error,
whereas with compliance the grasp was able to handle all orientations except for one that
placed the thumb directly over the bottle neck". This test samples the ideal orientation and
+-30 deg (the stiff hand's claimed range, where the thesis' compliant hand held too) and
asserts the thesis' direction: the compliant hand holds at the ideal orientation and in more
of them than the stiff one. Full 30 deg grid: `grasp reproduce ch5-bottle`.

Protocol as the ch5-bottle preset (trial.py, presets.POWER_GRASP): the preshape is "power"
(§5.4.2: "open-loop power grasps", "a cylindrical power grasp primitive"; the skill's default
is §5.4.3's spherical fingertip grasp); success is "held through 3 s of shaking" as for every
ch. 5 trial (sim_bridge.judge; the shake is centred on the arm's commanded goal, so the
series-elastic arm's sag under the 1.5 kg load does not lower the bottle).
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import pytest

from grasp_nodes.experiments.presets import POWER_GRASP
from grasp_nodes.experiments.trial import run_trial

pytestmark = pytest.mark.integration
HANDS = ("ihy_stiff", "ihy")
YAWS_DEG = (0, 30, -30)  # ideal axis and the +-30 deg the thesis' stiff hand still held
POWER = POWER_GRASP


def _trial(job):
    hand, yaw = job
    r = run_trial("open_loop_close", "water_bottle", hand=hand,
                  offset=(0.0, 0.0, math.radians(yaw)), seed=1, params=POWER)
    return job, bool(r["success"]), r["outcome"], float(r["object_rise_m"])


def test_compliant_fingers_hold_the_bottle_over_more_orientations_than_stiff():
    jobs = [(h, y) for h in HANDS for y in YAWS_DEG]
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        res = {job: (ok, outcome, rise) for job, ok, outcome, rise in pool.map(_trial, jobs)}
    for (hand, yaw), (_ok, outcome, rise) in sorted(res.items()):
        print(f"{hand:9s} yaw {yaw:+4d} deg: {outcome:12s} rise {rise * 1000:5.1f} mm")
    held = {h: sum(res[(h, y)][0] for y in YAWS_DEG) for h in HANDS}
    print("orientations held:", held)
    assert res[("ihy", 0)][0], "compliant fingers must hold the bottle at the ideal axis"
    assert held["ihy"] > held["ihy_stiff"], held
