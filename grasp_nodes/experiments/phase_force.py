"""The planar mount force of a trial split by the skill's state (thesis §5.4.4).

§5.4.4 compares "the disturbance forces measured during this process" — the hand closing on the
mounted cylinder. The runner's `max_planar_force_n` is the maximum over the whole skill, lift
included, and on the fixed mount the lift pulls on the object too (session 8: 7 of 27 ch5-forces
maxima came from the lift). So a trial also records, per skill state, the largest filtered
planar force while the skill was in it, and the largest before the skill first entered "lift".

The filter is the runner's (`core.force_metrics`: §2.4's 20-sample median of |(fx, fy)|, one
continuous stream across ticks), so the largest per-state value equals `max_planar_force_n`.
A batch is attributed to the state the skill was in when it was read: the samples were taken
while the command of that state's last tick ran. Batches read after the skill ended (the safe
stop of an aborted skill) go to AFTER_SKILL.
"""

from __future__ import annotations

from grasp_nodes.core.force_metrics import MEDIAN_WINDOW, PlanarForceMonitor
from grasp_nodes.core.hand_port import ControlCmd, HandArmPort, SampleBatch, SensorBatch

AFTER_SKILL = "after_skill"  # the safe stop once the skill has ended
LIFT_STATE = "lift"  # ihy_common's lift: the close is over (§5.4.4 "during this process")


class PhasePlanarForce:
    """Streaming 20-sample median of the planar force with its maximum per consecutive phase.

    `segments` is the ordered list of [phase, max N] runs (a phase entered twice has two
    entries); `by_phase` folds them; `max_before(stops)` is the maximum over the runs before the
    first run of any phase in `stops` (None: no filtered sample there)."""

    def __init__(self, window: int = MEDIAN_WINDOW) -> None:
        self._filter = PlanarForceMonitor(window)  # the runner's filter, one stream
        self.segments: list[list] = []  # [phase, max N or None]

    def update(self, batch: SampleBatch | None, phase: str) -> None:
        if not self.segments or self.segments[-1][0] != phase:
            self.segments.append([phase, None])
        med = self._filter.filtered(batch)
        if med.size:
            top = float(med.max())
            seg = self.segments[-1]
            seg[1] = top if seg[1] is None else max(seg[1], top)

    @property
    def by_phase(self) -> dict[str, float | None]:
        out: dict[str, float | None] = {}
        for phase, top in self.segments:
            prev = out.get(phase)
            out[phase] = top if prev is None else (prev if top is None else max(prev, top))
        return out

    def max_before(self, stops: tuple[str, ...] = (LIFT_STATE, AFTER_SKILL)) -> float | None:
        best = None
        for phase, top in self.segments:
            if phase in stops:
                break
            if top is not None:
                best = top if best is None else max(best, top)
        return best


class PhaseForcePort:
    """A HandArmPort that feeds every batch it reads into a PhasePlanarForce under the
    skill's current state (the runner reads every batch it steps, so nothing is missed)."""

    def __init__(self, port: HandArmPort, skill, log: PhasePlanarForce) -> None:
        self._port, self._skill, self.log = port, skill, log
        self.hand = port.hand
        self.control_period = port.control_period

    def read(self) -> SensorBatch:
        batch = self._port.read()
        self.log.update(batch.wrench, AFTER_SKILL if self._skill.done else self._skill.state)
        return batch

    def send(self, command: ControlCmd) -> None:
        self._port.send(command)

    def advance(self) -> None:
        self._port.advance()

    def now(self) -> float:
        return self._port.now()


__all__ = ["AFTER_SKILL", "LIFT_STATE", "PhaseForcePort", "PhasePlanarForce"]
