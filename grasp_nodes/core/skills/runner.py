"""In-process skill loop: read -> detect -> tick -> send -> advance, with safe aborts.

`run_skill` drives one skill on any HandArmPort. It ends the skill safely ("aborted", arm
stopped, hand opened) on `cancel()`, on an exception inside the skill, on a sensor that went
silent (the detector's error_state "sensor_stale"), on a command the port rejects, and on the
runner's own time limit. Deterministic given the port: no wall clock is read.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

from grasp_nodes.core.errors import CommandError, GraspNodesError, SkillError
from grasp_nodes.core.force_metrics import PlanarForceMonitor
from grasp_nodes.core.hand_port import ControlCmd, SensorBatch
from grasp_nodes.core.skills.base import Skill, SkillRequest, SkillResult
from grasp_nodes.core.skills.safe_stop import SAFE_OPEN_S, SafeStop

log = logging.getLogger(__name__)

__all__ = ["SAFE_OPEN_S", "RunnerCancel", "run_skill"]

Perception = Callable[[], object]  # -> ObjectEstimate
TickHook = Callable[[SensorBatch, object, ControlCmd], None]


@dataclass
class RunnerCancel:
    """A cancel flag a caller may set from a hook (in-process: no threads needed)."""

    reason: str = ""
    requested: bool = False

    def cancel(self, reason: str = "cancelled") -> None:
        self.requested, self.reason = True, reason


@dataclass
class RunState:
    ticks: int = 0
    forces: PlanarForceMonitor = field(default_factory=PlanarForceMonitor)


def run_skill(skill: Skill, port, detector, request: SkillRequest | None = None,
              perception: Perception | None = None, timeout_s: float | None = None,
              on_tick: TickHook | None = None, cancel: RunnerCancel | None = None,
              ) -> SkillResult:
    """Run `skill` to completion on `port`; returns its SkillResult (never raises on a skill
    failure; SkillError only for a request that cannot start, with nothing sent)."""
    request = request or SkillRequest()
    if request.empty:
        if perception is None:
            raise SkillError(f"skill {skill.name!r}: empty request and no perception to ask")
        request = SkillRequest(estimate=perception(), params=dict(request.params),
                               timeout_s=request.timeout_s)
    run = RunState()
    t0 = port.now()
    skill.start(request, port.hand, t0)
    limit = timeout_s if timeout_s is not None else skill.p["timeout_s"] + 1.0
    while not skill.done:
        batch = port.read()
        t = float(batch.t)
        try:
            contacts = detector.update(batch)
        except GraspNodesError as exc:
            skill.cancel(f"contact detector failed: {exc}", t)
            break
        run.forces.update(batch.wrench)
        reason = _abort_reason(contacts, cancel, t - t0, limit)
        if reason:
            skill.cancel(reason, t)
            break
        try:
            cmd = skill.tick(batch, contacts, t)
        except Exception as exc:  # a bug in a skill must still leave the robot safe
            log.exception("skill %s raised", skill.name)
            skill.cancel(f"skill raised {type(exc).__name__}: {exc}", t)
            break
        if on_tick is not None:
            on_tick(batch, contacts, cmd)
        try:
            port.send(cmd)
        except CommandError as exc:
            skill.cancel(f"command rejected: {exc}", t)
            break
        port.advance()
        run.ticks += 1
    result = skill.result
    if result.outcome == "aborted":
        _safe_stop(port, skill, run)
    result.max_planar_force_n = run.forces.max_n if run.forces.n_samples else float("nan")
    result.extra.setdefault("ticks", run.ticks)
    return result


def _abort_reason(contacts, cancel: RunnerCancel | None, elapsed: float, limit: float) -> str:
    if cancel is not None and cancel.requested:
        return cancel.reason or "cancelled"
    if contacts is not None and contacts.error_state == "sensor_stale":
        return f"sensor stale: {contacts.error_detail or ', '.join(contacts.stale_inputs)}"
    if elapsed > limit:
        return f"runner time limit {limit:.1f} s exceeded"
    return ""


def _safe_stop(port, skill: Skill, run: RunState) -> None:
    """Stop the arm where it is and open the hand, for SAFE_OPEN_S of port time (SafeStop:
    the skill_executor node stops a skill with the same ticks)."""
    stop = SafeStop(port.hand, port.control_period)
    while not stop.done:
        batch = port.read()
        run.forces.update(batch.wrench)
        cmd = stop.next_cmd(batch.tick)
        try:
            port.send(cmd)
        except CommandError:
            log.exception("safe stop command rejected")
            return
        port.advance()
