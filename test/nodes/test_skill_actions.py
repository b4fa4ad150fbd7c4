"""The skill executor's actions through the real graph, with rclpy's own ActionClient (a client
this package did not write): /skills/surface_grasp/run (grasp_interfaces/action/RunSkill) and
/gripper_controller/gripper_cmd (control_msgs/action/GripperCommand).

The module's tests share one trial graph (sim_bridge in lockstep, contact_detector,
skill_executor, each its own process) on the i-HY; each test loads its own scene through
/sim/load_scene first (a loaded scene is what a fresh graph gives:
test/launch/test_back_to_back_trials.py): surface_grasp on the allen wrench (§6.3.1), and the
GripperCommand close on the tape roll (§5.4.3) with the palm started at open_loop_close's
closing pose.
"""

from __future__ import annotations

import dataclasses
import math
import time

import launch_fixtures
import pytest
from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand
from geometry_msgs.msg import PoseStamped
from grasp_interfaces.action import RunSkill
from grasp_interfaces.msg import ArmCommand, ControlCommand, SceneSpec
from grasp_interfaces.srv import LoadScene
from grasp_interfaces.srv import RunSkill as RunSkillSrv
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from grasp_nodes.experiments.trial import plan_trial
from grasp_nodes.experiments.trial_ros import trial_graph
from nodes.offline_executor import executor_node
from sim_bridge.hands.base import create_hand

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_module_graph = launch_fixtures.start_module_graph
load_plan_scene = launch_fixtures.load_plan_scene

pytestmark = pytest.mark.integration

IHY = create_hand("ihy").info()
RUN_TIMEOUT_S = 180.0  # wall; surface_grasp is ~10 s of sim time
EFFORT_N = 20.0  # GripperCommand max_effort on the tape roll (tendon tension)
FEEDBACK_EVERY = 10  # the node's default action_feedback_every (10 ms ticks: 10 Hz)


class Recorder:
    """/control/command with the wall time each arrived; what the hand and arm did (the
    proximal encoders, /hand/joint_states, and /arm/pose), with their wall times."""

    def __init__(self, probe) -> None:
        self.commands: list[tuple[float, ControlCommand]] = []
        self.encoders: list[tuple[float, JointState]] = []
        self.poses: list[tuple[float, PoseStamped]] = []
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        probe.node.create_subscription(
            ControlCommand, "/control/command",
            lambda m: self.commands.append((time.monotonic(), m)), qos)
        probe.node.create_subscription(
            JointState, "/hand/joint_states",
            lambda m: self.encoders.append((time.monotonic(), m)), qos)
        probe.node.create_subscription(
            PoseStamped, "/arm/pose", lambda m: self.poses.append((time.monotonic(), m)), qos)

    def hand_and_arm_after(self, wall_from: float, sim_s: float) -> tuple[float, float]:
        """(the largest proximal angle at the last encoder reading, rad; how far the arm
        moved over its readings from `sim_s` of simulated time after the first one received
        at or after wall time `wall_from`, m). Simulated, not wall, time: the lockstep graph
        runs at whatever speed the machine and transport allow."""
        q = max(abs(v) for v in self.encoders[-1][1].position)
        stamps = [(w, m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m)
                  for w, m in self.poses]
        t0 = next(t for w, t, _ in stamps if w >= wall_from)
        xyz = [(m.pose.position.x, m.pose.position.y, m.pose.position.z)
               for _, t, m in stamps if t >= t0 + sim_s]
        assert xyz, f"no arm pose {sim_s} s of simulated time after the first at {t0:.2f} s"
        moved = max(math.dist(a, xyz[-1]) for a in xyz)
        return q, moved


def _is_safe_stop(cmd: ControlCommand) -> bool:
    """Arm stopped, every i-HY tendon servo at zero travel (the hand open)."""
    return (cmd.arm.mode == ArmCommand.MODE_STOP
            and set(cmd.hand.actuator_names) == set(IHY.actuators)
            and all(v == 0.0 for v in cmd.hand.setpoints))


def _client(probe, action_type, name: str) -> ActionClient:
    client = ActionClient(probe.node, action_type, name)
    assert probe.spin_until(client.server_is_ready, 60.0), f"no action server {name}"
    return client


def _send(probe, client: ActionClient, goal, feedback: list | None = None):
    """The goal handle once the server answered the goal request."""
    future = client.send_goal_async(  # keep the action's Feedback (of the FeedbackMessage)
        goal, feedback_callback=None if feedback is None else lambda m: feedback.append(
            m.feedback))
    assert probe.spin_until(future.done, 60.0), "no goal response"
    return future.result()


def _result(probe, handle, timeout: float = RUN_TIMEOUT_S):
    future = handle.get_result_async()
    assert probe.spin_until(future.done, timeout), "no action result in time"
    return future.result()


@pytest.fixture(scope="module")
def graph(start_module_graph):
    """One trial graph for the module's tests (issue #12: one launch, scenes by load_scene)."""
    running = start_module_graph(trial_graph(plan_trial("surface_grasp", "allen_wrench")))
    running.wait_ready(90.0)
    return running


def _skill_goal(target) -> RunSkill.Goal:
    goal = RunSkill.Goal(has_target=True)
    x, y, z, yaw = target
    goal.target.position.x, goal.target.position.y, goal.target.position.z = x, y, z
    goal.target.orientation.z, goal.target.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return goal


def _gripper_goal(position: float, max_effort: float) -> GripperCommand.Goal:
    goal = GripperCommand.Goal()
    goal.command.position, goal.command.max_effort = position, max_effort
    return goal


# These two come first: the remap test starts a skill executor in this process on the session
# domain, which must not share it with the module graph's (started by the first test below
# and stopped after the last).
@pytest.mark.integration
def test_the_gripper_action_name_is_remappable(ros_domain):
    from rclpy.action import get_action_server_names_and_types_by_node

    with executor_node(ros_domain, use_global_arguments=False, cli_args=[
            "--ros-args", "-r", "/gripper_controller/gripper_cmd:=/left_hand/gripper_cmd"]) as node:
        host = node._service_host.node
        names: set[str] = set()
        deadline = time.monotonic() + 30.0  # discovery under load (10 s ran out at load 11)
        while "/left_hand/gripper_cmd" not in names and time.monotonic() < deadline:
            names = {n for n, _ in get_action_server_names_and_types_by_node(
                host, host.get_name(), host.get_namespace())}
            time.sleep(0.1)
        assert "/left_hand/gripper_cmd" in names, names
        assert "/gripper_controller/gripper_cmd" not in names
        assert "/skills/surface_grasp/run" in names


@pytest.mark.unit
def test_remapped_applies_the_first_matching_rule():
    from grasp_nodes.nodes.skill_actions import remapped

    rules = ["-r", "/a/b:=/c/d", "-r", "gripper_cmd:=other", "-r", "/a/b:=/never"]
    assert remapped("/a/b", rules) == "/c/d"
    assert remapped("/hand/gripper_cmd", rules, "/hand") == "/hand/other"
    assert remapped("/x", rules) == "/x" and remapped("/a/b", []) == "/a/b"


def test_run_skill_action_feedback_busy_and_cancel(graph, ros_probe):
    plan = plan_trial("surface_grasp", "allen_wrench")
    running = graph
    load_plan_scene(ros_probe, plan)
    recorder = Recorder(ros_probe)
    client = _client(ros_probe, RunSkill, "/skills/surface_grasp/run")

    # a whole run: feedback at the control tick (decimated), then the result
    feedback: list = []
    handle = _send(ros_probe, client, _skill_goal(plan.target), feedback)
    assert handle.accepted
    done = _result(ros_probe, handle)
    res = done.result.result
    print(f"surface_grasp by action: {res.outcome} ({res.reason}), {res.duration_s:.2f} s "
          f"sim, {len(feedback)} feedback messages, states "
          f"{sorted({f.feedback.state for f in feedback})}")
    assert res.skill == "surface_grasp"
    assert res.outcome == "success", (res.outcome, res.reason)
    assert done.status == GoalStatus.STATUS_SUCCEEDED
    assert feedback and all(f.feedback.skill == "surface_grasp" for f in feedback)
    assert any(f.feedback.busy for f in feedback)
    # decimated: about one per FEEDBACK_EVERY ticks of 10 ms, not one per tick
    expected = res.duration_s / (0.01 * FEEDBACK_EVERY)
    assert 0.5 * expected <= len(feedback) <= 1.5 * expected + 2, (len(feedback), expected)

    # a second goal while one runs is rejected; the service says why (one code path)
    feedback = []
    first = _send(ros_probe, client, _skill_goal(plan.target), feedback)
    assert first.accepted
    # mid-run with the hand closed on the wrench and the arm lifting it: the abort must open
    # the one and stop the other
    assert ros_probe.spin_until(lambda: any(f.feedback.state == "lift" for f in feedback),
                                90.0), "the second run never reached its lift"
    second = _send(ros_probe, client, _skill_goal(plan.target))
    assert not second.accepted
    busy = ros_probe.call(RunSkillSrv, "/skills/surface_grasp",
                          RunSkillSrv.Request(**{k: getattr(_skill_goal(plan.target), k)
                                                 for k in ("has_target", "target")}), 30.0)
    assert busy is not None and not busy.accepted and "busy" in busy.result.reason

    # cancel mid-run: acknowledged at once, then the safe stop (arm stopped, hand open)
    q_closed = max(abs(v) for v in recorder.encoders[-1][1].position)
    sent = time.monotonic()
    cancel = first.cancel_goal_async()
    assert ros_probe.spin_until(cancel.done, 10.0), "no cancel response"
    acked = time.monotonic()
    assert len(cancel.result().goals_canceling) == 1
    done = _result(ros_probe, first, 60.0)
    res = done.result.result
    assert done.status == GoalStatus.STATUS_CANCELED, (done.status, res.outcome, res.reason)
    assert res.outcome == "aborted" and "cancel" in res.reason
    ros_probe.spin_until(lambda: False, 1.0)  # the last commands arrive
    cmds = [c for _, c in recorder.commands]
    first_stop = next(i for i, (w, c) in enumerate(recorder.commands)
                      if w >= sent and c.arm.mode == ArmCommand.MODE_STOP)
    late = [c.tick for w, c in recorder.commands[:first_stop] if w >= acked]
    after = cmds[first_stop:]
    print(f"cancel acknowledged after {1000 * (acked - sent):.0f} ms wall; {len(late)} "
          f"commands arrived after the acknowledgement before the stop; {len(after)} "
          f"safe-stop commands")
    assert acked - sent < 2.0
    assert len(late) <= 2  # one control tick (+ one in flight)
    assert all(_is_safe_stop(c) for c in after), [(c.tick, c.arm.mode) for c in after]
    assert len(after) >= 50  # SAFE_OPEN_S = 0.5 s of 10 ms ticks
    # and the hand did open, the arm did stop: the measured state, not only the commands
    wall_stop = recorder.commands[first_stop][0]
    q_open, moved = recorder.hand_and_arm_after(wall_stop, 0.5)
    print(f"largest proximal angle at the cancel {math.degrees(q_closed):.1f} deg, 0.5 s after "
          f"the safe stop began {math.degrees(q_open):.1f} deg; the arm moved "
          f"{1000 * moved:.2f} mm since then")
    assert q_closed > math.radians(15.0), q_closed  # it was holding the wrench
    assert q_open < math.radians(5.0), q_open  # back at the open stop (q = 0)
    assert moved < 1e-3, moved
    assert running.returncode is None


def test_gripper_command_stalls_on_the_tape_roll_and_reaches_an_empty_close(graph, ros_probe):
    plan = plan_trial("open_loop_close", "tape_roll")
    at_object = dataclasses.replace(plan, start=plan.target)  # palm where the close happens
    running = graph
    load_plan_scene(ros_probe, at_object)
    client = _client(ros_probe, GripperCommand, "/gripper_controller/gripper_cmd")
    travel_max = float(IHY.params["travel_max"])

    # out of range: rejected, and the node keeps serving
    assert not _send(ros_probe, client, _gripper_goal(travel_max + 0.01, 10.0)).accepted
    assert not _send(ros_probe, client, _gripper_goal(0.02, -1.0)).accepted

    # close on the tape roll: the fingers stop on contact at the effort limit
    feedback: list = []
    handle = _send(ros_probe, client, _gripper_goal(travel_max, EFFORT_N), feedback)
    assert handle.accepted
    assert not _send(ros_probe, client, _gripper_goal(0.0, 0.0)).accepted  # busy
    done = _result(ros_probe, handle, 120.0)
    r = done.result
    print(f"close on the tape roll: position {r.position * 1000:.1f} mm, effort "
          f"{r.effort:.1f} N, stalled {r.stalled}, reached_goal {r.reached_goal}, "
          f"{len(feedback)} feedback")
    assert done.status == GoalStatus.STATUS_SUCCEEDED
    assert r.stalled and not r.reached_goal
    # at the limit: 20 Hz load samples; a finger above it by 10 % lets tendon out (GIVE_WAY)
    assert 0.8 * EFFORT_N <= r.effort <= 1.2 * EFFORT_N, r.effort
    assert r.position < travel_max - 0.005  # stopped on the object, well short of closed
    assert feedback

    # open again: reached
    done = _result(ros_probe, _send(ros_probe, client, _gripper_goal(0.0, 0.0)), 120.0)
    assert done.status == GoalStatus.STATUS_SUCCEEDED and done.result.reached_goal

    # a gripper motion is a run like a skill: a skill goal meanwhile is rejected, and cancel
    # is the safe abort (arm stopped, hand opened)
    recorder = Recorder(ros_probe)
    feedback = []
    handle = _send(ros_probe, client, _gripper_goal(travel_max, EFFORT_N), feedback)
    assert handle.accepted
    skills = _client(ros_probe, RunSkill, "/skills/open_loop_close/run")
    assert not _send(ros_probe, skills, _skill_goal(plan.target)).accepted
    assert ros_probe.spin_until(lambda: bool(feedback), 30.0)
    sent = time.monotonic()
    cancel = handle.cancel_goal_async()
    assert ros_probe.spin_until(cancel.done, 10.0) and cancel.result().goals_canceling
    done = _result(ros_probe, handle, 60.0)
    assert done.status == GoalStatus.STATUS_CANCELED
    assert not done.result.stalled and not done.result.reached_goal
    ros_probe.spin_until(lambda: False, 1.0)
    after = [c for w, c in recorder.commands if w >= sent]
    stops = [i for i, c in enumerate(after) if c.arm.mode == ArmCommand.MODE_STOP]
    assert stops and all(_is_safe_stop(c) for c in after[stops[0]:])
    assert len(after) - stops[0] >= 50

    # the same close with nothing in the hand: reached_goal, not stalled
    scene = SceneSpec(hand=plan.hand, arm=plan.arm, arm_start=list(plan.target))
    scene.object.spec = "none"
    loaded = ros_probe.call(LoadScene, "/sim/load_scene", LoadScene.Request(scene=scene), 60.0)
    assert loaded is not None and loaded.success, loaded
    # max_effort 0 = the servos' limit: the free fingers' springs alone pull the tendon to
    # ~10 N by 12 mm of travel (T r_prox = k_prox q + preload), which a low limit would stop
    position = 0.02
    done = _result(ros_probe, _send(ros_probe, client, _gripper_goal(position, 0.0)), 120.0)
    r = done.result
    print(f"empty close: position {r.position * 1000:.1f} mm, effort {r.effort:.1f} N, "
          f"stalled {r.stalled}, reached_goal {r.reached_goal}")
    assert done.status == GoalStatus.STATUS_SUCCEEDED
    assert r.reached_goal and not r.stalled
    assert abs(r.position - position) <= 0.001
    assert running.returncode is None
