"""Pieces shared by the SDM-hand skills (thesis ch. 2): close by tendon tension, then lift.

Target convention for SDM skills: the believed "zero position" of §2.4, "the point at which the
hand contacts the object without any deflection, centered on the object". From a perception
estimate that is the centroid moved back along the palm normal to where the open hand's
proximal links first touch the estimate's ellipse (`first_touch_standoff`).
"""

from __future__ import annotations

import numpy as np

from grasp_nodes.core.hand_port import ArmCmd, HandCmd, HandInfo
from grasp_nodes.core.skills.base import Param, palm_axes, pose_plus
from grasp_nodes.core.skills.guarded import GuardedMove

SDM_CLOSE_PARAMS = {
    "close_tension_n": Param(80.0, 1.0, 80.0, "motor tendon tension to grasp (N); assumed, "
                             "sized for the heavier §2.4 object: the 0.28 kg block needs a "
                             "squeeze x mu 0.5 > 2.7 N, which 40 N (4.4 N squeeze) misses"),
    "close_time_s": Param(0.8, 0.05, 10.0, "wait for the fingers to close (s); assumed"),
    "lift_m": Param(0.08, 0.0, 0.3, "lift height (s2.4: shoulder roll lifts the object out)"),
    "lift_speed_m_s": Param(0.05, 0.001, 0.25, "lift speed; assumed"),
    "approach_speed_m_s": Param(0.05, 0.001, 0.25, "approach speed; assumed (arm default)"),
}
DEFAULT_HEIGHT_M = 0.075  # palm height when the estimate carries none: half a 15 cm object


def zero_pose_from_estimate(estimate, hand: HandInfo, yaw: float = 0.0) -> np.ndarray:
    """§2.4 zero position from an ObjectEstimate: centred on the object, at the depth where the
    open hand first touches it (the estimate's ellipse against the splayed proximal links,
    `first_touch_standoff`)."""
    cx, cy = estimate.centroid_xy
    z = estimate.height_m / 2 if np.isfinite(estimate.height_m) else DEFAULT_HEIGHT_M
    pose = np.array([cx, cy, z, yaw], dtype=float)
    normal, _ = palm_axes(hand, yaw)
    return pose_plus(pose, -normal * first_touch_standoff(estimate, hand, yaw))


def first_touch_standoff(estimate, hand: HandInfo, yaw: float = 0.0) -> float:
    """Distance (m) from the palm to the object's centre when the open hand first touches it.

    The object is the estimate's ellipse; each side's proximal link is a line from its base
    (inner face at palm_width/2 - thickness/2 across) splayed outwards by proximal_rest. The
    ellipse touches that line when its support in the line's outward normal u equals the
    line's offset: yc sin(a) + b_in cos(a) = h(u). The palm itself stops it at the minor
    half-axis. A contact beyond the proximal link (very wide objects) is not modelled.
    """
    k = hand.params
    a_half = float(estimate.major_axis_length_m) / 2
    b_half = float(estimate.minor_axis_length_m) / 2
    splay = float(k.get("proximal_rest_rad", 0.0))
    b_in = float(k.get("palm_width_m", 0.0)) / 2 - float(k.get("link_thickness_m", 0.0)) / 2
    if splay <= 1e-6:
        return b_half
    rel = float(estimate.major_axis_yaw) - yaw  # major axis w.r.t. palm x
    e1, e2 = np.array([np.cos(rel), np.sin(rel)]), np.array([-np.sin(rel), np.cos(rel)])
    reach = b_half
    for side in (-1.0, 1.0):  # palm frame: x across, y along the normal
        u = np.array([side * np.cos(splay), -np.sin(splay)])
        h = float(np.hypot(a_half * u @ e1, b_half * u @ e2))
        reach = max(reach, (h - b_in * np.cos(splay)) / np.sin(splay))
    return reach


def close_cmd(tension_n: float) -> HandCmd:
    return HandCmd("tension", {"tendon": float(tension_n)})


class CloseAndLift:
    """Close at the current pose, wait, then lift straight up; `status` done when arrived."""

    def __init__(self, p: dict, pose: np.ndarray) -> None:
        self.p = p
        self.pose = np.array(pose, dtype=float)
        self.phase = "close"
        self.t0: float | None = None
        self.lift = GuardedMove(pose_plus(self.pose, np.array([0.0, 0.0, p["lift_m"]])),
                                p["lift_speed_m_s"])

    def step(self, batch, contacts, t: float) -> tuple[ArmCmd, HandCmd]:
        if self.t0 is None:
            self.t0 = t
        hand = close_cmd(self.p["close_tension_n"])
        if self.phase == "close":
            if t - self.t0 >= self.p["close_time_s"]:
                self.phase = "lift"
            return ArmCmd("stop"), hand
        arm = self.lift.command(batch, contacts)
        if self.lift.finished:
            self.phase = "done"
        return arm, hand

    @property
    def finished(self) -> bool:
        return self.phase == "done"
