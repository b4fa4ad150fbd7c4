"""Reactive alignment grasp on the SDM hand, thesis §2.3 (Figs. 2.3, 2.4).

States (Fig. 2.4): approach along the palm normal until contact -> (proximal contact: back up
5 cm; distal contact: press in `search_depth_m`) -> guarded move sideways until the far side's
fingers touch (first bound) -> guarded move the other way until the near side's fingers touch
(second bound) -> centre on the bisector -> approach until proximal contact -> close -> lift.
A §2.3 truth-table "ambiguous" verdict ends the skill with outcome "ambiguous_contact" (§2.3:
processed as an unsuccessful grasp).

Contacts are piezo onsets (the pads only see transients, §2.2). The first lateral move goes
towards the side that was touched first, so the object moves relatively towards the open side
of the hand. The final approach stops on a proximal onset, or after `final_approach_m` beyond
the depth of the first contact (plus the touched finger's distal length when that contact was
on a distal link): the SDM palm carries no pad (§2.2: pads on the finger links),
so an object narrower than the gap between the proximal links reaches the palm unsensed.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from grasp_nodes.core.hand_port import ArmCmd, HandCmd
from grasp_nodes.core.skills.base import Param, Skill, palm_axes, pose_plus, register
from grasp_nodes.core.skills.guarded import GuardedMove, onset_on
from grasp_nodes.core.skills.sdm_common import (
    SDM_CLOSE_PARAMS,
    CloseAndLift,
    zero_pose_from_estimate,
)


@register
class ReactiveAlignGrasp(Skill):
    name = "reactive_align_grasp"
    hands = ("sdm",)
    template_object = "pvc_tube"
    summary = "§2.3 contact-reactive centring (Figs. 2.3-2.4), then close and lift"
    PARAMS: ClassVar[dict[str, Param]] = {
        **SDM_CLOSE_PARAMS,
        "backup_m": Param(0.05, 0.0, 0.2, "back-up after a proximal first contact (§2.3: 5 cm)"),
        "search_m": Param(0.15, 0.01, 0.5, "max sideways travel of one bound search; assumed"),
        "overshoot_m": Param(0.15, 0.0, 0.4, "approach this far past the target before giving "
                             "up; assumed"),
        "final_approach_m": Param(0.03, 0.0, 0.2, "final approach beyond the first-contact "
                                  "depth when no proximal onset comes; assumed"),
        "search_depth_m": Param(0.02, 0.0, 0.05, "after a distal first contact, press this far "
                                "deeper before the sideways searches so the other side's fingers "
                                "straddle the object's near face; assumed (the thesis' arm "
                                "overshot contact by inertia, §2.6)"),
        "search_speed_m_s": Param(0.03, 0.001, 0.25, "sideways guarded move speed; assumed "
                                  "(§2.6: slow near contact)"),
        "settle_s": Param(0.1, 0.0, 2.0, "ignore onsets this long after a move starts "
                          "(removal/ringing of the last contact); assumed"),
    }

    def abort_on_ambiguous(self, contacts, t: float) -> bool:
        """Only while sensing the object's position: closing touches every pad by design. A
        burst on one segment of the stacked fingers of one side (a tall object, Fig. 2.5) is
        already one sharp side contact in the §2.3 truth table (contact_truth_table.py).
        While pressing in after a distal first contact (this skill's step, not the thesis'),
        pads of the touched side's fingers firing over both segments are what the press does:
        it slides that side's links along the object's near face onto their proximal pads."""
        verdict = contacts.verdict
        if verdict is None or verdict.kind != "ambiguous" or self.state == "close_and_lift":
            return False
        return not (self.state == "press_in" and self._on_first_side(verdict.pads))

    def _on_first_side(self, pads) -> bool:
        sides = {self._side(lk.name) if lk.finger else None
                 for lk in self.hand.links if lk.piezo_pad in pads}
        return sides == {self.first_side}

    def target_from_estimate(self, estimate, hand) -> np.ndarray:
        return zero_pose_from_estimate(estimate, hand)

    # ------------------------------------------------------------------ geometry helpers
    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        return palm_axes(self.hand, float(self.target[3]))

    def _side(self, link: str) -> float:
        """-1 for fingers on the palm's -x side (f0, f1), +1 for +x (f2, f3)."""
        finger = self.hand.link(link).finger
        sides = self.hand.params.get("finger_sides")
        if sides:
            return float(sides[finger])
        return -1.0 if finger in self.hand.fingers[: len(self.hand.fingers) // 2] else 1.0

    def _links(self, side: float | None = None, index: int | None = None) -> list[str]:
        return [lk.name for lk in self.hand.links if lk.finger
                and (side is None or self._side(lk.name) == side)
                and (index is None or lk.index == index)]

    def _move(self, goal: np.ndarray, speed: float, links) -> GuardedMove:
        settle = self.p["settle_s"]
        base = onset_on(links)
        t_begin = {"t": None}

        def cond(contacts):
            if t_begin["t"] is None:
                t_begin["t"] = contacts.t
            return base(contacts) if contacts.t - t_begin["t"] >= settle else []

        return GuardedMove(goal, speed, cond)

    # ------------------------------------------------------------------ states
    def first_state(self) -> str:
        normal, _ = self._axes()
        self._pose = np.array(self.target)
        goal = pose_plus(self.target, normal * self.p["overshoot_m"])
        self.move = GuardedMove(self.target, self.p["approach_speed_m_s"], onset_on(None))
        self._overshoot_goal = goal
        return "approach"

    def _on_approach(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.status == "arrived" and \
                not np.array_equal(self.move.goal, self._overshoot_goal):
            self.move = GuardedMove(self._overshoot_goal, self.p["search_speed_m_s"],
                                    onset_on(None))
            return arm, HandCmd("hold")
        if self.move.status == "arrived":
            self.finish("missed", "approach found no contact", t)
        elif self.move.status == "stalled":  # blocked by an unsensed (palm) contact: inner
            self.move.contact_links = ("palm",)
            self._first_contact(batch, t)
        elif self.move.status == "contact":
            self._first_contact(batch, t)
        return arm, HandCmd("hold")

    def _first_contact(self, batch, t) -> None:
        links = self.move.contact_links
        self.extra["first_contact"] = list(links)
        self.first_pose = np.asarray(batch.arm_pose, dtype=float)
        self.first_side = self._side(links[0]) if self.hand.link(links[0]).finger else -1.0
        normal, _ = self._axes()
        proximal = any(self.hand.link(n).index in (0, -1) for n in links)
        if proximal:
            self.move = GuardedMove(pose_plus(self.first_pose, -normal * self.p["backup_m"]),
                                    self.p["search_speed_m_s"])
            self.goto("back_up", t)
        else:
            self.move = GuardedMove(pose_plus(self.first_pose, normal * self.p["search_depth_m"]),
                                    self.p["search_speed_m_s"])
            self.goto("press_in", t)

    def _on_press_in(self, batch, contacts, t):
        return self._on_back_up(batch, contacts, t)

    def _on_back_up(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.finished:
            self._start_bound(1, t)
        return arm, HandCmd("hold")

    def _start_bound(self, k: int, t: float) -> None:
        """Bound k=1: move towards the first-touched side; k=2: the other way."""
        _, across = self._axes()
        direction = self.first_side if k == 1 else -self.first_side
        here = self.pose_now
        goal = pose_plus(here, across * direction * self.p["search_m"])
        # moving towards `direction`, the object meets the fingers on the opposite side
        self.move = self._move(goal, self.p["search_speed_m_s"], self._links(-direction))
        self.goto(f"bound_{k}", t)

    def _on_bound_1(self, batch, contacts, t):
        return self._bound(1, batch, contacts, t)

    def _on_bound_2(self, batch, contacts, t):
        return self._bound(2, batch, contacts, t)

    def _bound(self, k: int, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.status == "contact":
            self.extra[f"bound_{k}"] = np.asarray(batch.arm_pose, dtype=float)[:3].tolist()
            if k == 1:
                self._start_bound(2, t)
            else:
                self._start_centre(t)
        elif self.move.finished:
            self.finish("missed", f"sideways search {k} found no object edge", t)
        return arm, HandCmd("hold")

    def _start_centre(self, t: float) -> None:
        b1, b2 = (np.array(self.extra[f"bound_{k}"]) for k in (1, 2))
        centre = self.pose_now.copy()
        centre[:3] = (b1 + b2) / 2  # the bisector of the two bounds (§2.3)
        self.move = GuardedMove(centre, self.p["search_speed_m_s"])
        self.goto("centre", t)

    def _on_centre(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.finished:
            normal, _ = self._axes()
            depth = float(np.dot(self.first_pose[:3] - self.pose_now[:3], normal))
            goal = pose_plus(self.pose_now, normal * (depth + self._final_reach()))
            self.move = self._move(goal, self.p["search_speed_m_s"], self._links(index=0))
            self.goto("final_approach", t)
        return arm, HandCmd("hold")

    def _final_reach(self) -> float:
        """How far past the first-contact depth the final approach may go: a first touch on
        a distal link put the object's near face at the fingertips, so its proximal contact
        can lie up to the touched finger's outer links deeper."""
        first = [self.hand.link(n) for n in self.extra["first_contact"]
                 if self.hand.link(n).finger]
        outer = max((sum(lk.length_m for lk in self.hand.links
                         if lk.finger == f.finger and lk.index >= 1)
                     for f in first if f.index >= 1), default=0.0)
        return outer + self.p["final_approach_m"]

    def _on_final_approach(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.finished:
            self.extra["final_stop"] = self.move.status
            self.grasp = CloseAndLift(self.p, np.asarray(batch.arm_pose))
            self.goto("close_and_lift", t)
        return arm, HandCmd("hold")

    def _on_close_and_lift(self, batch, contacts, t):
        arm, hand = self.grasp.step(batch, contacts, t)
        if self.grasp.finished:
            self.finish("success", "aligned, closed and lifted", t)
        return arm, hand

    # ------------------------------------------------------------------ state
    @property
    def pose_now(self) -> np.ndarray:
        return np.array(self._pose, dtype=float)

    def tick(self, batch, contacts, t) -> ArmCmd:
        if batch.arm_pose is not None:
            self._pose = np.asarray(batch.arm_pose, dtype=float)
        return super().tick(batch, contacts, t)
