"""Fingerwalk manipulation, thesis §6.3.3, Algorithm 4 (Fig. 6.10).

1 close the fingers onto the object (contact-relative); 2 tighten by a fixed amount (roll onto
the fingertips); 3-9 repeat: for f in (f0, f1): open f by `release_m`, close it until contact,
tighten it again; until a proximal or palm contact (object in the hand) or `max_cycles`
(the time-out of §6.3.3). The arm holds still while walking: the object stays on its support.
Once it is in the hand the skill lifts it (the point of the walk: "a power grasp against the
palm (a stronger grasp more suited to tool use)", §6.3.3), so the trial's 3 s shake judges
the grasp the walk produced.
"""

from __future__ import annotations

from typing import ClassVar

from grasp_nodes.core.hand_port import ArmCmd
from grasp_nodes.core.skills.base import Param, register
from grasp_nodes.core.skills.ihy_common import (
    OVERHEAD_PARAMS,
    ContactRelativeClose,
    OverheadIhySkill,
    finger_in_contact,
    palm_in_contact,
    preshape_param,
    tighten_param,
)

WALK_FINGERS = ("f0", "f1")


@register
class Fingerwalk(OverheadIhySkill):
    name = "fingerwalk"
    template_object = "cylinder:r=0.025,h=0.09,mass=0.05,mu=0.5"
    summary = "§6.3.3 Algorithm 4: walk an object from a fingertip pinch towards the palm"
    TARGET_MODE = "palm_above"
    LIFTED = "object walked into the hand (palm / proximal contact) and lifted"
    PARAMS: ClassVar[dict[str, Param]] = {
        **OVERHEAD_PARAMS,
        "preshape": preshape_param("spherical", "assumed: three fingers around a round object"),
        "tighten_m": tighten_param("tightening that rolls the object (as §5.4.3)"),
        "release_m": Param(0.006, 0.0, 0.03, "opening that releases one finger; assumed"),
        "max_cycles": Param(6, 1, 100, "time-out in cycles (§6.3.3); assumed"),
    }

    def first_state(self) -> str:
        self.cycle, self.k = 0, 0
        return super().first_state()

    def _crc(self, fingers) -> ContactRelativeClose:
        # beyond = the whole travel: each finger closes until it touches (Alg. 4)
        return self.contact_close(fingers, self.p["max_travel_m"])

    def _in_hand(self, contacts) -> bool:
        return palm_in_contact(contacts, self.src) or any(
            finger_in_contact(self.hand, contacts, f, links=(0,), sources=self.src)
            for f in WALK_FINGERS)

    def on_arrived(self, t: float) -> None:
        self.crc = self._crc(self.hand.fingers)
        self.goto("initial_close", t)

    def _on_initial_close(self, batch, contacts, t):
        if self.crc.step(self.hand, contacts):
            self.goto("roll", t)
        return ArmCmd("stop"), self.tr.cmd()

    def _on_roll(self, batch, contacts, t):
        if self.elapsed(t) < self.p["settle_s"]:
            return ArmCmd("stop"), self.tr.cmd()
        if self._in_hand(contacts):
            self.extra["cycles"] = self.cycle
            self.lift_after(0.0, batch, t)
        elif self.cycle >= self.p["max_cycles"]:
            self.extra["cycles"] = self.cycle
            self.finish("timeout", f"no palm/proximal contact after {self.cycle} cycles", t)
        else:
            finger = WALK_FINGERS[self.k % 2]
            self.tr.add(finger, -self.p["release_m"])
            self.walker = finger
            self.goto("release", t)
        return ArmCmd("stop"), self.tr.cmd()

    def _on_release(self, batch, contacts, t):
        if self.elapsed(t) >= self.p["settle_s"]:
            self.crc = self._crc((self.walker,))
            self.goto("reclose", t)
        return ArmCmd("stop"), self.tr.cmd()

    def _on_reclose(self, batch, contacts, t):
        if self.crc.step(self.hand, contacts):
            self.k += 1
            if self.k % 2 == 0:
                self.cycle += 1
            self.goto("roll", t)
        return ArmCmd("stop"), self.tr.cmd()
