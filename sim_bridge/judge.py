"""The lab's judgement of a trial, from simulation ground truth (never fed back to skills).

Success as the thesis means it:

* ch. 2 (fixed mount, §2.4): "a successful grasp was defined as one where the object was able
  to be successfully lifted out of the force sensor mount without slipping out of the hand":
  out of the mount, risen with the hand, still touched by it. The same on the "seated" mount
  (the F/T plate without the peg, grasp_nodes.core.mounts): lifted off the plate by
  `MIN_RISE_M` and held. A seated object can also be pushed off its rest pose
  (`FixedMount.dislodged`, §2.6 "dislodging it from its rest position"); not lifted after
  that, it is "pushed_away" and the reason says "dislodged".
* ch. 5/6 (free objects, §5.4.3): "successful ... if they withstood 3 seconds of shaking without
  dropping the object": the judge shakes the arm for 3 s, then checks the object is still in
  the hand.

What holds a success (recorded, never judged on): `holding_links`, the hand links pressing on the
object when the judgement is made, and `encloses`: the object's centre of mass, seen from
above, lies inside the convex hull of those contact points grown by half a finger width (a
contact point stands for a pad that wide; `hold_offset_m` is the COM's distance from the
ungrown hull, 0 inside). §5.4.3 tells the primary grasp from the "edge pinch" (Fig. 5.9 b, d:
"the geometry of the object ... allows both an external grasp and an edge pinch"), and
compares the controllers on the primary grasp ("The admissible offset in the primary grasp was
larger than both open loop cases"). Measured on the tape roll (stiff open-loop, session 9): an
edge pinch holds the roll's wall between a finger on the core (38 mm from the axis) and one on
the outside (58 mm), 38 mm from the COM; the external grasp at the nominal pose has its three
contacts round the outside. Which fingers pinch varies (f0 + f1, or the thumb inside the core
with f0), so no finger naming could tell them apart.

Failure classes: "missed" (the object was never touched / not lifted and undisturbed),
"pushed_away" (not lifted; the object was displaced beyond `PUSH_TOL_M`, or, seated,
dislodged from the plate: the mount's own threshold, config/sim.yaml fixed_mount),
"slipped" (lifted at some point but no longer held, or lifted less than the hand),
"ejected" (the object left the hand fast, thrown out by the fingers, §5.4.3 Fig. 5.9e).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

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
    hold_offset_m: float | None = None  # the COM's distance from the contacts' hull (doc)
    encloses: bool | None = None

    def as_dict(self) -> dict:
        return {"success": self.success, "outcome": self.outcome, "reason": self.reason,
                "rise_m": float(self.rise_m), "displacement_m": float(self.displacement_m),
                "holding_links": list(self.holding_links), "hold_offset_m": self.hold_offset_m,
                "encloses": self.encloses}


def hull_distance(points: np.ndarray, q: np.ndarray) -> float:
    """Distance (m) of the 2-D point `q` from the convex hull of `points` (k, 2); 0 inside.
    One point: the distance to it; collinear points: to the segment they span."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) >= 3:
        try:
            hull = ConvexHull(pts)
        except QhullError:  # collinear (or repeated) points: the segment they span
            hull = None
        if hull is not None:
            if np.all(hull.equations[:, :2] @ q + hull.equations[:, 2] <= 1e-12):
                return 0.0
            ring = pts[hull.vertices]
            return min(_segment_distance(ring[i], ring[(i + 1) % len(ring)], q)
                       for i in range(len(ring)))
    if len(pts) >= 2:
        axis = pts[-1] - pts[0] if len(pts) == 2 else np.linalg.svd(pts - pts.mean(0))[2][0]
        t = (pts - pts[0]) @ axis
        return _segment_distance(pts[int(np.argmin(t))], pts[int(np.argmax(t))], q)
    return float(np.linalg.norm(q - pts[0]))


def _segment_distance(a: np.ndarray, b: np.ndarray, q: np.ndarray) -> float:
    ab = b - a
    length2 = float(ab @ ab)  # 0 also when tiny components underflow on squaring
    t = 0.0 if length2 == 0.0 else float(np.clip((q - a) @ ab / length2, 0.0, 1.0))
    return float(np.linalg.norm(q - (a + t * ab)))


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
        # the F/T plate without the peg (mount "seated"), whose object can be dislodged
        mount = getattr(world.obj, "mount", None)
        self.seated = mount if mount is not None and not mount.peg else None
        self.dislodged_rise_m: float | None = None  # the object's rise when first dislodged

    def observe(self) -> None:
        pose = self.gt.object_pose()
        if pose is None:
            return
        if not self.touched and self.gt.hand_touches_object():
            self.touched = True
        self.max_rise = max(self.max_rise, self.gt.object_rise_m(pose))
        if self.seated is not None and self.dislodged_rise_m is None and self.seated.dislodged():
            self.dislodged_rise_m = self.gt.object_rise_m()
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

    def _dislodged_note(self) -> str:
        """A seated object that was pushed off its rest pose on the way to a lift: when (the
        mount stops checking once the object is off the plate, so this is before the lift
        out; a rise near 0 = pushed before the lift began)."""
        if self.dislodged_rise_m is None:
            return ""
        return (f"; dislodged from the seated mount first, at "
                f"{round(self.dislodged_rise_m * 1000) + 0} mm of rise")

    def tilt(self) -> float:
        """How far (rad) the object's vertical axis has turned since the start."""
        pose = self.gt.object_pose()
        if pose is None or self.start_pose is None:
            return 0.0

        def up_angle(roll: float, pitch: float) -> float:  # the body z axis from world z
            return math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))

        return abs(up_angle(*pose[3:5]) - up_angle(*self.start_pose[3:5]))

    def judge(self, skill_outcome: str = "success") -> Judgement:
        j = self._judge(skill_outcome)
        points = self.gt.hand_object_contact_points()
        j.holding_links = tuple(sorted({name for name, _, _ in points}))
        pose = self.gt.object_pose()
        if points and pose is not None:
            xy = np.array([pos[:2] for _, pos, _ in points])
            j.hold_offset_m = hull_distance(xy, np.asarray(pose[:2], dtype=float))
            half_pad = 0.5 * float(self.world.hand.info().params.get("finger_width_m", 0.0))
            j.encloses = j.hold_offset_m <= half_pad
        return j

    def _judge(self, skill_outcome: str) -> Judgement:
        rise, disp = self.gt.object_rise_m(), self.displacement()
        held = self.gt.object_held(MIN_RISE_M)
        if held:
            return Judgement(True, "success", "lifted and still held" + self._dislodged_note(),
                             rise, disp)
        if self.max_rise >= MIN_RISE_M:
            if self.max_speed >= EJECT_SPEED_M_S and rise < MIN_RISE_M:
                return Judgement(False, "ejected", f"thrown out at {self.max_speed:.2f} m/s",
                                 rise, disp)
            return Judgement(False, "slipped", "rose with the hand but is no longer held"
                             + self._dislodged_note(), rise, disp)
        if self.seated is not None and self.seated.dislodged():
            return Judgement(False, "pushed_away", "dislodged from the seated mount (moved "
                             f"{disp * 1000:.0f} mm, tilted {math.degrees(self.tilt()):.0f} "
                             "deg), not lifted", rise, disp)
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
