"""The skill executor's idle pacing (idle_real_time_factor; issue #12 part 6).

The node runs in this process (no simulator): ticks are handed to it as its tick callback does
once a tick and its /contacts are in, and the commands it publishes are captured. A lockstep
simulator announces tick k + 1 only after the answer to tick k, which `_LockstepSim` plays. The
rule: while no skill runs, lockstep ticks are answered at most one per control period / factor
of wall time (the default graph's idle world used to step as fast as the machine went, ~1 core
on this 2-core machine); a skill starts at once on the tick held for it; a source that moves
on without our answer (a bag played into the graph, a real-time simulator) is not paced.
"""

from __future__ import annotations

import time

import launch_fixtures
import pytest
from grasp_interfaces.msg import SimTick
from rclpy.parameter import Parameter

from grasp_nodes.core.hand_port import SensorBatch
from grasp_nodes.core.skills import SkillRequest, make_skill
from nodes.offline_executor import offline_executor

ros_domain = launch_fixtures.ros_domain

pytestmark = pytest.mark.integration

PERIOD_S = 0.01  # the simulator's control tick (SimTick.period_s, the executor's default)
WINDOW_S = 1.0  # wall s of lockstep ticking per measurement


@pytest.fixture
def node(ros_domain):
    with offline_executor(ros_domain) as n:
        yield n


def _factor(node, value: float) -> None:
    assert all(r.successful for r in node.set_parameters(
        [Parameter("idle_real_time_factor", value=value)]))


class _LockstepSim:
    """Announces the next tick as soon as the previous one is answered; the executor's 50 Hz
    watchdog (which releases a paced tick once due) runs as its timer would."""

    def __init__(self, node) -> None:
        self.node = node
        self.tick = 0
        self.held = 0  # ticks not answered within the call that handed them over

    def _announce(self) -> None:
        pub = self.node._cmd_pub
        self.node._answer(SensorBatch(tick=self.tick, t=self.tick * PERIOD_S), None)
        if not (pub.msgs and pub.msgs[-1].tick == self.tick):
            self.held += 1

    def run(self, seconds: float) -> int:
        """Tick for `seconds` of wall time; the number of ticks answered."""
        node, pub = self.node, self.node._cmd_pub
        n0 = len(pub.msgs)
        self._announce()
        end = next_watchdog = time.monotonic()
        end += seconds
        while time.monotonic() < end:
            if pub.msgs and pub.msgs[-1].tick == self.tick:  # answered: the next tick comes
                self.tick += 1
                self._announce()
                continue
            now = time.monotonic()
            if now >= next_watchdog:
                node._on_watchdog()
                next_watchdog = now + 0.02
            time.sleep(0.001)
        return len(pub.msgs) - n0


def test_idle_lockstep_ticks_are_answered_at_the_paced_wall_rate(node):
    """The default 0.1: 10 idle ticks per wall s. Fails on the unpaced executor, which
    answered every tick at once (here: thousands per second)."""
    answered = _LockstepSim(node).run(WINDOW_S)
    rate = node.get_parameter("idle_real_time_factor").value / PERIOD_S
    assert rate == pytest.approx(10.0)
    assert rate * WINDOW_S - 2 <= answered <= rate * WINDOW_S + 2, answered
    assert all(m.arm.mode == m.arm.MODE_HOLD for m in node._cmd_pub.msgs)  # idle holds


def test_factor_one_is_real_time_and_zero_is_unpaced(node):
    _factor(node, 1.0)
    paced = _LockstepSim(node).run(WINDOW_S)
    # at most real time (+ the debt a late watchdog wake may catch up); at least half of it
    # on a loaded machine (a stall past 5 ticks, 50 ms, forfeits the ticks it owed)
    assert 100 * WINDOW_S * 0.5 <= paced <= 100 * WINDOW_S + 6, paced
    _factor(node, 0.0)
    sim = _LockstepSim(node)
    unpaced = sim.run(0.2)
    # as fast as the ticks come (the old behaviour): each answered in the call that brought
    # it, none held for the watchdog (a count of ticks per wall s would measure the machine)
    assert sim.held == 0 and unpaced == sim.tick + 1 > 10, (sim.held, unpaced)


def test_a_skill_starts_at_once_on_the_held_tick(node):
    sim = _LockstepSim(node)
    sim.run(0.05)  # tick 0 answered at once, tick 1 held (not due for 0.1 s)
    assert node._held_tick is not None and node._held_tick[0].tick == sim.tick
    n = len(node._cmd_pub.msgs)
    node._launch(make_skill("surface_grasp", {}), SkillRequest(target=(0.05, 0.0, 0.2, 0.0)))
    assert node._held_tick is None
    assert [m.tick for m in node._cmd_pub.msgs[n:]] == [sim.tick]  # answered by the skill
    assert node._run is None or node._run.started


def test_a_source_that_does_not_wait_is_not_paced(node):
    """Ticks coming faster than the pace without waiting for answers (a bag played into the
    graph at real time): every one is answered (the held one once the next comes)."""
    for k in range(20):
        node._answer(SensorBatch(tick=k, t=k * PERIOD_S), None)
    ticks = [m.tick for m in node._cmd_pub.msgs]
    assert ticks == list(range(19)) and node._held_tick[0].tick == 19, ticks


def test_real_time_ticks_are_not_paced(node):
    node._on_input("tick", SimTick(tick=0, period_s=PERIOD_S, lockstep=False))
    assert not node._lockstep
    sim = _LockstepSim(node)
    answered = sim.run(0.2)
    assert sim.held == 0 and answered == sim.tick + 1 > 10, (sim.held, answered)


@pytest.mark.parametrize("value, ok", [(0.0, True), (0.05, True), (100.0, True),
                                       (0.01, False), (-1.0, False), (101.0, False)])
def test_the_factor_is_validated_with_a_reason(node, value, ok):
    [result] = node.set_parameters([Parameter("idle_real_time_factor", value=value)])
    assert result.successful is ok, result.reason
    if not ok:
        assert "idle_real_time_factor" in result.reason or "0.05" in result.reason, result.reason
