"""skill_executor node through the real graph: bad requests, busy, cancel, a dead detector.

The module's tests share one trial graph (sim_bridge in lockstep, contact_detector,
skill_executor, each its own process) for feed_forward_grasp on the SDM hand and the PVC tube
standing in the F/T mount (§2.4 protocol, grasp_nodes.experiments.trial.plan_trial); each test
loads that scene through /sim/load_scene first (what a fresh graph gives:
test/launch/test_back_to_back_trials.py) and talks to the node as a client would:
/skills/<name>, /skills/cancel, /skills/state, /control/command.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal

import launch_fixtures
import pytest
from grasp_interfaces.msg import ArmCommand, ControlCommand, SkillFeedback
from grasp_interfaces.srv import RunSkill
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from grasp_nodes.experiments.trial import plan_trial
from grasp_nodes.experiments.trial_ros import trial_graph
from grasp_nodes.launch import GraphSpec
from sim_bridge.hands.base import create_hand

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_module_graph = launch_fixtures.start_module_graph
load_plan_scene = launch_fixtures.load_plan_scene

pytestmark = pytest.mark.integration

SKILL = "feed_forward_grasp"
SDM = create_hand("sdm").info()
ARM_POSITION, ARM_STOP = ArmCommand.MODE_POSITION, ArmCommand.MODE_STOP
RUN_TIMEOUT_S = 120.0  # wall; a whole feed-forward grasp is ~5 s of sim time
# A valid request cut short by the skill's own timeout (COMMON timeout_s, range 0.1..3600 s):
# the node must accept it and run it; 0.2 s of sim time keeps the check cheap.
SHORT_TIMEOUT_S = 0.2


@pytest.fixture(scope="module")
def plan():
    return plan_trial(SKILL, "pvc_tube")


def _graph(plan, detector_required: bool = True) -> GraphSpec:
    graph = trial_graph(plan)
    if detector_required:
        return graph
    nodes = tuple(dataclasses.replace(n, required=False) if n.name == "contact_detector" else n
                  for n in graph.nodes)
    return dataclasses.replace(graph, nodes=nodes)


@pytest.fixture(scope="module")
def graph(start_module_graph, plan):
    """One graph for the module (issue #12: one launch). Its contact detector is not
    `required`, so that the last test can kill it and see the executor abort the skill while
    the launcher keeps the rest of the graph running (a required node's death stops all)."""
    running = start_module_graph(_graph(plan, detector_required=False))
    running.wait_ready(90.0)
    return running


def _request(target, params: dict[str, str] | None = None, timeout_s: float = 0.0):
    req = RunSkill.Request(has_target=True, timeout_s=float(timeout_s))
    x, y, z, yaw = target
    req.target.position.x, req.target.position.y, req.target.position.z = x, y, z
    req.target.orientation.z, req.target.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    params = params or {}
    req.param_names, req.param_values = list(params), list(params.values())
    return req


class Client:
    """Test-side client of the skill executor, recording /control/command and /skills/state."""

    def __init__(self, probe) -> None:
        self.probe = probe
        self.commands: list[ControlCommand] = []
        self.states: list[SkillFeedback] = []
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        probe.node.create_subscription(ControlCommand, "/control/command",
                                       self.commands.append, qos)
        probe.node.create_subscription(SkillFeedback, "/skills/state", self.states.append, 100)
        self._clients = {}

    def client(self, srv_type, name: str):
        if name not in self._clients:
            cli = self.probe.node.create_client(srv_type, name)
            assert self.probe.spin_until(cli.service_is_ready, 30.0), f"{name} not available"
            self._clients[name] = cli
        return self._clients[name]

    def call_async(self, name: str, request):
        return self.client(RunSkill, name).call_async(request)

    def wait(self, future, timeout: float = RUN_TIMEOUT_S):
        assert self.probe.spin_until(future.done, timeout), "no answer in time"
        return future.result()

    def run(self, name: str, request, timeout: float = RUN_TIMEOUT_S):
        return self.wait(self.call_async(name, request), timeout)

    def cancel(self):
        return self.wait(self.client(Trigger, "/skills/cancel").call_async(Trigger.Request()),
                         10.0)

    def wait_running(self, skill: str, elapsed_s: float = 0.5, timeout: float = 60.0) -> None:
        """Until /skills/state reports `skill` busy for `elapsed_s` of sim time (mid-motion:
        the feed-forward approach takes ~2 s, §2.4 100 mm at 0.05 m/s)."""
        assert self.probe.spin_until(
            lambda: any(s.busy and s.skill == skill and s.elapsed_s >= elapsed_s
                        for s in self.states), timeout), \
            f"{skill} never reported busy for {elapsed_s} s on /skills/state"

    def services(self) -> set[str]:
        return {name for name, _ in self.probe.node.get_service_names_and_types()}


def _assert_refused(resp, *needles: str) -> None:
    assert resp is not None
    assert not resp.accepted, f"accepted: {resp.result.outcome} {resp.result.reason}"
    assert resp.result.outcome == "rejected"
    reason = resp.result.reason.lower()
    for needle in needles:
        assert needle.lower() in reason, f"{needle!r} not in reason {resp.result.reason!r}"


def _assert_serves(client: Client, plan) -> None:
    """A valid request is accepted and actually runs (ends on its own short timeout)."""
    resp = client.run(f"/skills/{SKILL}", _request(plan.target, timeout_s=SHORT_TIMEOUT_S))
    assert resp.accepted, resp.result.reason
    assert resp.result.skill == SKILL
    assert resp.result.outcome == "timeout", (resp.result.outcome, resp.result.reason)
    assert resp.result.state_trace[0].endswith(":move_to_target")


def _is_safe_stop(cmd: ControlCommand) -> bool:
    return (cmd.arm.mode == ARM_STOP and set(cmd.hand.actuator_names) == set(SDM.actuators)
            and all(v == 0.0 for v in cmd.hand.setpoints))


def test_bad_requests_are_refused_and_the_node_keeps_serving(graph, ros_probe, plan):
    running = graph
    load_plan_scene(ros_probe, plan)
    client = Client(ros_probe)
    name = f"/skills/{SKILL}"

    x, y, z, yaw = plan.target
    _assert_refused(client.run(name, _request((math.nan, y, z, yaw)), 30.0), "finite")
    _assert_serves(client, plan)

    _assert_refused(client.run(name, _request((x, y, 5.0, yaw)), 30.0), "workspace")
    _assert_serves(client, plan)

    _assert_refused(client.run(name, _request(plan.target, {"no_such_param": "1.0"}), 30.0),
                    "no_such_param")
    _assert_serves(client, plan)

    _assert_refused(client.run(name, _request(plan.target, {"close_tension_n": "strong"}),
                               30.0), "close_tension_n", "number")
    _assert_serves(client, plan)

    # malformed YAML in a value: still a refusal with a message, not a dead service thread
    _assert_refused(client.run(name, _request(plan.target, {"close_tension_n": "[1,"}), 30.0),
                    "close_tension_n")
    _assert_serves(client, plan)

    # surface_grasp is an i-HY skill (§6.3.1); the loaded hand is the SDM
    _assert_refused(client.run("/skills/surface_grasp", _request(plan.target), 30.0),
                    "surface_grasp", "sdm")
    _assert_serves(client, plan)

    services = client.services()
    assert "/skills/no_such" not in services
    assert name in services and "/skills/cancel" in services

    # after all that, the full grasp still works: lifted out of the mount (§2.4)
    resp = client.run(name, _request(plan.target))
    assert resp.accepted, resp.result.reason
    assert resp.result.outcome == "success", (resp.result.outcome, resp.result.reason)
    print(f"full grasp after the refusals: {resp.result.outcome}, "
          f"{resp.result.duration_s:.2f} s sim, trace {list(resp.result.state_trace)}")
    assert running.returncode is None


def test_busy_refusal_and_cancel(graph, ros_probe, plan):
    running = graph
    load_plan_scene(ros_probe, plan)
    client = Client(ros_probe)
    name = f"/skills/{SKILL}"

    idle = client.cancel()
    assert not idle.success and "no skill" in idle.message

    first = client.call_async(name, _request(plan.target))
    client.wait_running(SKILL)
    second = client.run(name, _request(plan.target), 30.0)
    _assert_refused(second, "busy", SKILL)

    cancelled = client.cancel()
    assert cancelled.success, cancelled.message
    resp = client.wait(first)
    assert resp.accepted
    assert resp.result.outcome == "aborted"
    assert not resp.result.success
    assert "cancel" in resp.result.reason

    # safe abort: every command from the first stop on holds the arm and opens the hand,
    # for SAFE_OPEN_S = 0.5 s of ticks (as the in-process runner), and the last one too
    client.probe.spin_until(lambda: False, 1.0)  # let the last commands arrive
    cmds = client.commands
    first_stop = next(i for i, c in enumerate(cmds) if c.arm.mode == ARM_STOP)
    after = cmds[first_stop:]
    assert all(_is_safe_stop(c) for c in after), [(c.tick, c.arm.mode) for c in after]
    assert len(after) >= 50  # 0.5 s / 10 ms control tick
    moving = [c for c in cmds[:first_stop] if c.arm.mode == ARM_POSITION]
    assert moving, "the skill was cancelled before it moved the arm"
    assert _is_safe_stop(cmds[-1])
    print(f"cancel: {resp.result.reason}; {len(after)} safe-stop commands, "
          f"last tick {cmds[-1].tick}")

    assert not client.cancel().success  # nothing is running any more
    _assert_serves(client, plan)
    assert running.returncode is None


# last: it kills the shared graph's contact detector
def test_dead_contact_detector_aborts_the_skill(graph, ros_probe, plan):
    running = graph
    load_plan_scene(ros_probe, plan)
    client = Client(ros_probe)
    name = f"/skills/{SKILL}"

    first = client.call_async(name, _request(plan.target))
    client.wait_running(SKILL)
    pid = running.pids()["contact_detector"]
    os.kill(pid, signal.SIGKILL)
    resp = client.wait(first, 90.0)
    assert resp.accepted
    assert resp.result.outcome == "aborted", (resp.result.outcome, resp.result.reason)
    assert "contact_detector silent" in resp.result.reason
    print(f"detector killed: {resp.result.reason}")

    assert "contact_detector" not in running.pids()
    assert "skill_executor" in running.pids() and "sim_bridge" in running.pids()
    assert name in client.services()
    client.probe.spin_until(lambda: False, 1.0)
    assert _is_safe_stop(client.commands[-1])
    # still serving: a new request is refused for the same reason, not hung or crashed
    again = client.run(name, _request(plan.target, timeout_s=SHORT_TIMEOUT_S), 60.0)
    assert again.result.outcome == "aborted" and "contact_detector silent" in again.result.reason
