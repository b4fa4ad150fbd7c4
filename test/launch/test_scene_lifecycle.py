"""Scene and skill lifecycle on a running graph: scene changes, busy refusals, watchdog (#16).

Reproduces what a client saw on the default graph: after /sim/load_scene an empty
/skills/surface_grasp never answered and /sim/tick re-announced tick 0 forever (every node took
the new scene's tick 0 for a repeat of an old tick, test/test_tick_epochs.py); after
/sim/reset perception saw a stale image; load_scene swapped the scene under a running skill;
nothing ended a skill when the ticks stopped. Each test talks to the graph only as a client
does: services, /sim/tick, /skills/state, /control/command, /camera/overhead/image_raw.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
from pathlib import Path

import launch_fixtures
import pytest
from grasp_interfaces.msg import (
    ArmCommand,
    ContactState,
    ControlCommand,
    ObjectEstimate,
    SimTick,
    SkillFeedback,
)
from grasp_interfaces.srv import LoadScene, ResetScene, RunSkill
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from grasp_nodes.experiments.trial import plan_trial
from grasp_nodes.experiments.trial_ros import trial_graph
from grasp_nodes.launch import load_graph
from grasp_nodes.nodes.robot_frames import LATCHED_QOS, TF_QOS

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_graph = launch_fixtures.start_graph

pytestmark = pytest.mark.integration

DEFAULT_GRAPH = Path(__file__).resolve().parents[2] / "config" / "graph.yaml"
ANSWER_S = 300.0  # wall bound for any answer: "never answered" is the failure looked for
WRENCH_CENTROID_M = 0.06  # the L-shaped wrench's blob centroid lies off its origin (at 0, 0)
TICK_TIMEOUT_S = 1.0  # the executor's watchdog in the stall test (default 5 s)


def _target_request(target, timeout_s: float = 0.0) -> RunSkill.Request:
    req = RunSkill.Request(has_target=True, timeout_s=float(timeout_s))
    x, y, z, yaw = target
    req.target.position.x, req.target.position.y, req.target.position.z = x, y, z
    req.target.orientation.z, req.target.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return req


def _short(timeout_s: float) -> RunSkill.Request:
    """An empty request (perception) that ends on the skill's own time limit."""
    return RunSkill.Request(timeout_s=timeout_s)


class GraphClient:
    """Services of a running graph, and what it publishes, from the test's probe node."""

    def __init__(self, probe) -> None:
        self.probe = probe
        self.ticks: list[SimTick] = []
        self.states: list[SkillFeedback] = []
        self.commands: list[ControlCommand] = []
        self.images: list[Image] = []
        deep = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        node = probe.node
        node.create_subscription(SimTick, "/sim/tick", self.ticks.append, deep)
        node.create_subscription(SkillFeedback, "/skills/state", self.states.append, 100)
        node.create_subscription(ControlCommand, "/control/command", self.commands.append, deep)
        node.create_subscription(Image, "/camera/overhead/image_raw", self.images.append, 10)
        self.estimates: list[ObjectEstimate] = []
        self.estimate_frames: list = []  # /tf transforms to object_estimate
        node.create_subscription(ObjectEstimate, "/perception/object_estimate",
                                 self.estimates.append, LATCHED_QOS)
        node.create_subscription(TFMessage, "/tf", lambda m: self.estimate_frames.extend(
            t for t in m.transforms if t.child_frame_id == "object_estimate"), TF_QOS)
        self._clients: dict[str, object] = {}
        self._states_before_run = 0

    def call_async(self, srv_type, name: str, request):
        if name not in self._clients:
            cli = self.probe.node.create_client(srv_type, name)
            assert self.probe.spin_until(cli.service_is_ready, 60.0), f"{name} not available"
            self._clients[name] = cli
        return self._clients[name].call_async(request)

    def wait(self, future, timeout: float = ANSWER_S):
        assert self.probe.spin_until(future.done, timeout), "no answer"
        return future.result()

    def call(self, srv_type, name: str, request, timeout: float = ANSWER_S):
        return self.wait(self.call_async(srv_type, name, request), timeout)

    def load(self, hand: str, spec: str, mount: str = "free", x: float = 0.0,
             abort_running: bool = False, **scene) -> LoadScene.Response:
        req = LoadScene.Request(abort_running=abort_running)
        req.scene.hand, req.scene.object.spec, req.scene.object.mount = hand, spec, mount
        req.scene.object.pose.position.x = x
        req.scene.object.pose.orientation.w = 1.0
        for key, value in scene.items():
            setattr(req.scene, key, value)
        return self.call(LoadScene, "/sim/load_scene", req)

    def reset(self, abort_running: bool = False) -> ResetScene.Response:
        return self.call(ResetScene, "/sim/reset", ResetScene.Request(abort_running=abort_running))

    def run_async(self, skill: str, request: RunSkill.Request):
        self._states_before_run = len(self.states)  # wait_busy looks at this run's states
        return self.call_async(RunSkill, f"/skills/{skill}", request)

    def cancel(self) -> Trigger.Response:
        return self.call(Trigger, "/skills/cancel", Trigger.Request())

    def wait_busy(self, skill: str, elapsed_s: float = 0.3) -> None:
        """Until the run started last reports `skill` busy for `elapsed_s` of sim time."""
        n = self._states_before_run
        assert self.probe.spin_until(
            lambda: any(s.busy and s.skill == skill and s.elapsed_s >= elapsed_s
                        for s in self.states[n:]), 120.0), f"{skill} never reported busy"

    def wait_loop_closed(self) -> None:
        """Until the contact detector has answered a tick, so a skill's first tick can be
        answered at once. wait_ready sees every node, topic and service, not that each
        subscription has matched its publisher: under load the detector answered tick 0 up to
        1.8 s later (the simulator re-announces it every 0.5 s until then)."""
        answered: list[ContactState] = []
        deep = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        sub = self.probe.node.create_subscription(ContactState, "/contacts", answered.append,
                                                  deep)
        try:
            assert self.probe.spin_until(lambda: bool(answered), 120.0), "no /contacts"
        finally:
            self.probe.node.destroy_subscription(sub)

    def wait_ticks_resumed(self) -> None:
        """Until the simulator steps again after a SIGCONT: a /sim/tick past every tick so far.
        The command the executor sent while the simulator was stopped can be lost; its re-sent
        copies (the answer to the re-announced tick) are delivered in order behind it (reliable
        QoS), so the simulator steps only once the DDS writer's heartbeat has repaired it:
        with Fast DDS' 3 s default, 0.02-0.06 s after SIGCONT mostly, 1.0 s and more in 3 of
        22 runs (load ~10), which a run started at once turned into a 1 s watchdog "stall";
        the shipped profile's 0.1 s heartbeat bounds it (config/fastdds_localhost.xml)."""
        last = max(((t.epoch, t.tick) for t in self.ticks), default=(-1, -1))
        assert self.probe.spin_until(
            lambda: any((t.epoch, t.tick) > last for t in self.ticks), 30.0), "no new tick"

    def wait_idle_state(self) -> None:
        """An idle /skills/state after everything so far (the executor's 1 Hz idle report)."""
        n = len(self.states)
        assert self.probe.spin_until(
            lambda: any(not s.busy and s.state == "idle" for s in self.states[n:]), 30.0)

    def epoch_of(self, message: str) -> int:
        """The epoch a successful load/reset answer names ("..., epoch N")."""
        return int(message.split("epoch ")[1].split()[0].rstrip(",;()"))


def _is_safe_stop(cmd: ControlCommand) -> bool:
    return cmd.arm.mode == ArmCommand.MODE_STOP and all(v == 0.0 for v in cmd.hand.setpoints)


def _assert_accepted(resp, *outcomes: str) -> None:
    assert resp.accepted, resp.result.reason
    assert resp.result.outcome in outcomes, (resp.result.outcome, resp.result.reason)


def test_default_graph_load_scene_reset_and_busy_scene_changes(start_graph, ros_probe):
    running = start_graph(load_graph(DEFAULT_GRAPH))
    running.wait_ready(180.0)
    graph = GraphClient(ros_probe)

    # the reported wedge: load_scene, then an empty surface_grasp that never answered
    loaded = graph.load("ihy", "allen_wrench")
    assert loaded.success, loaded.message
    grasp = graph.wait(graph.run_async("surface_grasp", RunSkill.Request()))
    _assert_accepted(grasp, "success")
    print(f"after load_scene: {grasp.result.outcome} in {grasp.result.duration_s:.2f} s sim")
    # what perception believed, in the TF tree: a message in world and the frame on /tf
    assert graph.probe.spin_until(lambda: graph.estimates and graph.estimate_frames, 10.0)
    est, frame = graph.estimates[-1], graph.estimate_frames[-1]
    assert est.header.frame_id == frame.header.frame_id == "world"
    assert math.hypot(est.centroid.x, est.centroid.y) < WRENCH_CENTROID_M, est.centroid
    t = frame.transform.translation
    assert (t.x, t.y, t.z) == (est.centroid.x, est.centroid.y, est.centroid.z)

    # the wrench is in the hand now (painted out of the image): after the reset perception
    # must see the reset scene's own image, rendered at its tick 0, not the last one before
    n_images = len(graph.images)
    reset = graph.reset()
    assert reset.success, reset.message
    epoch = graph.epoch_of(reset.message)
    again = graph.wait(graph.run_async("surface_grasp", _short(0.3)))
    _assert_accepted(again, "timeout")  # accepted = segmentation found the wrench again
    zero = next(t for t in graph.ticks if t.epoch == epoch and t.tick == 0)
    fresh = [m for m in graph.images[n_images:] if m.header.stamp == zero.header.stamp]
    assert fresh, "no overhead image rendered at the reset scene's tick 0"
    assert zero.sim_time_s == 0.0 and zero.epoch_start.sec > 0  # ROS time ran on

    # a scene change while a skill runs: refused, the skill goes on ...
    plan = plan_trial("surface_grasp", "allen_wrench")
    running_skill = graph.run_async("surface_grasp", _target_request(plan.target))
    graph.wait_busy("surface_grasp")
    refused = graph.load("ihy", "tape_roll")
    assert not refused.success and "busy" in refused.message, refused.message
    assert not graph.reset().success
    assert not running_skill.done()
    # ... unless asked to abort it: the safe stop runs on the old scene, then it changes
    n_cmds = len(graph.commands)
    swapped = graph.load("ihy", "tape_roll", abort_running=True)
    assert swapped.success, swapped.message
    new_epoch = graph.epoch_of(swapped.message)
    aborted = graph.wait(running_skill)
    _assert_accepted(aborted, "aborted")
    assert "scene change" in aborted.result.reason
    graph.probe.spin_until(lambda: False, 0.5)
    old_cmds = [c for c in graph.commands[n_cmds:] if c.epoch < new_epoch]
    first_stop = next(i for i, c in enumerate(old_cmds) if _is_safe_stop(c))
    after = old_cmds[first_stop:]
    stops = next((i for i, c in enumerate(after) if not _is_safe_stop(c)), len(after))
    assert stops >= 50  # SAFE_OPEN_S = 0.5 s of 10 ms ticks, before the scene changed
    # then the idle executor's holds until the change: no motion of the old scene any more
    assert all(_is_safe_stop(c) or c.arm.mode == ArmCommand.MODE_HOLD for c in after)
    # and the new scene serves: perception finds the tape roll
    _assert_accepted(graph.wait(graph.run_async("contact_relative_close", _short(0.3))),
                     "timeout")
    assert running.returncode is None


def _stall_graph(plan):
    graph = trial_graph(plan)
    nodes = tuple(dataclasses.replace(n, parameters={**n.parameters,
                                                     "tick_timeout_s": TICK_TIMEOUT_S})
                  if n.name == "skill_executor" else n for n in graph.nodes)
    return dataclasses.replace(graph, nodes=nodes)


def test_stalled_simulator_ends_the_skill_stalled_and_cancel_ends_busy(start_graph, ros_probe):
    plan = plan_trial("feed_forward_grasp", "pvc_tube")
    running = start_graph(_stall_graph(plan))
    running.wait_ready(120.0)
    graph = GraphClient(ros_probe)
    graph.wait_loop_closed()  # the ticks must flow before the test stops them
    sim = running.pids()["sim_bridge"]
    for bad in (-5.0, math.nan, math.inf):  # RunSkill: 0 = default; negative/non-finite refused
        resp = graph.wait(graph.run_async("feed_forward_grasp",
                                          _target_request(plan.target, timeout_s=bad)))
        assert not resp.accepted and "timeout_s" in resp.result.reason, resp.result.reason
    try:
        # the ticks stop under a running skill: it ends "stalled", the executor is idle
        first = graph.run_async("feed_forward_grasp", _target_request(plan.target))
        graph.wait_busy("feed_forward_grasp")
        os.kill(sim, signal.SIGSTOP)
        resp = graph.wait(first, 60.0)
        _assert_accepted(resp, "stalled")
        assert "no control tick" in resp.result.reason
        assert not resp.result.success
        graph.wait_idle_state()
        assert not graph.cancel().success  # nothing runs any more
        os.kill(sim, signal.SIGCONT)
        graph.wait_ticks_resumed()

        # cancel while the ticks are gone: it answers once the watchdog has ended the skill
        second = graph.run_async("feed_forward_grasp", _target_request(plan.target))
        graph.wait_busy("feed_forward_grasp")
        os.kill(sim, signal.SIGSTOP)
        cancelled = graph.cancel()
        assert cancelled.success, cancelled.message
        assert "stalled" in cancelled.message  # the run had ended when cancel answered
        _assert_accepted(graph.wait(second, 60.0), "stalled")
        os.kill(sim, signal.SIGCONT)
        graph.wait_ticks_resumed()

        # cancel with ticks running ends busy after the safe stop, then the graph serves
        third = graph.run_async("feed_forward_grasp", _target_request(plan.target))
        graph.wait_busy("feed_forward_grasp")
        cancelled = graph.cancel()
        assert cancelled.success and "aborted" in cancelled.message, cancelled.message
        assert graph.wait(third, 10.0).result.outcome == "aborted"
        _assert_accepted(graph.wait(graph.run_async(
            "feed_forward_grasp", _target_request(plan.target, timeout_s=0.2))), "timeout")
    finally:
        os.kill(sim, signal.SIGCONT)
    assert running.returncode is None
