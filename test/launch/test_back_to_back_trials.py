"""Twenty trials back to back on ONE graph through /sim/load_scene and /sim/reset (#16).

Different hands (SDM, i-HY), objects, mounts, seeds, offsets and skills, on one lockstep trial
graph (sim_bridge, contact_detector, skill_executor): every scene change starts a new epoch in
which each node starts over as if freshly launched (docs/design.md "Epochs and ticks"), so
every trial must be answered and give what a fresh graph gives. "Fresh" is checked three
ways: against the in-process trial (run_trial, what a fresh graph gives: test_ros_path.py), a
reset of a scene against the trial that loaded it, and one trial against run_trial_ros on its
own freshly launched graph. Most requests are cut short by the skill's own time limit
(`timeout_s`, a skill parameter on both paths) to keep the test to a few minutes; two run to
their end (the §2.4 feed-forward grasp lifting the tube out of the mount, then the
same after a reset).
"""

from __future__ import annotations

import math

import launch_fixtures
import pytest
from trial_cache import cached_trial

from grasp_nodes.experiments.skill_client import SkillClient
from grasp_nodes.experiments.trial import plan_trial
from grasp_nodes.experiments.trial_ros import TrialSession, run_trial_ros, trial_graph

ros_domain = launch_fixtures.ros_domain
start_graph = launch_fixtures.start_graph

pytestmark = [pytest.mark.integration, pytest.mark.long(50)]

SHORT = {"timeout_s": 0.4}  # the skill's own limit (s of sim time), cut short on both paths

# (skill, object, hand, mount, offset, seed, params, reset = same scene as the trial before,
#  check = compared with the in-process trial)
TRIALS = [
    ("feed_forward_grasp", "pvc_tube", "sdm", None, (0.0, 0.0), 0, {}, False, True),
    ("feed_forward_grasp", "pvc_tube", "sdm", None, (0.0, 0.0), 0, {}, True, False),
    ("surface_grasp", "allen_wrench", "ihy", None, (0.0, 0.0), 0, SHORT, False, True),
    ("surface_grasp", "allen_wrench", "ihy", None, (0.02, 0.0), 0, SHORT, True, False),
    ("contact_relative_close", "tape_roll", "ihy", None, (0.0, 0.0), 1, SHORT, False, True),
    ("open_loop_close", "tape_roll", "ihy", None, (0.0, 0.0), 1, SHORT, True, False),
    ("reactive_align_grasp", "wood_block", "sdm", None, (0.0, 0.0), 0, SHORT, False, True),
    ("feed_forward_grasp", "wood_block", "sdm", None, (0.01, 0.0), 2, SHORT, False, False),
    ("tactile_force_close", "tape_roll", "ihy", None, (0.0, 0.0), 0, SHORT, False, False),
    ("contact_relative_close", "cylinder_107", "ihy", "fixed", (0.0, 0.0), 0, SHORT, False,
     True),
    ("contact_relative_close", "cylinder_107", "ihy", "fixed", (0.0, 0.0), 0, SHORT, True,
     False),
    ("feed_forward_grasp", "pvc_tube", "sdm", None, (0.0, 0.02), 3, SHORT, False, False),
    ("pinch_grasp", "cylinder:r=0.008,h=0.03,mass=0.02,mu=0.5", "ihy", None, (0.0, 0.0), 0,
     SHORT, False, False),
    ("reactive_align_grasp", "pvc_tube", "sdm", None, (0.0, 0.0), 0, SHORT, False, False),
    ("reactive_align_grasp", "pvc_tube", "sdm", None, (0.0, 0.0), 0, SHORT, True, False),
    ("open_loop_close", "water_bottle", "ihy", None, (0.0, 0.0), 0, SHORT, False, False),
    ("surface_grasp", "allen_wrench", "ihy", None, (0.0, 0.0), 4, SHORT, False, False),
    ("feed_forward_grasp", "wood_block", "sdm", None, (0.0, 0.0), 0, SHORT, False, False),
    ("fingerwalk", "cylinder:r=0.025,h=0.09,mass=0.05,mu=0.5", "ihy", None, (0.0, 0.0), 0,
     SHORT, False, False),
    ("feed_forward_grasp", "pvc_tube", "sdm", None, (0.0, 0.0), 5, SHORT, False, False),
]
FRESH_GRAPH_TRIAL = 2  # this one also runs on a freshly launched graph (after a hand switch)
# the first row is feed_forward_grasp's template trial run to its end: test_ros_path.py's
# ROS-vs-in-process agreement for that skill is this row's comparison (not run twice)
assert TRIALS[0][:8] == ("feed_forward_grasp", "pvc_tube", "sdm", None, (0.0, 0.0), 0, {}, False)
assert TRIALS[0][8], "row 0 must be compared with the in-process trial (test_ros_path.py)"


def _same(ros: dict, local: dict) -> None:
    """The fields a trial's result is judged by, equal on both runs."""
    for key in ("outcome", "skill_outcome", "success", "shaken", "final_contacts"):
        assert ros[key] == local[key], (key, ros[key], local[key])
    assert _trace(ros) == _trace(local)
    assert math.isclose(ros["duration_s"], local["duration_s"], abs_tol=1e-6)
    assert math.isclose(ros["object_displacement_m"], local["object_displacement_m"],
                        abs_tol=1e-3)


def _trace(record: dict) -> list[tuple[float, str]]:
    return [(round(float(t), 3), s) for t, s in record["state_trace"]]


def test_twenty_trials_back_to_back_on_one_graph(start_graph, ros_domain):
    plans = [plan_trial(skill, obj, hand, offset, seed, params, None, mount)
             for skill, obj, hand, mount, offset, seed, params, _, _ in TRIALS]
    running = start_graph(trial_graph(plans[0]))
    running.wait_ready(120.0)
    results = []
    with SkillClient(ros_domain, "back_to_back_trials") as client:
        session = TrialSession(client)
        for plan, row in zip(plans, TRIALS, strict=True):
            record = session.run(plan, timeout_s=300.0, reset=row[7])
            print(f"{len(results):2d} {plan.skill:22s} {plan.hand} {plan.object_spec[:24]:24s} "
                  f"{'reset' if row[7] else 'load '}: {record['outcome']} "
                  f"({record['skill_outcome']}) {record['duration_s']:.2f} s")
            results.append(record)
    assert running.returncode is None
    assert len(results) == len(TRIALS)  # every trial answered
    running.stop()  # the comparisons below need no graph (and the fresh one needs the domain)
    # the full trials do what the §2.4 protocol says: the tube is lifted out of the mount
    assert results[0]["success"] and results[1]["success"], results[0]["reason"]
    for i, row in enumerate(TRIALS):
        if row[7]:  # a reset re-runs the scene of the trial before: same seed, same result
            if plans[i] == plans[i - 1]:
                _same(results[i], results[i - 1])
        if row[8]:
            skill, obj, hand, mount, offset, seed, params = row[:7]
            # in-process, once per session (trial_cache: the first row is test_ros_path's)
            _same(results[i], cached_trial(skill, obj, hand, offset, seed, params, None, mount))
    skill, obj, hand, mount, offset, seed, params = TRIALS[FRESH_GRAPH_TRIAL][:7]
    fresh = run_trial_ros(skill, obj, hand, offset, seed, params, None, None, 300.0, mount)
    _same(results[FRESH_GRAPH_TRIAL], fresh)
