"""Open-loop close (baseline of §5.4.2-5.4.3): move to the target, drive every tendon to a
fixed travel, lift. Works with stiff (`ihy_stiff`) or compliant fingers.
"""

from __future__ import annotations

from typing import ClassVar

from grasp_nodes.core.skills.base import Param, register
from grasp_nodes.core.skills.ihy_common import (
    OVERHEAD_PARAMS,
    OverheadIhySkill,
    preshape_param,
)


@register
class OpenLoopClose(OverheadIhySkill):
    name = "open_loop_close"
    template_object = "tape_roll"
    summary = "baseline: close every tendon to a fixed travel, lift"
    LIFTED = "closed open-loop and lifted"
    PARAMS: ClassVar[dict[str, Param]] = {
        **OVERHEAD_PARAMS,
        "preshape": preshape_param("spherical", "§5.4.3: 'spherical fingertip grasp' "
                                   "(§5.4.2's bottle is a power grasp: preshape 0)"),
        "close_travel_m": Param(0.03, 0.0, 0.045, "tendon travel of the close; assumed"),
        "close_time_s": Param(1.5, 0.05, 10.0, "wait for the close; assumed"),
    }

    def on_arrived(self, t: float) -> None:
        for f in self.hand.fingers:
            self.tr.s[f] = self.p["close_travel_m"]
        self.goto("close", t)

    def _on_close(self, batch, contacts, t):
        self.lift_after(self.p["close_time_s"], batch, t)
        return self.hold_move(batch, contacts)
