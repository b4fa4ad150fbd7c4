"""The lab's judgement of a trial, from simulation ground truth (never fed back to skills).

Success as the thesis means it:

* ch. 2 (fixed mount, §2.4): "a successful grasp was defined as one where the object was able
  to be successfully lifted out of the force sensor mount without slipping out of the hand":
  out of the mount, risen with the hand, still touched by it.
* ch. 5/6 (free objects, §5.4.3): "successful ... if they withstood 3 seconds of shaking without
  dropping the object": the judge shakes the arm for 3 s, then checks the object is still in
  the hand.

What holds a success (recorded, never judged on): `holding_links`, the hand links pressing on the
object when the judgement is made, and `across_palm`, whether they come from both sides of
the palm (the hand's preshape fingers and the fingers opposing them, the thumb; None where the
hand names no sides). In the spherical fingertip grasp of §5.4.3 a hold by one side only is
the "edge pinch" (Fig. 5.9 b, d: the roll's rim pinched between the two preshape fingers),
and §5.4.3 compares the controllers on the primary grasp ("The admissible offset in the
primary grasp was larger than both open loop cases"). In the pinch preshape (§6.3.2) the two
preshape fingers holding alone is the template grasp.

Failure classes: "missed" (the object was never touched / not lifted and undisturbed),
"pushed_away" (not lifted; the object was displaced — free objects — beyond `PUSH_TOL_M`),
"slipped" (lifted at some point but no longer held, or lifted less than the hand),
"ejected" (the object left the hand fast, thrown out by the fingers, §5.4.3 Fig. 5.9e).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd

SHAKE_S = 3.0  # §5.4.3
SHAKE_AMPLITUDE_M = 0.02  # assumed: the thesis does not give the shake amplitude
SHAKE_PERIOD_S = 0.5  # assumed
PUSH_TOL_M = 0.01  # planar displacement that counts as "pushed" (assumed)
EJECT_SPEED_M_S = 0.5  # object speed that counts as thrown out (assumed)
MIN_RISE_M = 0.02  # "lifted": risen at least this much (assumed; the lift is 8 cm)


@dataclass
class Judgement:
    success: bool
    outcome: str
    reason: str
    rise_m: float
    displacement_m: float
    holding_links: tuple[str, ...] = ()
    across_palm: bool | None = None

    def as_dict(self) -> dict:
        return {"success": self.success, "outcome": self.outcome, "reason": self.reason,
                "rise_m": float(self.rise_m), "displacement_m": float(self.displacement_m),
                "holding_links": list(self.holding_links), "across_palm": self.across_palm}


def grasp_sides(info) -> tuple[frozenset[str], frozenset[str]] | None:
    """The two sides of a hand's grasp: its preshape fingers and the others (None: the hand
    description names no preshape fingers)."""
    pair = frozenset(info.params.get("preshape_fingers", ()))
    others = frozenset(info.fingers) - pair
    return (pair, others) if pair and others else None


def holds_across_palm(info, links: tuple[str, ...]) -> bool | None:
    """Links from both sides of the grasp press on the object (module doc)."""
    sides = grasp_sides(info)
    if sides is None:
        return None
    fingers = {lk.finger for lk in info.links if lk.name in links}
    return all(fingers & side for side in sides)


class TrialJudge:
    """Watches one trial's ground truth; call `observe()` every tick, then `judge()`."""

    def __init__(self, world) -> None:
        self.world = world
        self.gt = world.ground_truth
        pose = self.gt.object_pose()
        self.start_pose = None if pose is None else np.array(pose)
        self.touched = False
        self.max_rise = 0.0
        self.max_speed = 0.0
        self._last = self.start_pose

    def observe(self) -> None:
        pose = self.gt.object_pose()
        if pose is None:
            return
        if np.any(self.gt.hand_object_forces() > 0):
            self.touched = True
        self.max_rise = max(self.max_rise, self.gt.object_rise_m())
        if self._last is not None:
            dt = self.world.config.control_period
            self.max_speed = max(self.max_speed, float(np.linalg.norm(pose[:3] - self._last[:3]))
                                 / dt)
        self._last = np.array(pose)

    def displacement(self) -> float:
        pose = self.gt.object_pose()
        if pose is None or self.start_pose is None:
            return 0.0
        return float(np.hypot(*(pose[:2] - self.start_pose[:2])))

    def judge(self, skill_outcome: str = "success") -> Judgement:
        j = self._judge(skill_outcome)
        info = self.world.hand.info()
        j.holding_links = tuple(n for n, f in self.gt.contact_forces().items() if f > 0)
        j.across_palm = holds_across_palm(info, j.holding_links) if j.holding_links else None
        return j

    def _judge(self, skill_outcome: str) -> Judgement:
        rise, disp = self.gt.object_rise_m(), self.displacement()
        held = self.gt.object_held(MIN_RISE_M)
        if held:
            return Judgement(True, "success", "lifted and still held", rise, disp)
        if self.max_rise >= MIN_RISE_M:
            if self.max_speed >= EJECT_SPEED_M_S and rise < MIN_RISE_M:
                return Judgement(False, "ejected", f"thrown out at {self.max_speed:.2f} m/s",
                                 rise, disp)
            return Judgement(False, "slipped", "rose with the hand but is no longer held",
                             rise, disp)
        if disp > PUSH_TOL_M:
            return Judgement(False, "pushed_away", f"displaced {disp * 1000:.0f} mm, not lifted",
                             rise, disp)
        if not self.touched:
            return Judgement(False, "missed", "the hand never touched the object", rise, disp)
        if skill_outcome != "success":
            return Judgement(False, skill_outcome, "skill did not complete", rise, disp)
        return Judgement(False, "slipped", "touched but not lifted out", rise, disp)


def shake(port, judge: TrialJudge, hold: HandCmd | None = None, duration_s: float = SHAKE_S,
          amplitude_m: float = SHAKE_AMPLITUDE_M, period_s: float = SHAKE_PERIOD_S) -> None:
    """§5.4.3: shake the object for 3 s (arm moved side to side and up/down around its pose,
    hand command held), observing the ground truth every tick.

    Centred on the arm's last commanded goal, not on its measured pose: a series-elastic arm
    carrying a heavy object hangs below its goal (§5.4.1, Baxter: several cm under load), and
    centring on where it sags would lower the object by that much before the shake starts."""
    centre = np.array(judge.world.arm.goal, dtype=float)
    n = math.ceil(duration_s / port.control_period)
    hand = hold or HandCmd("hold")
    for k in range(n):
        phase = 2 * math.pi * k * port.control_period / period_s
        offset = amplitude_m * np.array([math.sin(phase), 0.0, 0.5 * math.sin(2 * phase), 0.0])
        # the reference leads by one quarter period at the speed the motion needs
        speed = min(0.25, 2 * math.pi * amplitude_m / period_s * 1.5)  # arm max_speed
        port.send(ControlCmd(tick=k, arm=ArmCmd("position", centre + offset, speed), hand=hand))
        port.advance()
        judge.observe()
