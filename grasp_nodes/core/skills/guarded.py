"""Guarded arm moves: straight-line moves that stop on contact (thesis §2.3, §2.4, §6.3).

A move is "arrived" when the measured palm pose is within 1 mm of the goal in x, y, z (§2.4:
"within 1mm of the desired position according to the forward kinematics") and the arm has
come to rest. A contact (any link for which `stop_on(contacts)` is true) makes the move command
an arm stop; the move then reports "contact" with the pose and the links that triggered it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from grasp_nodes.core.hand_port import ArmCmd, SensorBatch

ARRIVE_TOL_M = 0.001  # §2.4
REST_SPEED_M_S = 0.005  # "at rest": below 5 mm/s (assumed)
STALL_S = 0.05  # short of the goal and slow this long = blocked (e.g. by an unsensed contact)
STALL_RATIO = 0.3  # "slow": below this fraction of the commanded speed (assumed)
STALL_MIN_DIST_M = 0.002  # closer than this, "slow" may be braking: stalled only without progress
NEAR_STALL_S = 0.5  # ...over this long (assumed; 10 x STALL_S)
NEAR_PROGRESS_M = 1e-4  # ...of less than 0.1 mm: at that pace the last millimetre takes > 5 s

StopCondition = Callable[[object], Iterable[str]]  # contacts -> names of triggering links


def onset_on(links: Iterable[str] | None = None) -> StopCondition:
    """Stop on a new contact ("onset" event or fresh in_contact) on any of `links` (None: any)."""
    wanted = None if links is None else frozenset(links)

    def cond(contacts) -> list[str]:
        return [n for n, s in contacts.links.items()
                if (wanted is None or n in wanted) and s.in_contact and s.event == "onset"]

    return cond


def contact_on(links: Iterable[str] | None = None) -> StopCondition:
    """Stop while any of `links` (None: any link) is in contact."""
    wanted = None if links is None else frozenset(links)

    def cond(contacts) -> list[str]:
        return [n for n, s in contacts.links.items()
                if (wanted is None or n in wanted) and s.in_contact]

    return cond


@dataclass
class GuardedMove:
    """One guarded move; call `command(batch, contacts)` each tick until `status != 'moving'`."""

    goal: np.ndarray
    speed: float
    stop_on: StopCondition | None = None
    status: str = "moving"  # moving | contact | arrived | stalled
    contact_links: tuple[str, ...] = ()
    contact_pose: np.ndarray | None = None
    _ticks: int = field(default=0, repr=False)
    _slow_since: float | None = field(default=None, repr=False)
    _near_since: tuple[float, float] | None = field(default=None, repr=False)  # (t, distance)

    def command(self, batch: SensorBatch, contacts) -> ArmCmd:
        self._ticks += 1
        if self.status == "contact":
            return ArmCmd("stop")
        if self.stop_on is not None and contacts is not None and self._ticks > 1:
            hit = tuple(self.stop_on(contacts))
            if hit:
                self.status = "contact"
                self.contact_links = hit
                self.contact_pose = None if batch.arm_pose is None else np.array(batch.arm_pose)
                return ArmCmd("stop")
        if self.status == "moving" and self._at_goal(batch):
            self.status = "arrived"
        elif self.status == "moving" and self._stalled(batch):
            self.status = "stalled"
        return ArmCmd("position", np.array(self.goal, dtype=float), float(self.speed))

    def _at_goal(self, batch: SensorBatch) -> bool:
        if batch.arm_pose is None:
            return False
        err = np.abs(np.asarray(batch.arm_pose)[:3] - self.goal[:3])
        moving = batch.arm_velocity is not None and \
            float(np.linalg.norm(np.asarray(batch.arm_velocity)[:3])) > REST_SPEED_M_S
        return bool(np.all(err <= ARRIVE_TOL_M)) and not moving

    def _stalled(self, batch: SensorBatch) -> bool:
        """Short of the goal and blocked (it never arrives): slow for STALL_S while further than
        STALL_MIN_DIST_M, or, nearer (where slow is also braking), at rest with less than
        NEAR_PROGRESS_M of progress over NEAR_STALL_S. Without the near rule an arm resting
        1-2 mm from its goal (on an object's top) was neither arrived (1 mm) nor stalled and
        waited for the skill's 60 s timeout (session 8: generality object 25, both closes)."""
        if batch.arm_velocity is None or batch.arm_pose is None or self._ticks < 20:
            return False
        t = float(batch.t)
        dist = float(np.linalg.norm(np.asarray(batch.arm_pose)[:3] - self.goal[:3]))
        speed = float(np.linalg.norm(np.asarray(batch.arm_velocity)[:3]))
        slow = dist > STALL_MIN_DIST_M and speed < max(REST_SPEED_M_S, STALL_RATIO * self.speed)
        if not slow:
            self._slow_since = None
        elif self._slow_since is None:
            self._slow_since = t
        if slow and t - self._slow_since >= STALL_S:
            return True
        if dist > STALL_MIN_DIST_M or speed >= REST_SPEED_M_S:
            self._near_since = None
            return False
        if self._near_since is None:
            self._near_since = (t, dist)
        t0, d0 = self._near_since
        if d0 - dist >= NEAR_PROGRESS_M:  # still closing in: measure again from here
            self._near_since = (t, dist)
            return False
        return t - t0 >= NEAR_STALL_S

    @property
    def finished(self) -> bool:
        return self.status != "moving"
