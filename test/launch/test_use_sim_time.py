"""use_sim_time (#14 part 5): the default graph started with the launcher's use_sim_time:=true
stamps with the simulator's /clock; with the default (false) the nodes' own clocks stay wall
time. Either way /contacts carries its tick's SimTick stamp and the simulator keeps stepping
(its timer and the watchdogs run on the steady clock, grasp_nodes.nodes.runtime.wall_timer).
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import launch_fixtures
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from grasp_interfaces.msg import ContactState, MapSnapshot, SimTick, SkillFeedback
from rcl_interfaces.srv import GetParameters
from rosgraph_msgs.msg import Clock

from grasp_nodes.launch import load_graph

pytestmark = pytest.mark.integration
ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_graph = launch_fixtures.start_graph

GRAPH = Path(__file__).resolve().parents[2] / "config" / "graph.yaml"
NODES = ("sim_bridge", "contact_detector", "space_sweeper", "skill_executor")
WALL_EPOCH_S = 1.0e9  # 2001: a stamp past this is wall time; the simulator's starts at 0


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@pytest.mark.parametrize("use_sim_time", ["true", "false"])
def test_nodes_stamp_with_clock_under_use_sim_time(start_graph, ros_probe, use_sim_time):
    graph = load_graph(GRAPH, arguments={"use_sim_time": use_sim_time})
    running = start_graph(graph)
    running.wait_ready(timeout=120.0)
    sim = use_sim_time == "true"
    for node in NODES:  # the launcher's argument reached every node as the ROS parameter
        answer = ros_probe.call(GetParameters, f"/{node}/get_parameters",
                                GetParameters.Request(names=["use_sim_time"]), 30.0)
        assert answer is not None, f"{node} did not answer"
        assert answer.values[0].bool_value is sim, node

    got: dict[str, list] = {k: [] for k in ("clock", "tick", "contacts", "state", "diag", "map")}
    node = ros_probe.node
    subs = [
        node.create_subscription(Clock, "/clock", got["clock"].append, 100),
        node.create_subscription(SimTick, "/sim/tick", got["tick"].append, 100),
        node.create_subscription(ContactState, "/contacts", got["contacts"].append, 100),
        node.create_subscription(SkillFeedback, "/skills/state", got["state"].append, 100),
        node.create_subscription(DiagnosticArray, "/diagnostics", got["diag"].append, 100),
        node.create_subscription(MapSnapshot, "/map/snapshot", got["map"].append, 10),
    ]
    wall_start = time.time()
    try:
        ros_probe.spin_until(lambda: len(got["state"]) >= 3 and len(got["map"]) >= 2
                             and len(got["diag"]) >= 6, timeout=60.0)
    finally:
        for sub in subs:
            node.destroy_subscription(sub)
    wall_end = time.time()
    assert len(got["tick"]) > 20, "the simulator did not step"  # its timer is steady-clock
    clock = {_ns(m.clock) for m in got["clock"]}
    assert max(clock) < WALL_EPOCH_S * 1e9  # sim time from 0

    # /contacts: the stamp of its own tick, in either mode (a sim stamp = a /clock value)
    ticks = {(m.epoch, m.tick): _ns(m.header.stamp) for m in got["tick"]}
    paired = [(ticks[(c.epoch, c.tick)], _ns(c.header.stamp)) for c in got["contacts"]
              if (c.epoch, c.tick) in ticks]
    assert len(paired) > 10 and all(t == c for t, c in paired)
    # a /clock value the probe saw, or one published before it subscribed: lockstep re-announces
    # tick 0 until the graph answers, so its /contacts (stamp 0) can follow the probe's
    # subscription while /clock 0 preceded it (seen in a clean-clone CI run)
    assert all(c in clock or c < min(clock) for _, c in paired), sorted(c for _, c in paired)[:5]
    stamps = {c for _, c in paired}
    assert len(stamps & clock) >= len(stamps) - 1  # only the tick from before the probe

    # the nodes' own clocks: /clock time with use_sim_time, wall time without
    idle = [_ns(m.header.stamp) for m in got["state"] if m.state == "idle"]
    diag = [_ns(m.header.stamp) for m in got["diag"]]  # contact detector + skill executor
    maps = [_ns(m.header.stamp) for m in got["map"]]
    assert idle and diag and maps
    # the map is in a frame of the TF tree: its root, world (#14 part 3)
    assert {m.header.frame_id for m in got["map"]} == {"world"}
    for name, stamps in (("/skills/state idle", idle), ("/diagnostics", diag),
                         ("/map/snapshot", maps)):
        if sim:
            # a node's ROS time under sim time is the last /clock it received: every stamp
            # is a /clock value the probe saw, or one from before the probe subscribed
            assert all(s in clock or s < min(clock) for s in stamps), (name, stamps[:5])
            assert sum(s in clock for s in stamps) >= len(stamps) - 2, name
        else:
            assert all(wall_start - 5 <= s / 1e9 <= wall_end + 1 for s in stamps), name


def test_a_stalled_simulator_is_reported_with_use_sim_time(start_graph, ros_probe):
    """/clock stops with the simulator; the contact detector's staleness report runs on the
    steady clock and says /sim/tick went silent (issue #16's watchdogs stay wall-clock)."""
    graph = load_graph(GRAPH, arguments={"use_sim_time": "true"})
    running = start_graph(graph)
    running.wait_ready(timeout=120.0)
    sim = running.pids()["sim_bridge"]
    os.kill(sim, signal.SIGSTOP)
    try:
        time.sleep(3.0)  # > stale.wall_error_s (2 s)
        reports: list = []
        sub = ros_probe.node.create_subscription(DiagnosticArray, "/diagnostics",
                                                 reports.append, 10)
        seen = ros_probe.spin_until(lambda: any(
            st.name == "contact_detector: /sim/tick" and st.level == st.ERROR
            for m in reports for st in m.status), timeout=10.0)
        ros_probe.node.destroy_subscription(sub)
    finally:
        os.kill(sim, signal.SIGCONT)
    assert seen, [(st.name, st.message) for m in reports for st in m.status]
    assert ros_probe.wait_for_message(SimTick, "/sim/tick", timeout=20.0) is not None
