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
start_module_graph = launch_fixtures.start_module_graph

GRAPH = Path(__file__).resolve().parents[2] / "config" / "graph.yaml"
NODES = ("sim_bridge", "contact_detector", "space_sweeper", "skill_executor")
WALL_EPOCH_S = 1.0e9  # 2001: a stamp past this is wall time; the simulator's starts at 0


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _diag_source(msg: DiagnosticArray) -> str:
    """The node that published a /diagnostics array (its statuses are named 'node: ...')."""
    return msg.status[0].name.split(":", 1)[0] if msg.status else ""


def _after_first_clock(stamps: list[int]) -> list[int]:
    """One node's stamps (in arrival order) from its first non-zero one on. Under sim time a
    node's ROS time is 0 until its first /clock arrives, and the contact detector and the
    skill executor publish /diagnostics on a wall timer from start-up, so a clean-clone run saw
    three zero stamps ahead of the /clock ones. Those leading zeros are dropped; a zero after a
    non-zero stamp (the clock fell back to none), or a wall-time stamp, stays (and fails the
    caller's checks)."""
    for i, s in enumerate(stamps):
        if s != 0:
            return stamps[i:]
    return []


@pytest.fixture(scope="module")
def sim_time_graph(start_module_graph):
    """The default graph with use_sim_time:=true, for [true] below and the stalled-simulator
    test after it (one launch for both; the stall test is the last to use it). Requested only
    once the [false] graph, on the same domain, has been stopped."""
    running = start_module_graph(load_graph(GRAPH, arguments={"use_sim_time": "true"}))
    running.wait_ready(timeout=120.0)
    return running


# false first: its graph is stopped before the shared use_sim_time graph starts (one domain)
@pytest.mark.parametrize("use_sim_time", ["false", "true"])
def test_nodes_stamp_with_clock_under_use_sim_time(start_graph, ros_probe, use_sim_time,
                                                   request):
    sim = use_sim_time == "true"
    if sim:
        request.getfixturevalue("sim_time_graph")
    else:
        running = start_graph(load_graph(GRAPH, arguments={"use_sim_time": "false"}))
        running.wait_ready(timeout=120.0)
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

    def per_source() -> dict[str, list[int]]:
        """Each publisher's stamps in arrival order (/diagnostics: one list per node)."""
        out = {"/skills/state idle": [_ns(m.header.stamp) for m in got["state"]
                                      if m.state == "idle"],
               "/map/snapshot": [_ns(m.header.stamp) for m in got["map"]]}
        for m in got["diag"]:
            out.setdefault(f"/diagnostics {_diag_source(m)}", []).append(_ns(m.header.stamp))
        return out

    def enough() -> bool:
        # and the ticks counted below: the idle executor answers 10 lockstep ticks per wall s
        # (idle_real_time_factor 0.1), so the other counts alone could end the wait first
        if not (len(got["state"]) >= 3 and len(got["map"]) >= 2 and len(got["diag"]) >= 6
                and len(got["tick"]) > 20):
            return False
        # under sim time: every publisher heard from has stamped after its first /clock
        return not sim or all(_after_first_clock(v) for v in per_source().values())

    wall_start = time.time()
    try:
        ros_probe.spin_until(enough, timeout=60.0)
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
    # /skills/state idle, /map/snapshot, /diagnostics per node (the contact detector's every
    # 0.5 s; the skill executor's every 5 s, if one came)
    sources = per_source()
    assert all(sources.values()), {k: len(v) for k, v in sources.items()}
    assert any(k.startswith("/diagnostics") for k in sources), sorted(sources)
    # the map is in a frame of the TF tree: its root, world (#14 part 3)
    assert {m.header.frame_id for m in got["map"]} == {"world"}
    for name, stamps in sources.items():
        if sim:
            # a node's ROS time under sim time is the last /clock it received (0 before the
            # first): from its first /clock on, every stamp is a /clock value the probe saw,
            # or one from before the probe subscribed
            stamps = _after_first_clock(stamps)
            assert stamps, name
            # one node's clock never falls back (to 0, no /clock, or an older /clock)
            assert stamps == sorted(stamps), (name, stamps)
            assert all(s in clock or s < min(clock) for s in stamps), (name, stamps[:5])
            # and it followed /clock into the probe's window (a clock stuck at a value from
            # before the probe would pass the checks above); how many stamps came from before
            # the probe's /clock subscription matched is discovery timing, not behaviour
            assert any(s in clock for s in stamps), (name, stamps[-3:])
        else:
            assert all(wall_start - 5 <= s / 1e9 <= wall_end + 1 for s in stamps), name


def test_a_stalled_simulator_is_reported_with_use_sim_time(sim_time_graph, ros_probe):
    """/clock stops with the simulator; the contact detector's staleness report runs on the
    steady clock and says /sim/tick went silent (issue #16's watchdogs stay wall-clock)."""
    sim = sim_time_graph.pids()["sim_bridge"]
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
