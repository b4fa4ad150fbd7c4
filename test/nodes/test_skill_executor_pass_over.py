"""The skill executor's rule for a tick whose /contacts the detector skipped (real-time pacing).

The node runs in this process (no simulator): ticks, contacts and the running skill are put in
place as its callbacks would leave them, and the commands it publishes are captured. The rule
(SkillExecutorNode._pass_over): the detector answers ticks in order, so once it has answered a
later tick, this tick's /contacts never comes; a running skill's tick is then answered with the
skill's latest command (what a real-time simulator keeps anyway) instead of a
contacts_timeout_s stall and an abort, as long as the skill had contacts within
contacts_timeout_s.
"""

from __future__ import annotations

import time

import launch_fixtures
import numpy as np
import pytest
from grasp_interfaces.msg import ArmCommand, ContactState

from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd, SensorBatch
from grasp_nodes.core.skills import SkillRequest, make_skill
from nodes.offline_executor import offline_executor

ros_domain = launch_fixtures.ros_domain

pytestmark = pytest.mark.integration

TARGET = np.array([0.05, 0.0, 0.2, 0.0])


@pytest.fixture
def node(ros_domain):
    with offline_executor(ros_domain) as n:
        yield n


def _running(node, last_contacts_age_s: float = 0.0):
    from grasp_nodes.nodes.skill_executor_node import _Run

    run = _Run(make_skill("surface_grasp", {}), SkillRequest(target=(0.05, 0.0, 0.2, 0.0)), 0)
    run.started, run.epoch = True, 0
    run.last_cmd = ControlCmd(4, ArmCmd("position", TARGET, 0.05), HandCmd("hold"))
    run.last_contacts_wall = time.monotonic() - last_contacts_age_s
    node._run = run
    return run


def test_a_skipped_tick_is_answered_with_the_latest_command(node):
    run = _running(node)
    node._waiting[(0, 5)] = (SensorBatch(tick=5, t=0.05), time.monotonic())
    node._contacts[(0, 6)] = ContactState(epoch=0, tick=6)  # the detector is past tick 5
    node._answer_ready_ticks()
    assert not node._waiting
    [cmd] = node._cmd_pub.msgs
    assert (cmd.epoch, cmd.tick) == (0, 5)
    assert cmd.arm.mode == ArmCommand.MODE_POSITION
    assert np.allclose([cmd.arm.target.x, cmd.arm.target.z], [0.05, 0.2])
    assert run.passed_over == 1 and not run.done.is_set() and node._run is run


def test_a_tick_whose_contacts_may_still_come_waits(node):
    _running(node)
    node._waiting[(0, 5)] = (SensorBatch(tick=5, t=0.05), time.monotonic())
    node._contacts[(0, 4)] = ContactState(epoch=0, tick=4)  # older: says nothing about 5
    node._answer_ready_ticks()
    assert list(node._waiting) == [(0, 5)] and not node._cmd_pub.msgs


def test_no_pass_over_when_idle_cancelled_or_without_contacts_too_long(node):
    batch = SensorBatch(tick=5, t=0.05)
    assert not node._pass_over(batch)  # idle: answered with a hold, as before
    run = _running(node, last_contacts_age_s=10.0)  # contacts_timeout_s is 2 s
    assert not node._pass_over(batch)  # silent for too long: the skill aborts
    run.last_contacts_wall = time.monotonic()
    run.cancel.cancel("cancelled by /skills/cancel")
    assert not node._pass_over(batch)  # cancelled: its safe stop takes the tick
    assert not node._cmd_pub.msgs and run.passed_over == 0


def test_intake_counts_each_announced_tick_once():
    from grasp_interfaces.msg import SimTick

    from grasp_nodes.nodes.skill_executor_node import _IntakeStats

    intake = _IntakeStats()
    for epoch, tick in [(0, 0), (0, 1), (0, 1), (0, 5), (1, 0), (0, 6), (1, 1)]:
        intake.on_sim_tick(SimTick(epoch=epoch, tick=tick))  # a re-send, a jump, a stale one
    intake.assembled = 3
    values = {kv.key: kv.value for kv in intake.status().values}
    assert values["ticks_announced"] == "5" and values["ticks_assembled"] == "3"
    assert intake.status().message == "3 of 5 announced ticks assembled"
