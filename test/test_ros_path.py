"""The ROS path against the in-process path, and the demo with a recorded bag.

`run_trial` (pybullet + the skill runner in this process) and the ROS path (sim_bridge in
lockstep, contact_detector and skill_executor as processes, started and stopped by the launch
API) run the same plan (`plan_trial`): the skill executor holds the simulator at tick 0 until
the skill starts, so the skill must see the same ticks and end the same way, at the same time,
through the same states. The ROS trials share ONE graph (`TrialSession`): each loads its
scene through /sim/load_scene, which gives a fresh graph's result
(test/launch/test_back_to_back_trials.py checks that against freshly launched graphs).
Protocols: SDM + PVC tube in the F/T mount (§2.4); i-HY overhead over the allen wrench lying
on the table, shaken 3 s by the judge (§5.4.3, §6.3.1 surface grasp).
"""

from __future__ import annotations

import math

import launch_fixtures
import pytest
from demo_cache import recorded_demo
from rosbags.highlevel import AnyReader
from trial_cache import cached_trial

from grasp_nodes.core.skills.base import get_skill_class
from grasp_nodes.experiments.skill_client import SkillClient
from grasp_nodes.experiments.trial import plan_trial
from grasp_nodes.experiments.trial_ros import TrialSession, trial_graph

ros_domain = launch_fixtures.ros_domain
start_module_graph = launch_fixtures.start_module_graph

pytestmark = [pytest.mark.integration, pytest.mark.long(200)]

CONTROL_PERIOD_S = 0.01  # docs/design.md: 10 ms control tick, one /control/command per tick


@pytest.fixture(scope="module")
def session(start_module_graph, ros_domain):
    """One trial graph for every trial of this module."""
    running = start_module_graph(trial_graph(plan_trial("feed_forward_grasp", "pvc_tube")))
    running.wait_ready(120.0)
    with SkillClient(ros_domain, "ros_path_trials") as client:
        yield TrialSession(client)


def _trace(record: dict) -> list[tuple[float, str]]:
    """State trace at the ROS path's resolution (SkillResult.state_trace is "t:.3f:state")."""
    return [(round(float(t), 3), s) for t, s in record["state_trace"]]


# The demo first: it runs the default graph on a domain of its own, before the module's trial
# graph is started (an idle graph still costs CPU: its timers and executors keep running). Run
# once per session (test/demo_cache.py): test/viz/test_viz_bag.py reads the same bag.
def test_demo_succeeds_and_its_bag_decodes(tmp_path):
    out, bag = recorded_demo(tmp_path)
    result, judgement = out["result"], out["judgement"]
    assert out["bag"] == str(bag)
    assert result["outcome"] == "success", (result["outcome"], result["reason"])
    assert judgement["success"] and judgement["shaken"], judgement  # held through 3 s shaking

    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)  # every message, not a sample
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    for topic in sorted(counts):
        print(f"  {topic:34s} {types[topic]:40s} {counts[topic]}")
    for topic in ("/sim/tick", "/control/command", "/contacts", "/hand/taxels", "/arm/pose",
                  "/skills/state", "/camera/overhead/image_raw"):
        assert counts.get(topic, 0) > 0, f"{topic} missing from the bag: {sorted(counts)}"
    # lockstep: the recorder runs before the skill starts and until after it ends, so every
    # control tick of the skill left its command (and its contact state) in the bag
    skill_ticks = round(result["duration_s"] / CONTROL_PERIOD_S)
    assert counts["/control/command"] >= skill_ticks
    assert counts["/contacts"] >= skill_ticks


# every grasping skill on its template object from the nominal pose (issue 6);
# exploration_stroke runs on the test finger (test/mapping). feed_forward_grasp's (the SDM tube,
# seed 0) is the first row of test/launch/test_back_to_back_trials.py, run to its end on a
# shared trial graph like this one and compared with the same in-process record in every field
# asserted here and more: not run a second time here (suite time, issue #12 part 6)
@pytest.mark.parametrize("skill", ["reactive_align_grasp", "surface_grasp",
                                   "pinch_grasp", "contact_relative_close", "open_loop_close",
                                   "tactile_force_close", "fingerwalk"])
def test_in_process_and_ros_trials_agree(session, skill):
    obj = get_skill_class(skill).template_object
    # the in-process record, simulated once per session (trial_cache: test_ihy_trials.py and
    # test_back_to_back_trials.py assert on the same trials)
    local = cached_trial(skill, obj, seed=0)
    ros = session.run(plan_trial(skill, obj, seed=0), timeout_s=300.0)
    print(f"{skill} on {obj}: in-process {local['outcome']} in {local['duration_s']:.3f} s, "
          f"rise {local['object_rise_m'] * 1000:.1f} mm, force {local['max_planar_force_n']}; "
          f"ros {ros['outcome']} in {ros['duration_s']:.3f} s, "
          f"rise {ros['object_rise_m'] * 1000:.1f} mm, force {ros['max_planar_force_n']}")
    print(f"  trace {_trace(local)}")
    assert ros["path"] == "ros"
    assert ros["skill_outcome"] == local["skill_outcome"]
    assert ros["outcome"] == local["outcome"]
    assert ros["success"] == local["success"]
    assert ros["shaken"] == local["shaken"]
    assert _trace(ros) == _trace(local)
    assert math.isclose(ros["duration_s"], local["duration_s"], abs_tol=1e-6)
    # both protocols grasp the object (§2.4 lifted out of the mount; §5.4.3 held when shaken)
    assert local["success"], (local["outcome"], local["reason"])
