"""The simulator under real-time pacing takes the commands it is sent (issue #16).

In real-time pacing the stepping timer is due all the time whenever the machine is slower than
the requested rate. The command subscription once shared the timer's mutually exclusive
callback group and the world lock, and was starved: the arm held its start pose through every
skill of a real-time soak ("no contact with the supporting surface", 0 of 78 held). Here the
sim_bridge node runs on the executor the graph gives it, at a real-time factor no machine
reaches (the timer is always due), and a probe answers every tick with an arm move.
"""

from __future__ import annotations

import threading

import launch_fixtures
import numpy as np
import pytest
from grasp_interfaces.msg import SimTick
from rclpy.parameter import Parameter

from grasp_nodes import ros_conversions as rc
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd
from grasp_nodes.nodes.runtime import make_executor
from sim_bridge.node import SimBridgeNode

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe

pytestmark = pytest.mark.integration
RTF = 100.0  # sim seconds per wall second asked for: the timer is always due
TICKS = 300
TICK_STEP_M = 1e-5  # the goal's z encodes the answered tick (300 ticks: 3 mm)
MAX_LAG_TICKS = 10  # an answer older than this is a backlog, not transport (~1 tick)
WAIT_S = 120.0


@pytest.fixture
def realtime_sim(ros_probe):
    sim = SimBridgeNode(context=ros_probe.context, parameter_overrides=[
        Parameter("hand", value="ihy"), Parameter("object", value="tape_roll"),
        Parameter("mount", value="fixed"),
        Parameter("pacing", value="realtime"), Parameter("real_time_factor", value=RTF)])
    executor = make_executor([sim], context=ros_probe.context)
    executor.add_node(sim)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        yield ros_probe, sim
    finally:
        executor.shutdown(timeout_sec=5.0)
        spinner.join(timeout=5.0)
        sim.destroy_node()


def test_the_arm_runs_the_latest_command_while_the_stepping_timer_is_always_due(realtime_sim):
    """Each tick is answered with a goal that encodes the tick; the goal the arm holds tells
    which answer it runs. It must be a recent one (the latest that arrived), not one from a
    growing backlog of old answers."""
    probe, sim = realtime_sim
    start = np.array(sim.world.arm.measured_pose()[:3])
    pub = probe.node.create_publisher(type(rc.command_msg(ControlCmd(tick=0), 0.0)),
                                      rc.TOPICS["command"], 1000)
    lags: list[int] = []

    def goal_of(tick: int) -> np.ndarray:
        return np.r_[start + np.array([0.0, 0.0, -TICK_STEP_M * tick]), 0.0]

    def answer(tick: SimTick) -> None:
        held = sim.world.arm.goal  # the answer the arm runs now (a read, racing the stepper)
        if sim.world.arm.mode == "position":
            lags.append(tick.tick - round((start[2] - float(held[2])) / TICK_STEP_M))
        cmd = ControlCmd(tick=tick.tick, arm=ArmCmd("position", goal_of(tick.tick), 0.05),
                         hand=HandCmd("hold"))
        pub.publish(rc.command_msg(cmd, tick.sim_time_s, tick.epoch, tick.epoch_start.sec))

    probe.node.create_subscription(SimTick, rc.TOPICS["tick"], answer, 1000)
    assert probe.spin_until(lambda: len(lags) >= TICKS, WAIT_S), \
        f"{len(lags)} ticks saw an arm under a position command"
    late = sorted(lags[TICKS // 2:])
    median = late[len(late) // 2]
    print(f"answer lag in ticks: median {median}, max {late[-1]}")
    assert median <= MAX_LAG_TICKS, f"the arm runs answers {median} ticks old (median)"
