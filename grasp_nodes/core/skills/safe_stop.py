"""The safe stop that ends every aborted skill: the arm stops where it is and the hand opens.

Aborts are cancel, an exception inside the skill, a silent sensor, a rejected command, a time
limit, and a scene change that was asked to abort the running skill. The runner's per-tick
step (`runner.SkillRun`) drives this `SafeStop`; the in-process loop (`runner.run_skill`) and
the skill_executor node (one ROS tick at a time) both call that step, so the two paths stop a
skill with the same commands for the same number of ticks.
"""

from __future__ import annotations

import math

from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandInfo
from grasp_nodes.core.skills.base import open_hand_cmd

SAFE_OPEN_S = 0.5  # how long the arm stays stopped and the hand opening after an abort


def safe_stop_cmd(tick: int, hand: HandInfo) -> ControlCmd:
    """Arm stopped where it is, hand opening (no tension / servos at zero travel)."""
    return ControlCmd(tick=tick, arm=ArmCmd("stop"), hand=open_hand_cmd(hand))


class SafeStop:
    """The safe stop's ticks: `next_cmd(tick)` answers a tick until `done`."""

    def __init__(self, hand: HandInfo, control_period: float) -> None:
        self.hand = hand
        self.ticks_left = max(1, math.ceil(SAFE_OPEN_S / control_period))

    @property
    def done(self) -> bool:
        return self.ticks_left <= 0

    def next_cmd(self, tick: int) -> ControlCmd:
        self.ticks_left -= 1
        return safe_stop_cmd(tick, self.hand)
