"""Two hands on one domain (#14 part 5): the default graph started twice, `namespace:=left`
(the i-HY) and `namespace:=right` (the SDM), on the session's one ROS domain.

Relative names keep the graphs apart: /left/sim/tick carries only the left simulator's ticks
(its hand, its tick and sim-time sequence), a GripperCommand goal on
/left/gripper_controller/gripper_cmd moves only the left hand (/left/control/command and
/left/joint_states; the right graph keeps holding), no graph name is left at the root, and
both simulators' frames share /tf and /tf_static under their frame prefixes (left/world ...),
and each status on the shared /diagnostics names its node with the namespace.
Global by convention, and so shared: /clock, /tf, /tf_static, /diagnostics.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path

import launch_fixtures
import pytest
from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand
from diagnostic_msgs.msg import DiagnosticArray
from grasp_interfaces.msg import ArmCommand, ControlCommand, HandCommand, SimTick
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from grasp_nodes.launch import load_graph

pytestmark = pytest.mark.integration
ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_graph = launch_fixtures.start_graph

GRAPH = Path(__file__).resolve().parents[2] / "config" / "graph.yaml"
HANDS = {"left": "ihy", "right": "sdm"}
GLOBAL = {"/clock", "/tf", "/tf_static", "/diagnostics", "/rosout", "/parameter_events"}
NODES = ("sim_bridge", "contact_detector", "skill_executor", "skill_executor_services")
CLOSE_TO_M = 0.02  # GripperCommand position, tendon travel (an empty i-HY close reaches it)
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _graph(ns: str):
    """The default graph in `ns`, without the mapper (nothing here needs it: cheaper)."""
    graph = load_graph(GRAPH, arguments={"namespace": ns, "hand": HANDS[ns], "object": "none"})
    return dataclasses.replace(graph, nodes=tuple(n for n in graph.nodes
                                                  if n.name != "space_sweeper"))


def _moving(cmd: ControlCommand) -> bool:
    """A command that is not 'hold everything' (what an idle executor sends)."""
    return cmd.arm.mode != ArmCommand.MODE_HOLD or any(
        m != HandCommand.MODE_HOLD for m in cmd.hand.modes)


def _largest_travel(states: list[JointState]) -> float:
    """The largest range of any joint's position over `states` (0 if none came)."""
    by_joint: dict[str, list[float]] = defaultdict(list)
    for m in states:
        for name, q in zip(m.name, m.position, strict=False):
            by_joint[name].append(q)
    return max((max(v) - min(v) for v in by_joint.values()), default=0.0)


def test_two_graphs_in_two_namespaces_on_one_domain_do_not_cross_talk(start_graph, ros_probe):
    running = {ns: start_graph(_graph(ns)) for ns in HANDS}  # both start at once
    for r in running.values():
        r.wait_ready(timeout=120.0)
    node = ros_probe.node
    ticks: dict[str, list[SimTick]] = defaultdict(list)
    commands: dict[str, list[ControlCommand]] = defaultdict(list)
    joints: dict[str, list[JointState]] = defaultdict(list)
    descriptions: dict[str, list[str]] = defaultdict(list)
    static: list[TFMessage] = []
    moving: list[TFMessage] = []
    for ns in HANDS:
        node.create_subscription(SimTick, f"/{ns}/sim/tick", ticks[ns].append, RELIABLE)
        node.create_subscription(ControlCommand, f"/{ns}/control/command",
                                 commands[ns].append, RELIABLE)
        node.create_subscription(JointState, f"/{ns}/joint_states", joints[ns].append, RELIABLE)
        node.create_subscription(String, f"/{ns}/robot_description",
                                 lambda m, ns=ns: descriptions[ns].append(m.data), LATCHED)
    diagnostics: list[DiagnosticArray] = []
    node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, RELIABLE)
    node.create_subscription(TFMessage, "/tf_static", static.append, LATCHED)
    node.create_subscription(TFMessage, "/tf", moving.append, RELIABLE)
    assert ros_probe.spin_until(lambda: all(len(ticks[ns]) >= 20 for ns in HANDS), 60.0)

    # a goal to the left hand only, by the MoveIt default name in the left namespace
    client = ActionClient(node, GripperCommand, "/left/gripper_controller/gripper_cmd")
    assert ros_probe.spin_until(client.server_is_ready, 60.0), "no left gripper action"
    before = {ns: len(commands[ns]) for ns in HANDS}
    goal = GripperCommand.Goal()
    goal.command.position, goal.command.max_effort = CLOSE_TO_M, 0.0
    sent = client.send_goal_async(goal)
    assert ros_probe.spin_until(sent.done, 60.0) and sent.result().accepted
    result = sent.result().get_result_async()
    assert ros_probe.spin_until(result.done, 120.0), "no GripperCommand result"
    done = result.result()
    print(f"left close: position {done.result.position * 1e3:.1f} mm, reached_goal "
          f"{done.result.reached_goal}; ticks seen left {len(ticks['left'])}, right "
          f"{len(ticks['right'])}")
    assert done.status == GoalStatus.STATUS_SUCCEEDED and done.result.reached_goal
    ros_probe.spin_until(lambda: False, 0.5)  # the last ticks and frames in

    # each namespace's ticks are its own simulator's: its hand, one tick/sim-time sequence
    for ns, hand in HANDS.items():
        seen = ticks[ns]
        assert {t.hand for t in seen} == {hand}, ns
        assert {t.epoch for t in seen} == {0}, ns
        numbers = [t.tick for t in seen]
        assert numbers == sorted(numbers), f"{ns}: ticks of two simulators interleaved"
        assert all(abs(t.sim_time_s - t.tick * t.period_s) < 1e-6 for t in seen), ns
    # the goal moved the left hand, and only it: the right executor held throughout
    assert any(_moving(c) for c in commands["left"][before["left"]:])
    assert len(commands["right"]) > before["right"] + 10, "the right graph stopped ticking"
    assert not any(_moving(c) for c in commands["right"]), "the right hand was commanded"
    assert {c.epoch for c in commands["left"]} == {0}
    travel = {ns: _largest_travel(joints[ns]) for ns in HANDS}
    print(f"largest joint travel seen (rad or m): {travel}")
    assert travel["left"] > 0.1 and travel["right"] < 0.01, travel

    # every name a node of a graph publishes, subscribes or serves is in its namespace or global
    # (asked per node: a killed earlier test's graph may linger in discovery, not in these)
    for ns in HANDS:
        names: set[str] = set()
        for name in NODES:
            for query in (node.get_publisher_names_and_types_by_node,
                          node.get_subscriber_names_and_types_by_node,
                          node.get_service_names_and_types_by_node):
                names |= {n for n, _ in query(name, f"/{ns}")}
        stray = sorted(n for n in names - GLOBAL if not n.startswith(f"/{ns}/"))
        assert not stray, (ns, stray)
        assert {f"/{ns}/sim/tick", f"/{ns}/contacts", f"/{ns}/control/command",
                f"/{ns}/skills/surface_grasp", f"/{ns}/sim/load_scene"} <= names, ns
    # the global /diagnostics: each status names its graph's node and topics
    status = {st.name for m in diagnostics for st in m.status}
    assert all(n.startswith(("left/", "right/")) for n in status), sorted(status)
    for ns in HANDS:
        assert f"{ns}/contact_detector: /{ns}/sim/tick" in status, sorted(status)
        assert f"{ns}/contact_detector: processing" in status, sorted(status)
    # one URDF each (unprefixed link names, as robot_state_publisher's frame_prefix leaves it)
    assert all(len(descriptions[ns]) == 1 and "<robot" in descriptions[ns][0] for ns in HANDS)

    # the frames: every frame on /tf and /tf_static carries its graph's prefix
    frames = {ns: set() for ns in HANDS}
    for msg in (*static, *moving):
        for t in msg.transforms:
            prefix = t.header.frame_id.split("/", 1)[0]
            assert prefix in HANDS and t.child_frame_id.startswith(prefix + "/"), (
                t.header.frame_id, t.child_frame_id)
            frames[prefix].add(t.child_frame_id)
    for ns in HANDS:
        assert {f"{ns}/arm_base", f"{ns}/overhead_camera"} <= frames[ns], sorted(frames[ns])
    assert all(r.returncode is None for r in running.values())
