"""The skill loop's one step, and the in-process loop over it.

`SkillRun` is one skill's run, one control tick at a time: `step(batch, contacts)` applies the
abort rules (cancel, missing contacts, a silent sensor — the detector's error_state
"sensor_stale" —, the runner's time limit), ticks the skill, and once the skill has ended
"aborted" answers with the safe stop (arm stopped where it is, hand opening, SAFE_OPEN_S of
ticks). It is ROS-free and reads no clock (time is the batch's), so the in-process loop
`run_skill` and the skill_executor node (one ROS control tick per call) drive the same step:
one abort path, the same outcomes, reasons and safe-stop ticks.

`run_skill` loops the step on any HandArmPort. Beyond the step's rules it ends the skill
safely on an exception of the contact detector and on a command the port rejects.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from grasp_nodes.core.errors import CommandError, GraspNodesError, SkillError
from grasp_nodes.core.force_metrics import PlanarForceMonitor
from grasp_nodes.core.hand_port import ControlCmd, HandInfo, SensorBatch
from grasp_nodes.core.skills.base import Skill, SkillRequest, SkillResult
from grasp_nodes.core.skills.safe_stop import SAFE_OPEN_S, SafeStop

log = logging.getLogger(__name__)

__all__ = ["SAFE_OPEN_S", "RunnerCancel", "SkillRun", "run_skill"]

Perception = Callable[[], object]  # -> ObjectEstimate
TickHook = Callable[[SensorBatch, object, ControlCmd], None]
LIMIT_MARGIN_S = 1.0  # the runner's time limit: the skill's own timeout_s plus this


class RunnerCancel:
    """A cancel flag: set from a hook (in-process) or from another thread (the executor
    node's services, under its tick lock). The first reason given is kept."""

    def __init__(self) -> None:
        self.reason = ""
        self.requested = False

    def cancel(self, reason: str = "cancelled") -> None:
        if not self.requested:
            self.reason = reason  # before the flag: a reader that sees the flag sees the reason
            self.requested = True


class SkillRun:
    """One skill's run as per-tick steps (see the module docstring).

    `begin` starts the skill; then `step` answers each control tick until `over`. `ticked`
    says whether the latest step's command came from the skill (False: the safe stop's).
    `abort` ends the skill from outside a step (a rejected command, a failed detector); its
    safe stop starts with the next step. `finish_result` is the skill's result with the planar
    force maximum over every batch stepped."""

    def __init__(self, skill: Skill, cancel: RunnerCancel | None = None,
                 limit_s: float | None = None) -> None:
        self.skill = skill
        self.cancel = cancel if cancel is not None else RunnerCancel()
        self.limit_s = limit_s  # None: the skill's timeout_s + LIMIT_MARGIN_S (set by begin)
        self.forces = PlanarForceMonitor()
        self.safe_stop: SafeStop | None = None
        self.ticked = False
        self.t0 = 0.0
        self._hand: HandInfo | None = None
        self._control_period = 0.0

    def begin(self, request: SkillRequest, hand: HandInfo, control_period: float,
              t: float) -> None:
        """Start the skill at time `t` (SkillError/GraspNodesError if it cannot start: nothing
        changes; a refusal ends it at once, with no tick to answer)."""
        self.skill.start(request, hand, t)
        self._hand, self._control_period, self.t0 = hand, control_period, float(t)
        if self.limit_s is None:  # after start: a request's timeout_s counts
            self.limit_s = self.skill.p["timeout_s"] + LIMIT_MARGIN_S

    @property
    def stopping(self) -> bool:
        """The skill ended "aborted" and its safe stop has ticks left (or has not begun)."""
        return (self.skill.done and self.skill.result.outcome == "aborted"
                and (self.safe_stop is None or not self.safe_stop.done))

    @property
    def over(self) -> bool:
        """Nothing more to send: the skill ended, and its safe stop too if it was aborted."""
        return self.skill.done and not self.stopping

    def abort_reason(self, contacts, t: float, missing_contacts: str = "") -> str:
        """Why the skill must abort on this tick ("" = it goes on)."""
        if self.cancel.requested:
            return self.cancel.reason or "cancelled"
        if missing_contacts and contacts is None:
            return missing_contacts
        if contacts is not None and contacts.error_state == "sensor_stale":
            return f"sensor stale: {contacts.error_detail or ', '.join(contacts.stale_inputs)}"
        if self.limit_s is not None and t - self.t0 > self.limit_s:
            return f"runner time limit {self.limit_s:.1f} s exceeded"
        return ""

    def abort(self, reason: str, t: float) -> None:
        """End the skill "aborted" (if it still runs); the safe stop follows from the next step."""
        self.skill.cancel(reason, t)

    def step(self, batch: SensorBatch, contacts, missing_contacts: str = "",
             ) -> ControlCmd | None:
        """Answer one control tick: the skill's command, the safe stop's, or None once `over`.
        `missing_contacts`: the abort reason if `contacts` is None (a caller whose contact
        states come from elsewhere and may fail to come); "" lets the skill tick without."""
        self.ticked = False
        self.forces.update(batch.wrench)
        t = float(batch.t)
        if not self.skill.done:
            reason = self.abort_reason(contacts, t, missing_contacts)
            if not reason:
                try:
                    cmd = self.skill.tick(batch, contacts, t)
                except Exception as exc:  # a bug in a skill must still leave the robot safe
                    log.exception("skill %s raised", self.skill.name)
                    reason = f"skill raised {type(exc).__name__}: {exc}"
                else:
                    self.ticked = True
                    return cmd
            self.abort(reason, t)
        if self.stopping:
            if self.safe_stop is None:
                self.safe_stop = SafeStop(self._hand, self._control_period)
            return self.safe_stop.next_cmd(batch.tick)
        return None

    def finish_result(self) -> SkillResult:
        result = self.skill.result
        result.max_planar_force_n = (self.forces.max_n if self.forces.n_samples
                                     else float("nan"))
        return result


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
    run = SkillRun(skill, cancel, timeout_s)
    run.begin(request, port.hand, port.control_period, port.now())
    ticks = 0
    while not run.over:
        batch = port.read()
        contacts = None
        if not skill.done:  # the skill decides on this tick: it needs the contact state
            try:
                contacts = detector.update(batch)
            except GraspNodesError as exc:
                run.abort(f"contact detector failed: {exc}", float(batch.t))
                continue  # the safe stop answers this same tick
        cmd = run.step(batch, contacts)
        if cmd is None:
            break
        if run.ticked and on_tick is not None:
            on_tick(batch, contacts, cmd)
        try:
            port.send(cmd)
        except CommandError as exc:
            if not run.ticked:
                log.exception("safe stop command rejected")
                break
            run.abort(f"command rejected: {exc}", float(batch.t))
            continue  # the safe stop answers this same tick
        port.advance()
        ticks += run.ticked
    result = run.finish_result()
    result.extra.setdefault("ticks", ticks)
    return result
