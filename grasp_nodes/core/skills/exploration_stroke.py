"""Exploration stroke: sweep the compliant two-link finger around an unknown object (§4.3).

The exploration protocol of thesis §4.3.4 made autonomous (§4.3.3: "simply stroking the finger
along the object will tend to create a path that passes through unoccupied members of the
contact set"): for each planned approach direction around a target region the skill
approaches to contact (contact = distal joint deflection past 15°, §4.3.4), presses a little
further, rolls the finger about the contact ("roll the finger against surface to generate
rotation around the axis perpendicular to finger axis and normal surface", §4.3.4), strokes
along the surface holding the deflection, in 3D slides along the flexion axis (§4.3.3: "the top
and bottom of the finger will create dangling members ... additional motions would be
required"), retracts and moves on. With a small tilt the fingertip leads (fingertip tracing,
Fig. 4.3d: flat and concave regions).

Planning uses ONLY the request (target region centre = request target x, y, z; its radius =
parameter `extent_m`) and the finger's own state (measured palm pose, encoder deflection,
contact detector). It never reads ground truth.

States: transit -> move_in -> approach -> press -> roll -> stroke -> [slide] -> retract, per
approach; then "success" if any contact was made, "missed" otherwise.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from grasp_nodes.core.contact_fusion import HandContactDetector
from grasp_nodes.core.hand_port import ArmCmd, HandCmd, HandInfo, SensorBatch
from grasp_nodes.core.skills.base import Param, Skill, register

if TYPE_CHECKING:
    from grasp_nodes.core.space_sweeper.finger_state import FingerKinematics

CONTACT_THRESHOLD_RAD = math.radians(15.0)  # §4.3.4: contact when the deflection passes 15°
ARRIVE_TOL_M = 0.001  # §2.4 "within 1mm"
ARRIVE_TOL_RAD = 0.02  # yaw (assumed)


def deflection_source(hand: HandInfo):
    """HandContactDetector deflection source for the test finger: its encoder reads the angle
    across the compliant joint directly (rest = 0), keyed by the finger name."""
    joints = tuple(hand.encoder_joints)
    fingers = tuple(hand.fingers[: len(joints)])

    def source(batch: SensorBatch):
        rows, times = [], []
        for s in sorted(batch.encoders, key=lambda s: s.t):
            if all(j in s.names for j in joints):
                pos = np.asarray(s.position, float)
                rows.append([pos[s.names.index(j)] for j in joints])
                times.append(s.t)
        return np.array(times), fingers, np.array(rows, float).reshape(len(times), len(joints))

    return source


def make_detector(hand: HandInfo, params: dict | None = None):
    """The contact detector of the test finger: deflection past 15° (§4.3.4)."""
    merged = {"deflection.angle_threshold_rad": CONTACT_THRESHOLD_RAD, **(params or {})}
    return HandContactDetector(hand, merged, deflection_source=deflection_source(hand))


def _rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@register
class ExplorationStroke(Skill):
    name = "exploration_stroke"
    hands = ("test_finger",)
    template_object = "any static object inside the target region (§4.3.2)"
    summary = "approach-roll-stroke exploration around a target region for the space sweeper"
    PARAMS: ClassVar[dict[str, Param]] = {
        "extent_m": Param(0.06, 0.01, 0.3, "radius of the target region around the target"),
        "clearance_m": Param(0.02, 0.005, 0.1, "tip starts this far outside the region"),
        "transit_m": Param(0.04, 0.01, 0.2, "extra stand-off for moves between approaches"),
        "n_directions": Param(12, 1, 72, "approach directions evenly spaced around the target"),
        "start_angle_rad": Param(-math.pi / 2, -math.pi, math.pi, "first approach direction"),
        "tilt_rad": Param(math.radians(50), -1.4, 1.4, "finger heading vs approach direction"),
        "tip_passes": Param(0, 0, 1, "1: a second pass with the fingertip leading"),
        "tip_tilt_rad": Param(math.radians(15), -1.4, 1.4, "tilt of the fingertip pass"),
        "tip_fan": Param(1, 1, 9, "fingertip pass: parallel approach lines per direction"),
        "tip_fan_m": Param(0.01, 0.0, 0.1, "fingertip pass: spacing of those lines"),
        "min_tip_radius_m": Param(0.0, 0.0, 0.3, "approach gives up when the tip gets here"),
        "approach_speed": Param(0.02, 0.002, 0.1, "m/s near the object (§2.6: slow)"),
        "transit_speed": Param(0.1, 0.01, 0.25, "m/s between approaches"),
        "press_rad": Param(math.radians(22), 0.1, 1.0, "deflection held while rolling/stroking"),
        "press_max_m": Param(0.008, 0.0, 0.03, "press at most this far past the contact"),
        "max_deflection_rad": Param(math.radians(55), 0.3, 1.15, "back off beyond this"),
        "roll_rad": Param(math.radians(25), 0.0, 1.0, "roll amplitude about the contact"),
        "roll_rate": Param(0.5, 0.05, 2.0, "rad/s"),
        "stroke_m": Param(0.02, 0.0, 0.2, "stroke length along the surface"),
        "stroke_speed": Param(0.01, 0.002, 0.05, "m/s along the surface"),
        "stroke_gain": Param(0.1, 0.0, 1.0, "m/s of normal correction per rad of error"),
        "axis_slide_m": Param(0.0, 0.0, 0.03, "3D: slide along the flexion axis by +-this"),
        "n_layers": Param(1, 1, 9, "3D: exploration heights around the target z"),
        "layer_spacing_m": Param(0.01, 0.001, 0.1, "3D: spacing of the heights"),
        "link_radius_m": Param(0.0075, 0.001, 0.05, "half thickness of the finger links"),
    }
    COMMON: ClassVar[dict[str, Param]] = {
        "timeout_s": Param(600.0, 0.1, 3600.0, "give up after this long (s)")}

    def first_state(self) -> str:
        return "transit"

    def _begin(self, t: float) -> None:
        # imported here: the mapper's package (numba, scipy.spatial: ~0.5 s) loads only when a
        # stroke runs, not in every process that registers the skills (a sweep worker's start)
        from grasp_nodes.core.space_sweeper.finger_state import kinematics_for

        self.kin: FingerKinematics = kinematics_for(self.hand, self.p["link_radius_m"])
        self.length = float(sum(self.kin.link_lengths))
        self.plan = self._plan()
        self.n_side = int(self.p["n_directions"]) if self.p["tip_passes"] >= 1 else len(self.plan)
        self.k = 0
        self.n_contacts = 0
        self.n_missed = 0
        self.q = np.array(self.kin.rest_angles, float)
        self._in_contact = False
        super()._begin(t)
        self._enter_transit(t)

    # ------------------------------------------------------------------ planning
    def _plan(self) -> list[tuple[float, float, float, float]]:
        """(approach angle, tilt, height, lateral offset) per approach, from the request only.

        The fingertip pass (Fig. 4.3d) runs `tip_fan` parallel approach lines per direction,
        `tip_fan_m` apart across the target, so that some line enters a concavity narrower
        than the region instead of bridging its mouth."""
        p = self.p
        n, z0 = int(p["n_directions"]), float(self.target[2])
        layers = int(p["n_layers"])
        zs = [z0 + (i - (layers - 1) / 2) * p["layer_spacing_m"] for i in range(layers)]
        fan = int(p["tip_fan"])
        offsets = [(j - (fan - 1) / 2) * p["tip_fan_m"] for j in range(fan)]
        passes = [(p["tilt_rad"], [0.0])]
        if p["tip_passes"] >= 1:
            passes.append((p["tip_tilt_rad"], offsets))
        plan = []
        for z in zs:
            for tilt, offs in passes:
                for i in range(n):
                    a = _wrap(p["start_angle_rad"] + 2 * math.pi * i / n)
                    plan.extend((a, tilt, z, off) for off in offs)
        return plan

    def _geometry(self, k: int):
        """Approach direction d (toward the centre), heading, start flange xy, yaw, z."""
        a, tilt, z, off = self.plan[k]
        c = np.asarray(self.target[:2], float)
        d = -np.array([math.cos(a), math.sin(a)])
        heading = math.atan2(d[1], d[0]) + tilt
        h = np.array([math.cos(heading), math.sin(heading)])
        perp = np.array([-d[1], d[0]])
        tip = c - d * (self.p["extent_m"] + self.p["clearance_m"]) + perp * off
        flange = tip - h * self.length
        return d, heading, flange, _wrap(heading - self.kin.base_heading), z

    # ------------------------------------------------------------------ helpers
    def _measure(self, batch: SensorBatch) -> None:
        self.q = self.kin.joint_angles(batch, self.q)
        self.pose = np.asarray(batch.arm_pose, float) if batch.arm_pose is not None else None

    def _tip_pass(self) -> bool:
        return self.p["tip_passes"] >= 1 and self.k >= self.n_side

    def _deflection(self) -> float:
        return abs(self.kin.deflection(self.q))

    def _arrived(self, goal: np.ndarray, tol: float = ARRIVE_TOL_M) -> bool:
        if self.pose is None:
            return False
        err = self.pose - goal
        return bool(np.all(np.abs(err[:3]) <= tol) and abs(_wrap(err[3])) <= ARRIVE_TOL_RAD)

    def _goto(self, goal: np.ndarray, speed: float) -> ArmCmd:
        return ArmCmd("position", np.asarray(goal, float).copy(), float(speed))

    def _contact(self, contacts) -> bool:
        if contacts is not None and self.kin.distal in contacts.links:
            return bool(contacts.links[self.kin.distal].in_contact)
        return self._deflection() >= CONTACT_THRESHOLD_RAD

    def _next(self, t: float) -> None:
        self.k += 1
        if self.k >= len(self.plan):
            self.extra.update(contacts=self.n_contacts, approaches=len(self.plan),
                              missed_approaches=self.n_missed)
            if self.n_contacts:
                self.finish("success", f"{self.n_contacts} contacts in {len(self.plan)} "
                            "approaches", t)
            else:
                self.finish("missed", "no contact in any approach", t)
            return
        self._enter_transit(t)

    def _enter_transit(self, t: float) -> None:
        d, _, flange, yaw, z = self._geometry(self.k)
        self.d = d
        stand = flange - d * self.p["transit_m"]
        self.goal = np.array([stand[0], stand[1], z, yaw])
        self.goto("transit", t)

    # ------------------------------------------------------------------ states
    def _on_transit(self, batch, contacts, t):
        self._measure(batch)
        if self._arrived(self.goal, 0.003) or self.elapsed(t) > 15.0:
            _, _, flange, yaw, z = self._geometry(self.k)
            self.goal = np.array([flange[0], flange[1], z, yaw])
            self.goto("move_in", t)
        return self._goto(self.goal, self.p["transit_speed"]), HandCmd("hold")

    def _on_move_in(self, batch, contacts, t):
        self._measure(batch)
        if self._contact(contacts):  # the region was smaller than the object: start here
            return self._start_press(t)
        if self._arrived(self.goal, 0.002) or self.elapsed(t) > 10.0:
            travel = self.p["extent_m"] + self.p["clearance_m"] - self.p["min_tip_radius_m"]
            if self._tip_pass():  # the tip leads through the whole region: a concavity's
                travel += self.p["extent_m"]  # floor may lie beyond the centre (Fig. 4.3d)
            self.start_xy = self.goal[:2].copy()
            self.goal = self.goal.copy()
            self.goal[:2] += self.d * max(travel, 0.0)
            self.goto("approach", t)
        return self._goto(self.goal, self.p["approach_speed"]), HandCmd("hold")

    def _on_approach(self, batch, contacts, t):
        self._measure(batch)
        if self._contact(contacts):
            return self._start_press(t)
        if self._arrived(self.goal, 0.002) or self.elapsed(t) > 30.0:
            self.n_missed += 1
            return self._start_retract(t)
        return self._goto(self.goal, self.p["approach_speed"]), HandCmd("hold")

    def _start_press(self, t: float):
        self.n_contacts += 1
        self.press_from = self.pose[:2].copy()
        self.ref = self.pose.copy()
        self.goto("press", t)
        return ArmCmd("stop"), HandCmd("hold")

    def _on_press(self, batch, contacts, t):
        self._measure(batch)
        pressed = np.linalg.norm(self.ref[:2] - self.press_from)
        if (self._deflection() >= self.p["press_rad"] or pressed >= self.p["press_max_m"]
                or self.elapsed(t) > 3.0):
            return self._start_roll(t)
        self.ref[:2] += self.d * self.p["approach_speed"] * 0.5 * self.hand_dt(t)
        return self._goto(self.ref, self.p["approach_speed"]), HandCmd("hold")

    def hand_dt(self, t: float) -> float:
        dt = t - getattr(self, "_t_last", t)
        self._t_last = t
        return dt if 0.0 < dt < 0.1 else 0.01

    def _start_roll(self, t: float):
        pose = self.kin.pose(self.pose, self.q, 2)
        distal = pose.links[-1]
        tip = distal.origin + distal.rotation[:, 0] * distal.length
        self.pivot = tip + distal.rotation[:, 1] * self.kin.link_radius_m  # contact-side corner
        self.roll_base = self.pose.copy()
        self.roll_a = 0.0
        self.roll_seq = [self.p["roll_rad"], 0.0, -self.p["roll_rad"], 0.0]
        self.goto("roll", t)
        return ArmCmd("stop"), HandCmd("hold")

    def _on_roll(self, batch, contacts, t):
        self._measure(batch)
        step = self.p["roll_rate"] * self.hand_dt(t)
        if self._deflection() > self.p["max_deflection_rad"] and self.roll_seq:
            self.roll_seq = [0.0] if self.roll_seq[0] != 0.0 else self.roll_seq
        if not self.roll_seq or self.elapsed(t) > 20.0:
            return self._start_stroke(t)
        aim = self.roll_seq[0]
        self.roll_a += float(np.clip(aim - self.roll_a, -step, step))
        if abs(self.roll_a - aim) < 1e-9:
            self.roll_seq.pop(0)
        b = self.roll_base
        xy = self.pivot + _rot(self.roll_a) @ (b[:2] - self.pivot)
        target = np.array([xy[0], xy[1], b[2], _wrap(b[3] + self.roll_a)])
        return self._goto(target, 0.25), HandCmd("hold")

    def _start_stroke(self, t: float):
        _, heading, _, _, _ = self._geometry(self.k)
        h = np.array([math.cos(heading), math.sin(heading)])
        perp = np.array([-self.d[1], self.d[0]])
        self.tangent = perp if perp @ h < 0 else -perp  # the tip trails: no jamming
        self.ref = self.roll_base.copy()
        self.stroked = 0.0
        self.goto("stroke", t)
        return ArmCmd("stop"), HandCmd("hold")

    def _on_stroke(self, batch, contacts, t):
        self._measure(batch)
        if self.stroked >= self.p["stroke_m"] or self.elapsed(t) > 20.0:
            return self._start_slide(t)
        dt = self.hand_dt(t)
        err = self.p["press_rad"] - self._deflection()
        if self._deflection() > self.p["max_deflection_rad"]:
            err = -1.0
        u_n = float(np.clip(self.p["stroke_gain"] * err, -0.02, 0.02))
        v = self.p["stroke_speed"] * dt
        self.ref[:2] += self.tangent * v + self.d * u_n * dt
        self.stroked += v
        return self._goto(self.ref, 0.25), HandCmd("hold")

    def _start_slide(self, t: float):
        s = self.p["axis_slide_m"]
        self.slide_seq = [s, -s, 0.0] if s > 0 else []
        self.ref = self.pose.copy() if self.pose is not None else self.ref
        self.ref[3] = self.roll_base[3]
        self.slide_z0 = float(self.plan[self.k][2])
        self.goto("slide", t)
        return ArmCmd("stop"), HandCmd("hold")

    def _on_slide(self, batch, contacts, t):
        self._measure(batch)
        if not self.slide_seq or self.elapsed(t) > 10.0:
            return self._start_retract(t)
        aim = self.slide_z0 + self.slide_seq[0]
        step = self.p["approach_speed"] * self.hand_dt(t)
        self.ref[2] += float(np.clip(aim - self.ref[2], -step, step))
        if abs(self.ref[2] - aim) < 1e-9:
            self.slide_seq.pop(0)
        return self._goto(self.ref, 0.25), HandCmd("hold")

    def _start_retract(self, t: float):
        back = self.p["extent_m"] + self.p["clearance_m"] + self.p["transit_m"]
        pose = self.pose if self.pose is not None else self.goal
        self.goal = pose.copy()
        self.goal[:2] = pose[:2] - self.d * back
        self.goal[2] = float(self.plan[self.k][2])
        self.goto("retract", t)
        return ArmCmd("stop"), HandCmd("hold")

    def _on_retract(self, batch, contacts, t):
        self._measure(batch)
        if self._arrived(self.goal, 0.003) or self.elapsed(t) > 10.0:
            self._next(t)
            if self.done:
                return ArmCmd("stop"), HandCmd("hold")
        return self._goto(self.goal, self.p["transit_speed"]), HandCmd("hold")

    def target_from_estimate(self, estimate, hand: HandInfo) -> np.ndarray:
        """Region centre = the estimate's centroid at half its height (or 5 cm up)."""
        h = getattr(estimate, "height_m", float("nan"))
        z = 0.5 * h if math.isfinite(h) else 0.05
        x, y = estimate.centroid_xy
        return np.array([x, y, z, 0.0])
