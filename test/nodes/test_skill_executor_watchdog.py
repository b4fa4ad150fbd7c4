"""The skill executor's stall watchdog (SkillExecutorNode._on_watchdog, tick_timeout_s).

The node runs in this process (no simulator): ticks and the run are put in place as its
callbacks would leave them. The rule: a running skill that gets no tick for tick_timeout_s ends
"stalled"; a tick that came and waits for its /contacts is not a stalled simulator, also when it
came before the skill started. Seen on the graph (test_scene_lifecycle's stalled-simulator
test, ~1 run in 6 at load 7-16): a skill started right after the graph was up, while the
detector had not answered tick 0 yet, ended "stalled" after 1 s though the simulator
re-announced tick 0 every 0.5 s; the detector answered it 0.5 s later. Such a wait is bounded by
contacts_timeout_s, after which the tick is answered without contacts and the skill aborts;
before the first /contacts the node ever got, by detector_start_timeout_s.
"""

from __future__ import annotations

import time

import launch_fixtures
import pytest
from rclpy.parameter import Parameter

from grasp_nodes.core.hand_port import SensorBatch
from grasp_nodes.core.skills import SkillRequest, make_skill
from nodes.offline_executor import offline_executor

ros_domain = launch_fixtures.ros_domain

pytestmark = pytest.mark.integration

WATCHDOG_S = 0.1  # tick_timeout_s here (its lower bound)


@pytest.fixture
def node(ros_domain):
    with offline_executor(ros_domain, [Parameter("tick_timeout_s", value=WATCHDOG_S)]) as n:
        yield n


def _launched(node):
    """A run as _launch leaves it: the skill is the running one, no tick has reached it."""
    from grasp_nodes.nodes.skill_executor_node import _Run

    run = _Run(make_skill("surface_grasp", {}), SkillRequest(target=(0.05, 0.0, 0.2, 0.0)), 0)
    node._run = run
    return run


def _tick0_assembled(node, age_s: float) -> None:
    """Tick 0 assembled `age_s` ago, still waiting for its /contacts."""
    node._last_batch_wall = time.monotonic() - age_s
    node._waiting[(0, 0)] = (SensorBatch(tick=0, t=0.0), node._last_batch_wall)


def test_a_tick_waiting_for_its_contacts_is_not_a_stall(node):
    _tick0_assembled(node, age_s=0.5)  # it came before the skill started
    run = _launched(node)
    time.sleep(3 * WATCHDOG_S)
    node._on_watchdog()
    assert node._run is run and not run.done.is_set()  # waits for the detector
    assert list(node._waiting) == [(0, 0)] and not node._cmd_pub.msgs


def test_no_tick_for_tick_timeout_s_ends_the_run_stalled(node):
    run = _launched(node)
    time.sleep(3 * WATCHDOG_S)
    node._on_watchdog()
    assert run.done.is_set() and node._run is None
    assert run.result.outcome == "stalled" and "no control tick" in run.result.reason
    assert not node._cmd_pub.msgs  # without ticks nothing can be answered


def test_the_contacts_wait_is_bounded_by_contacts_timeout_s(node):
    assert all(r.successful for r in node.set_parameters(
        [Parameter("contacts_timeout_s", value=0.05)]))
    node._heard_detector = True  # the detector has answered before (as _on_contacts leaves it)
    _tick0_assembled(node, age_s=0.5)
    run = _launched(node)
    time.sleep(3 * WATCHDOG_S)
    node._on_watchdog()  # the tick is answered without contacts: the skill aborts on it
    assert not node._waiting and run.started
    [cmd] = node._cmd_pub.msgs
    assert (cmd.epoch, cmd.tick) == (0, 0)
    result = run.skill.result  # ended on that tick; its safe stop takes the next ticks
    assert run.skill.done and result.outcome == "aborted", result
    assert "contact_detector silent" in result.reason


def test_before_the_first_contacts_the_wait_is_detector_start_timeout_s(node):
    """A detector never heard from is still being discovered (ci11: > 2 s on a fresh graph
    under load), not dead: contacts_timeout_s does not abort the skill; the longer
    detector_start_timeout_s does, saying so."""
    assert all(r.successful for r in node.set_parameters(
        [Parameter("contacts_timeout_s", value=0.05)]))
    assert not node._heard_detector
    _tick0_assembled(node, age_s=0.5)
    run = _launched(node)
    time.sleep(3 * WATCHDOG_S)
    node._on_watchdog()
    assert node._run is run and not run.done.is_set() and not node._cmd_pub.msgs
    assert all(r.successful for r in node.set_parameters(
        [Parameter("detector_start_timeout_s", value=0.05)]))
    node._on_watchdog()
    result = run.skill.result
    assert run.skill.done and result.outcome == "aborted", result
    assert "contact_detector silent" in result.reason
    assert "none since this executor started" in result.reason
