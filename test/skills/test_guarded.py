"""GuardedMove's end states (core/skills/guarded.py): arrived, stalled far and near the goal."""

from __future__ import annotations

import numpy as np

from grasp_nodes.core.hand_port import SensorBatch
from grasp_nodes.core.skills.guarded import GuardedMove

DT = 0.01
GOAL = np.array([0.0, 0.0, 0.10, 0.0])


def _run(path, speed: float = 0.05, ticks: int = 300) -> tuple[str, float]:
    """Feed poses path(t) (velocity by difference) until the move ends; (status, t)."""
    move = GuardedMove(GOAL.copy(), speed)
    prev = np.asarray(path(0.0), dtype=float)
    for k in range(1, ticks + 1):
        t = k * DT
        pose = np.asarray(path(t), dtype=float)
        batch = SensorBatch(tick=k, t=t, arm_pose=pose, arm_velocity=(pose - prev) / DT)
        prev = pose
        move.command(batch, None)
        if move.finished:
            return move.status, t
    return move.status, ticks * DT


def _resting_at(dz: float):
    return lambda t: GOAL + np.array([0.0, 0.0, dz, 0.0])


def test_an_arm_at_rest_on_the_goal_arrives():
    assert _run(_resting_at(0.0005))[0] == "arrived"


def test_an_arm_blocked_far_from_the_goal_stalls_quickly():
    status, t = _run(_resting_at(0.02))
    assert status == "stalled" and t < 0.4


def test_an_arm_resting_between_the_tolerance_and_the_braking_band_stalls():
    """1.3 mm above the goal, at rest (generality object 25): neither arrived (1 mm) nor far
    enough for the braking rule; it used to wait for the skill's timeout."""
    status, t = _run(_resting_at(0.0013))
    assert status == "stalled" and t < 1.0


def test_an_arm_still_closing_in_slowly_near_the_goal_is_not_stalled():
    """Braking from 1.9 mm at 3 mm/s (below the 5 mm/s rest speed): it arrives."""
    def path(t: float):
        return GOAL + np.array([0.0, 0.0, max(0.0005, 0.0019 - 0.003 * t), 0.0])

    assert _run(path)[0] == "arrived"
