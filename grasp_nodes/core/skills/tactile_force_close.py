"""Closed-loop tactile force close on the i-HY hand, thesis §5.4.4 (Fig. 5.10).

"compliant fingers with a closed loop control loop wrapped around the contact forces measured by
the tactile sensors (in this case a simple hysteresis controller)": per finger, tighten while
its taxel force is below `force_lo_n`, loosen above `force_hi_n`, hold in between; after
`hold_s` the grasp is lifted. §5.4.4 gives no numbers for the band, only that the
contact-relative controller was "tuned to match the force applied by the closed-loop
controller": the default band brackets what contact_relative_close's 4 mm tighten applies in
simulation, 1.9-2.7 N per finger on the taxels (tape roll, nominal pose).

Template object: the tape roll (the §5.4.3 light object, grasped and shaken like the other
closing skills). The §5.4.4 experiment itself, the 107 mm cylinder on the F/T mount, is the
ch5-forces preset (`grasp reproduce ch5-forces`): there the force is measured, nothing is
lifted (the 0.5 kg cylinder needs more squeeze than the band gives).
"""

from __future__ import annotations

from typing import ClassVar

from grasp_nodes.core.skills.base import Param, register
from grasp_nodes.core.skills.ihy_common import (
    CONTROL_DT,
    OVERHEAD_PARAMS,
    OverheadIhySkill,
    finger_force,
    preshape_param,
)


@register
class TactileForceClose(OverheadIhySkill):
    name = "tactile_force_close"
    template_object = "tape_roll"
    summary = "§5.4.4 hysteresis loop on taxel forces, then lift"
    LIFTED = "force-regulated close and lifted"
    PARAMS: ClassVar[dict[str, Param]] = {
        **OVERHEAD_PARAMS,
        "preshape": preshape_param("spherical", "assumed: around a round object from above"),
        "force_lo_n": Param(1.5, 0.0, 20.0, "tighten below this finger force (taxels); "
                            "matched to the contact-relative close (§5.4.4, module doc)"),
        "force_hi_n": Param(3.0, 0.0, 40.0, "loosen above this finger force (taxels); "
                            "matched to the contact-relative close (§5.4.4, module doc)"),
        "hold_s": Param(2.0, 0.1, 20.0, "run the loop this long before lifting; assumed"),
    }

    def on_arrived(self, t: float) -> None:
        self.goto("regulate", t)

    def regulate(self, contacts) -> None:
        step = self.p["close_rate_m_s"] * CONTROL_DT
        for f in self.hand.fingers:
            force = finger_force(self.hand, contacts, f)
            if force < self.p["force_lo_n"]:
                self.tr.add(f, step)
            elif force > self.p["force_hi_n"]:
                self.tr.add(f, -step)

    def _on_regulate(self, batch, contacts, t):
        self.regulate(contacts)
        self.lift_after(self.p["hold_s"], batch, t)
        return self.hold_move(batch, contacts)

    def _on_lift(self, batch, contacts, t):
        self.regulate(contacts)  # the loop keeps running while lifting
        return super()._on_lift(batch, contacts, t)
