"""Surface grasp (overhead fingertip grasp), thesis §6.3.1, Algorithm 2, Fig. 6.8.

1-2 move over the object (x, y), aligned to its major axis (the target pose); 3 preshape
partly closed so the fingertip pads face the table; 4 guarded move towards the supporting
surface (world -z, the palm normal of the overhead mounting) until contact; 5 'maintain
contact' mode: each finger tightens its tendon while it senses no contact; 6-10 lift by STEP,
wait, read the proximal encoders, until the base angles stop increasing (the fingertips
caught the object: §6.3.1 "detected by the change in closure rate of the base angles");
11 tighten; then lift the object off the table. The closure is "caught" only when every
finger senses contact as its angle stops; a finger that stopped at its closing stop without
contact closed on nothing (outcome "missed").

Step 8 "Wait (for fingers to stop)" is taken literally: after each STEP the arm holds while
any finger still closes (its base angle gained more than `angle_eps_rad` over the last
`wait_s`), up to `wait_max_s`. A fixed wait let the arm keep rising while the free fingers
were still closing, so their tips reached the object's wall several mm up, and on an object
a few mm tall they met its top edge or passed over it (measured on an 8 mm box: tips touched
at 7 mm of its 8.1 mm, then slid over; session 6, docs/parameters.md).

"Stop increasing" is judged only over steps in which the arm measurably rose (the Baxter arm
has a z dead band of several mm, §5.4.1, so a commanded STEP may not move it at all: no rise,
no information) and only after the base angles have been seen increasing once (a closure
RATE change needs a closure first; fingers still pressed on the table right after the
guarded stop do not close during the first rise). The first reading is the one at the surface
contact: a narrow object's edges may be reached while the first STEP is still being taken up.

Contact sources (`use_deflection`, default 1): Alg. 2 step 3 preshapes the hand "so it can
detect contact through tactile sensing and joint deflection", and the guarded move "stops
when the fingers contact the surface as detected by a threshold on the tactile sensors or
deflection of the distal joints" (§6.3.1); the deflection fills the flexure's taxel blind
spot (§6.3). So the taxels and the §6.3 distal-deflection channel both count, in every step
that senses contact (fixed from the text before any trial, docs/parameters.md).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from grasp_nodes.core.skills.base import Param, pose_plus, register
from grasp_nodes.core.skills.ihy_common import (
    CONTROL_DT,
    OVERHEAD_PARAMS,
    DescendingIhySkill,
    descent_params,
    finger_in_contact,
    proximal_angles,
    tighten_param,
)

RISE_FRACTION = 0.5  # a step "rose" when the measured z gained half a STEP (assumed)


@register
class SurfaceGrasp(DescendingIhySkill):
    name = "surface_grasp"
    template_object = "allen_wrench"
    summary = "§6.3.1 Algorithm 2: guarded move to the surface, lift while fingers scrape"
    LIFTED = "surface grasp closed and lifted"
    PARAMS: ClassVar[dict[str, Param]] = {
        **OVERHEAD_PARAMS,
        "use_deflection": Param(1.0, 0.0, 1.0, "1 = count distal-deflection contacts with the "
                                "taxels: Alg. 2 step 3 'tactile sensing and joint deflection', "
                                "§6.3.1 'tactile sensors or deflection of the distal joints'"),
        "preshape_travel_m": Param(
            0.004, 0.0, 0.045, "partly-closed preshape (Alg. 2 step 3): 4 mm of tendon puts "
            "the free fingertips' inner edges 52 mm from the palm centre (free_fingertip; "
            "sim 52 mm): with the Baxter arm's 9 mm horizontal error (config/sim.yaml) "
            "they straddle objects up to 86 mm wide (the class bound, "
            "config/object_classes.yaml) and land on the table; was 7 mm (tips 20 mm out: "
            "they landed on top of anything wider than ~3 cm, docs/parameters.md)"),
        **descent_params("time for the fingers to reach the preshape; assumed (RX-28 at its "
                         "torque limit needs ~0.3 s)"),
        "step_m": Param(0.002, 0.0002, 0.02, "STEP of Algorithm 2; assumed (a fraction of "
                        "the 29 mm object height so the tips cannot jump over it)"),
        "wait_s": Param(0.15, 0.01, 2.0, "wait for the fingers to stop (Alg. 2 step 8): "
                        "the least wait, and the window over which a finger counts as "
                        "stopped; assumed: > one 20 Hz servo period + the tendon closing time"),
        "wait_max_s": Param(5.0, 0.01, 30.0, "longest wait for the fingers to stop after a "
                            "STEP; assumed: a full close (45 mm of tendon, travel_max) at "
                            "close_rate_m_s (10 mm/s) takes 4.5 s"),
        "angle_eps_rad": Param(0.005, 0.0, 0.5, "'stopped increasing' tolerance; assumed "
                               "(~20 encoder counts at 14 bit)"),
        "tighten_m": tighten_param("final tightening (as §5.4.3: 4 mm)"),
        "max_steps": Param(40, 1, 500, "give up after this many lift steps; assumed (80 mm "
                           "of lift at 2 mm: more than a finger length)"),
    }

    PRESHAPE_TRAVEL: ClassVar[dict[str, str]] = {
        "f0": "preshape_travel_m", "f1": "preshape_travel_m", "f2": "preshape_travel_m"}

    def first_state(self) -> str:
        # the power preshape, 0 rad (not left unchanged) on a hand that names none
        self.begin_overhead(self.target,
                            float(self.hand.params.get("preshapes", {}).get("power", 0.0)))
        self.tr.s = dict.fromkeys(self.hand.fingers, self.p["preshape_travel_m"])
        return "move_over"

    def on_surface(self, batch, t: float) -> None:
        self.extra["surface_z_m"] = float(batch.arm_pose[2])
        self.pose = np.asarray(batch.arm_pose, dtype=float)
        # the base angles are judged from the surface contact on: fingers that scrape onto
        # the object's edges before the first lift step has risen have closed since then
        self.angles = proximal_angles(batch) or None
        self.z_read, self.steps = float(batch.arm_pose[2]), 0
        self.seen_closing = False
        self.goto("lift_step", t)

    def _maintain_contact(self, contacts) -> None:
        """Alg. 2 step 5: each finger tightens while it senses no contact."""
        for f in self.hand.fingers:
            if not finger_in_contact(self.hand, contacts, f, sources=self.src):
                self.tr.add(f, self.p["close_rate_m_s"] * CONTROL_DT)

    def _fingers_stopped(self, angles: dict[str, float], t: float) -> bool:
        """Alg. 2 step 8: no base angle gained more than angle_eps_rad over the last wait_s
        (a finger still closing towards the object or its stop holds the lift)."""
        self._history.append((t, angles))
        before = [a for ts, a in self._history if ts <= t - self.p["wait_s"] + 1e-9]
        if not before:
            return False
        self._history = self._history[len(before) - 1:]
        ref = before[-1]
        return all(angles[k] - ref.get(k, -np.inf) <= self.p["angle_eps_rad"] for k in angles)

    def goto(self, state: str, t: float) -> None:
        self._history: list[tuple[float, dict[str, float]]] = []
        super().goto(state, t)

    def _on_lift_step(self, batch, contacts, t):
        self._maintain_contact(contacts)
        angles = proximal_angles(batch)
        stopped = self._fingers_stopped(angles, t)
        if self.elapsed(t) >= self.p["wait_s"] and (
                stopped or self.elapsed(t) >= self.p["wait_max_s"]):
            z = float(batch.arm_pose[2])
            rose = z - self.z_read >= RISE_FRACTION * self.p["step_m"]
            if self.angles is not None and angles and rose:
                gain = [angles[k] - self.angles.get(k, -np.inf) for k in angles]
                if max(gain) > self.p["angle_eps_rad"]:
                    self.seen_closing = True
                elif self.seen_closing:
                    empty = self._closed_on_nothing(contacts, angles)
                    if empty:
                        self.finish("missed", f"{', '.join(empty)} closed to the stop without "
                                    "touching anything", t)
                    elif self._all_touching(contacts):
                        self._caught(t)
                    return self.hold_pose(self.pose), self.tr.cmd()
            if self.steps >= self.p["max_steps"]:
                self.finish("missed", "finger base angles never stopped increasing", t)
            else:
                if self.angles is None or rose:
                    self.angles, self.z_read = angles, z
                self.steps += 1
                self.pose = pose_plus(self.pose, np.array([0, 0, self.p["step_m"]]))
                self.goto("lift_step", t)
        return self.hold_pose(self.pose), self.tr.cmd()

    def _all_touching(self, contacts) -> bool:
        return all(finger_in_contact(self.hand, contacts, f, sources=self.src)
                   for f in self.hand.fingers)

    def _closed_on_nothing(self, contacts, angles: dict[str, float]) -> list[str]:
        """Fingers whose base angle stopped at the closing stop with no contact: their angles
        stopped increasing because the joint ran out of range, not because of the object."""
        stop = float(self.hand.params.get("proximal_max", np.inf)) - self.p["angle_eps_rad"]
        enc = self.hand.params.get("finger_encoder", {})
        return [f for f in self.hand.fingers
                if angles.get(enc.get(f, f"{f}_proximal"), 0.0) >= stop
                and not finger_in_contact(self.hand, contacts, f, sources=self.src)]

    def _caught(self, t: float) -> None:
        """Alg. 2 step 11: the tips caught the object; tighten every finger."""
        self.extra["lift_steps"] = self.steps
        self.extra["travel_at_catch_m"] = dict(self.tr.s)
        for f in self.hand.fingers:
            self.tr.add(f, self.p["tighten_m"])
        self.goto("tighten", t)

    def _on_tighten(self, batch, contacts, t):
        self.lift_after(self.p["settle_s"], batch, t)
        return self.hold_pose(self.pose), self.tr.cmd()
