"""Pinch grasp, thesis §6.3.2, Algorithm 3: the two fingers rotated to meet (thumb unused).

For objects smaller than the finger width, which the surface grasp cannot take (§6.3.2).
1-2 move over the object, aligned: the target is the palm pose whose centre is over the object
(the trial's zero pose), palm z across the object's minor axis (the pinched fingers close along
palm z: CLOSING_YAW); the two fingers meet at palm x = +`pinch_x_m` (their bases), so the
skill shifts the palm by -`pinch_x_m` along palm x to put the pinch point over the object;
3 preshape to pinch (fourth motor, §6.3) with f0/f1 partly closed (proximal links vertical)
and the thumb open; 4 guarded move towards the supporting surface until contact; 5 "rotate
hand around fingertips so in plane of pinch": the simulated arm has only yaw, so the pinch
plane is set by the preshape and the target yaw; the hand instead rises by `backoff_m` so the
fingertips leave the table (their taxels would otherwise keep reporting the table);
6 close f0, f1 until their taxels show the object (each finger independently, §5.4.3 rule);
7 tighten by the §5.4.3 4 mm; then lift.

Contact sources (`use_deflection`, default 1): Alg. 3 step 3 preshapes the hand "so it can
detect contact through tactile sensing and joint deflection" and step 6 closes "until distal
joint deflection or tactile sensors shows object in fingers", so the taxels and the §6.3
distal-deflection channel both count, in the descent and in the close (fixed from the text
before any trial, docs/parameters.md).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from grasp_nodes.core.skills.base import Param, pose_plus, register
from grasp_nodes.core.skills.guarded import GuardedMove
from grasp_nodes.core.skills.ihy_common import (
    OVERHEAD_PARAMS,
    DescendingIhySkill,
    descent_params,
    preshape_angle,
    tighten_param,
)

PINCH_FINGERS = ("f0", "f1")


@register
class PinchGrasp(DescendingIhySkill):
    name = "pinch_grasp"
    template_object = "cylinder:r=0.008,h=0.03,mass=0.02,mu=0.5"
    summary = "§6.3.2 Algorithm 3: pinch preshape, guarded move down, close two fingers"
    LIFTED = "pinched and lifted"
    PARAMS: ClassVar[dict[str, Param]] = {
        **OVERHEAD_PARAMS,
        "use_deflection": Param(1.0, 0.0, 1.0, "1 = count distal-deflection contacts with the "
                                "taxels: Alg. 3 step 3 'tactile sensing and joint deflection', "
                                "step 6 'distal joint deflection or tactile sensors'"),
        "pinch_x_m": Param(0.035, 0.0, 0.1, "palm x of the f0/f1 bases where the pinch "
                           "closes (config/hands/ihy.yaml geometry.finger_x)"),
        "preshape_travel_m": Param(0.006, 0.0, 0.045, "f0/f1 partly closed: r_prox x "
                                   "open_splay = 10 mm x 0.6 rad puts the proximal links "
                                   "vertical (gap between the tips ~34 mm)"),
        **descent_params("time for the preshape motor; assumed (RX-28 no-load 8.9 rad/s: "
                         "pi/2 in 0.2 s)"),
        "backoff_m": Param(0.002, 0.0, 0.05, "rise after the surface contact, so the tips "
                           "leave the table; derived from the class: the closing tips rise "
                           "~3 mm more on their arc before they meet (measured), so they "
                           "pass below the top of the class's lowest objects (5 mm, "
                           "config/object_classes.yaml) only from <= 2 mm; was 8 mm "
                           "(assumed for the Baxter z dead band; the arm rose the full 8 mm, "
                           "and the tips met 11 mm up, above 5-7 mm objects: "
                           "docs/parameters.md, session 6)"),
        "pinch_yaw_rad": Param(0.0, -1.6, 1.6, "extra yaw into the pinch plane; assumed"),
        "tighten_m": tighten_param("tightening after contact (§5.4.3: 4 mm)"),
    }

    CLOSING_YAW = math.pi / 2  # the pinched f0/f1 meet along palm z, not palm x
    PRESHAPE_TRAVEL: ClassVar[dict[str, str]] = dict.fromkeys(PINCH_FINGERS,
                                                               "preshape_travel_m")

    def first_state(self) -> str:
        goal = np.array(self.target, dtype=float)
        yaw = goal[3]
        goal[:2] -= self.p["pinch_x_m"] * np.array([math.cos(yaw), math.sin(yaw)])
        self.begin_overhead(goal, preshape_angle(self.hand, 2.0))
        for f in PINCH_FINGERS:
            self.tr.s[f] = self.p["preshape_travel_m"]
        return "move_over"

    def on_surface(self, batch, t: float) -> None:
        pose = pose_plus(np.asarray(batch.arm_pose), np.array([0, 0, self.p["backoff_m"]]))
        pose[3] += self.p["pinch_yaw_rad"]
        self.move = GuardedMove(pose, self.p["descend_speed_m_s"])
        self.goto("rotate", t)

    def _on_rotate(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.finished:
            self.hold = np.asarray(batch.arm_pose, dtype=float)
            # beyond = the whole travel: each finger closes until it touches (Alg. 3 step 6)
            self.crc = self.contact_close(PINCH_FINGERS, self.p["max_travel_m"])
            self.goto("close", t)
        return arm, self.tr.cmd()

    def _on_close(self, batch, contacts, t):
        if self.crc.step(self.hand, contacts):
            self.extra["stopped"] = dict(self.crc.stopped)
            if not all(why == "contact" for why in self.crc.stopped.values()):
                self.finish("missed", f"pinch closed without both fingers on the object "
                            f"({self.crc.stopped})", t)
            else:
                self.goto("settle", t)
        return self.hold_pose(self.hold), self.tr.cmd()

    def _on_settle(self, batch, contacts, t):
        self.lift_after(self.p["settle_s"], batch, t)
        return self.hold_pose(self.hold), self.tr.cmd()
