"""How far the hand moved the object before the lift: the mechanism of thesis §5.4.3.

§5.4.3 explains why contact-relative control admits larger offsets than open-loop closes:
"the fingers stopped against the object rather than pushing it way" (Fig. 5.9 g vs h). Final
success cannot show that when both closes end up holding the object (a pushed object can still
be caught), so a trial also records, from the lab's ground truth (never fed to the skill), the
object's planar displacement from its pose when the trial began to its pose on the first
control tick of the skill's lift: everything the approach and the close did to it.

Where the lift begins: the i-HY skills' "lift" state (ihy_common.lift_after); the SDM skills
lift inside "close_and_lift" (sdm_common.CloseAndLift, the skill's `grasp`, phase "lift").
A skill that never lifts (aborted, timed out, refused) is measured at its end: nothing lifted
the object, so all its motion was the hand's pushing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from grasp_nodes.experiments.phase_force import LIFT_STATE

SDM_LIFT_PHASES = ("lift", "done")  # sdm_common.CloseAndLift phases once the close is over


def lift_begun(skill: Any) -> bool:
    """Has the skill started lifting? (module doc: where each skill family lifts)"""
    if getattr(skill, "state", None) == LIFT_STATE:
        return True
    grasp = getattr(skill, "grasp", None)  # an SDM skill's CloseAndLift, once it closes
    return getattr(grasp, "phase", None) in SDM_LIFT_PHASES


class CloseDisplacement:
    """Planar object displacement up to the lift; call `observe(skill)` every control tick
    (after the skill decided it), then `finish()` once the skill has ended.

    `at_lift_m`: the displacement on the first tick the lift had begun (or at the skill's end
    when it never did: `measured_at` says which); `max_before_lift_m`: the largest over the
    ticks before then. Both None when the scene has no object pose."""

    def __init__(self, object_pose) -> None:
        self._pose = object_pose  # callable -> [x, y, z, roll, pitch, yaw] or None
        start = object_pose()
        self._start = None if start is None else np.asarray(start[:2], dtype=float)
        self.at_lift_m: float | None = None
        self.max_before_lift_m: float | None = None
        self.measured_at: str | None = None

    def _planar(self) -> float | None:
        pose = self._pose()
        if pose is None or self._start is None:
            return None
        return float(np.hypot(*(np.asarray(pose[:2], dtype=float) - self._start)))

    def _track(self, d: float | None) -> None:
        if d is not None:
            prev = self.max_before_lift_m
            self.max_before_lift_m = d if prev is None else max(prev, d)

    def observe(self, skill: Any) -> None:
        if self.measured_at is not None:
            return
        d = self._planar()
        self._track(d)
        if lift_begun(skill):
            self.at_lift_m, self.measured_at = d, "lift"

    def finish(self) -> None:
        """The skill ended: a skill that never lifted is measured now."""
        if self.measured_at is None:
            d = self._planar()
            self._track(d)
            self.at_lift_m, self.measured_at = d, "skill_end"

    def as_dict(self) -> dict:
        return {"close_displacement_m": self.at_lift_m,
                "close_displacement_max_m": self.max_before_lift_m,
                "close_displacement_at": self.measured_at}

    @staticmethod
    def unmeasured() -> dict:
        """The same keys for a record made where nothing watched the ground truth (ROS path)."""
        return {"close_displacement_m": None, "close_displacement_max_m": None,
                "close_displacement_at": None}


__all__ = ["CloseDisplacement", "lift_begun"]
