"""Contact-relative close on the i-HY hand, thesis §5.4.3 (Figs. 5.8-5.9).

"each finger closes independently until contact is detected (or a tendon travel limit beyond
fingers in contact is exceeded). Then all fingers are tightened by 4mm additional tendon
travel." States: move_to_target -> close (per finger) -> settle -> lift. What counts as a
finger's stopping contact: ihy_common.ContactRelativeClose with the preshape's CloseGeometry
(a fingertip end already resting on the roll's rim when the close starts, a knuckle resting on
the object's top, and the two preshape fingers reading each other where their free fingertips
meet do not stop a finger). When every finger has stopped with the object's contacts on one
side of the grasp only, that side pulls the object towards the centre while the other waits
(ContactRelativeClose's pull, §5.4.3's "pulling it towards the center"); `extra["pulled"]`
records it. `geometry_rules` 0 switches those rules and the pull off: the controller as §5.4.3
writes it ("a single finger contacting the object would stop and wait for other fingers to
arrive, rather than pulling it towards the center"); ch5-tape runs both.

Outcome: the close cannot lift what it does not hold. If after the lift the only fingers that
read contact are the preshape pair that met each other (or none, once they met), the skill
ends `missed` with that reason instead of claiming the lift (session 6, object 4: it claimed
success with f0 and f1 pressing on each other and the box left on the table). And if every
finger's taxel contact slid towards its tip by at least half the palm's measured rise during
the lift (ihy_common.LiftSlide: a held object moves with the hand, so its contacts stay put;
fingers rising past an object that stays behind see their contact move by about the rise), the
skill ends `slipped` with that reason (session 8, ch5-forces x -10 / 0 mm: the fingers had
stopped on the 107 mm cylinder's top rim, tightened 4 mm and slid up over it while the taxels
still read contact; the skill claimed the lift in 6 of 27 trials and the cylinder never rose).

And if every finger that read contact when the tighten started has lost it at some tick of the
tighten or the lift, the object has left the grasp: the skill ends `missed` with which finger
broke contact when (`extra["contact_broke_at_s"]`), whatever the taxels read afterwards (session
9, ch5-tape x -60 / y -20 mm: the 4 mm tighten squeezed the roll out sideways at 3.5 s, f1 and
f2 then closed onto each other and read contact through the lift, and the skill claimed the
lift; 13 of 81 cells of ch5-tape's contact-relative condition claimed success with the roll
left on the table). A finger holding the object keeps its contact through the lift, so one
finger that never broke contact is enough to keep the claim, unless it sprang closed: the
tendons hold their travel through the settle and the lift, so only the object holds a compliant
finger open short of the proximal angle that travel reaches with nothing touching it
(ihy_common.free_finger_angles, from the hand description). A finger whose gap (that free angle
less its encoder's angle) falls below half its largest value since the tighten started has lost
what held it open, whatever its taxels read: it counts as having let go
(`extra["sprang_closed_at_s"]`). Session 10, ch5-tape x -20 / y -40 mm: the tighten squeezed the
roll out during the lift; f0 and f2 broke contact but f1 went on reading, now pressed on f2,
while the encoders showed every finger spring in (gaps 21.5 / 21.6 / 27.0 deg to -0.2 / 4.0 /
8.5 deg; f0 at 21.6 deg, the free model's 21.5 for its 4.2 mm).

Fingers that press on each other without ever holding the object (their gap never fell) are
told by where the hand's own readings place them: if after the lift the palm reads nothing and
every finger link that reads contact lies within the contact margin of another finger's
touching link (ihy_pads: the links placed by the preshape angle, the proximal encoders and the
flexure angle the spool travel and servo load imply; margin 5 mm from the model's error), the
contacts are the fingers on each other and the skill ends `missed`
(`extra["pressing_each_other_m"]`). Session 10, ch5-tape x -80 / y -80 mm: f1 and f2 closed
onto each other beside the roll, f0 free, and the taxels read contact through the lift; placed
0.0 mm apart. Only the held verdict uses this; the close's stops are unchanged.

Contact sources: the skill's own (`use_deflection`, ihy_common). §5.4.1 detects contact with
the TakkTile taxels (~40 mN), so the default stays taxels only; `use_deflection` = 1 adds the
§6.3 distal-deflection channel, which fills the flexure's blind spot.
"""

from __future__ import annotations

from typing import ClassVar

from grasp_nodes.core.skills.base import Param, register
from grasp_nodes.core.skills.ihy_common import (
    FREE_MODEL_ERROR_M,
    OVERHEAD_PARAMS,
    CloseGeometry,
    OverheadIhySkill,
    fingers_in_contact,
    free_finger_angles,
    palm_in_contact,
    preshape_param,
    proximal_angles,
    tighten_param,
    touching_links,
)
from grasp_nodes.core.skills.ihy_pads import (
    MeasuredFingers,
    has_geometry,
    links_explained,
    pressing_pairs,
)

# A finger whose held-open gap (module doc) fell below this fraction of its largest value since
# the tighten started sprang closed: the midpoint between held (the gap stays) and free (it
# goes to zero). Chosen from the physics of one trace (session 10, ch5-tape -20/-40 mm: gaps
# 21.5 / 21.6 / 27.0 deg at the lift's start, -0.2 / 4.0 / 8.5 deg once the roll was squeezed
# out; held rolls changed theirs by < 1.2 deg), before the preset was rerun.
SPRANG_FRACTION = 0.5


@register
class ContactRelativeCloseSkill(OverheadIhySkill):
    name = "contact_relative_close"
    template_object = "tape_roll"
    summary = "§5.4.3 fingers close until contact, then tighten 4 mm of tendon"
    LIFTED = "closed contact-relative and lifted"
    CHECK_LIFT_SLIDE = True  # module doc: the fingers slid over the object
    PARAMS: ClassVar[dict[str, Param]] = {
        **OVERHEAD_PARAMS,
        "preshape": preshape_param("spherical", "§5.4.3: 'spherical fingertip grasp'"),
        "tighten_m": tighten_param("tendon tightening after contact (§5.4.3: 4 mm)"),
        "beyond_m": Param(0.01, 0.0, 0.045, "travel limit beyond the fingers in contact; "
                          "assumed (§5.4.3 gives no number)"),
        "geometry_rules": Param(1.0, 0.0, 1.0, "1 = the proprioceptive stopping rules and the "
                                "pull towards the centre (CloseGeometry, added for the object "
                                "classes, sessions 6-8); 0 = the §5.4.3 controller as written: "
                                "any contact stops a finger, which then waits"),
    }

    def on_arrived(self, t: float) -> None:
        # the readings that place the links (ihy_pads), from the close on: the servo reports
        # at 20 Hz, so its last sample is kept between ticks
        self.measured = MeasuredFingers(self.hand) if has_geometry(self.hand) else None
        self.crc = self.contact_close(self.hand.fingers, self.p["beyond_m"],
                                      geometry=CloseGeometry.of(self.hand, self.tr.preshape)
                                      if self.p["geometry_rules"] else None)
        self.goto("close", t)

    def _observe(self, batch) -> None:
        if self.measured is not None:
            self.measured.observe(batch)

    def _on_close(self, batch, contacts, t):
        self._observe(batch)
        if self.crc.step(self.hand, contacts):
            self.kept = self._touching(contacts)  # the object's contacts as the tighten starts
            self.broke: dict[str, float] = {}
            self.sprang: dict[str, float] = {}
            self.held_open: dict[str, float] = {}  # largest gap per kept finger (rad)
            # the smallest gap judged: the free model's error as an angle over the finger
            self.min_gap = FREE_MODEL_ERROR_M / float(self.hand.params.get("finger_length_m",
                                                                           0.1))
            self.extra["stopped"] = dict(self.crc.stopped)
            if self.crc.met:
                self.extra["met_each_other_at_m"] = dict(self.crc.met)
            if self.crc.pulled is not None:
                self.extra["pulled"] = dict(self.crc.pulled)
            self.goto("settle", t)
        return self.hold_move(batch, contacts)

    def _touching(self, contacts) -> set[str]:
        return fingers_in_contact(self.hand, contacts, self.hand.fingers, self.src)

    def _track_kept(self, batch, contacts, t: float) -> None:
        """Drop from `kept` each finger whose contact broke, or that sprang closed, since the
        tighten started (module doc)."""
        for f in sorted(self.kept - self._touching(contacts)):
            self.broke[f] = round(t, 3)
            self.kept.discard(f)
            self.extra["contact_broke_at_s"] = dict(self.broke)  # only when one breaks
        for f, gap in sorted(self._gaps(batch).items()):
            top = self.held_open[f] = max(self.held_open.get(f, gap), gap)
            if top > self.min_gap and gap < SPRANG_FRACTION * top:
                self.sprang[f] = round(t, 3)
                self.kept.discard(f)
                self.extra["sprang_closed_at_s"] = dict(self.sprang)

    def _gaps(self, batch) -> dict[str, float]:
        """Per kept finger with an encoder: the proximal angle its held travel reaches with
        nothing touching it less the encoder's angle (rad); {} for a hand without the statics."""
        angles, names = proximal_angles(batch), self.hand.params.get("finger_encoder", {})
        out = {}
        for f in self.kept:
            q = angles.get(names.get(f, ""))
            if q is None:
                continue
            try:
                out[f] = free_finger_angles(self.hand, self.tr.s[f])[0] - q
            except KeyError:  # the hand description lacks the tendon statics
                return {}
        return out

    def holds_nothing(self, contacts) -> str:
        """Why the lifted hand holds nothing ("" if it may hold the object), module doc: only
        the preshape fingers that met each other read contact, or every finger's contact on
        the object broke after the tighten started."""
        touching = self._touching(contacts)
        met = self.crc.met
        if met and not touching - set(met):
            at = ", ".join(f"{f} {s * 1000:.1f} mm" for f, s in sorted(met.items()))
            return (f"after the lift only {sorted(touching) or 'no finger'} read contact; "
                    f"{' and '.join(sorted(met))} met each other (travel {at}): nothing held")
        if (self.broke or self.sprang) and not self.kept:
            at = ", ".join([f"{f} broke contact at {s:.2f} s"
                            for f, s in sorted(self.broke.items())]
                           + [f"{f} sprang closed at {s:.2f} s"
                              for f, s in sorted(self.sprang.items())])
            return (f"every finger holding the object when the tighten started let go ({at}): "
                    f"the object left the grasp; what {sorted(touching) or 'no finger'} read "
                    f"after the lift is not the object")
        return self._only_each_other(contacts)

    def _only_each_other(self, contacts) -> str:
        """Why every contact read after the lift is one finger pressing on another ("" if a
        touching link is not explained so, or the palm reads contact; module doc): the links
        placed by the measured angles (ihy_pads.pressing_pairs) lie within the contact margin
        of another finger's touching link."""
        if self.measured is None or palm_in_contact(contacts, self.src):
            return ""  # the palm touches nothing but the object
        links = {lk.name for f in self.hand.fingers
                 for lk, _ in touching_links(self.hand, contacts, f, self.src)}
        if not links:
            return ""
        pairs = pressing_pairs(self.hand, self.tr.preshape, self.measured.q_prox,
                               self.measured.q_dist(), links)
        if links - links_explained(pairs):
            return ""
        self.extra["pressing_each_other_m"] = {f"{a}|{b}": round(d, 4)
                                               for (a, b), d in sorted(pairs.items())}
        each = ", ".join(f"{a} on {b} {d * 1000:.1f} mm" for (a, b), d in sorted(pairs.items()))
        return (f"after the lift every contact read is one finger pressing on another (link "
                f"distance from the encoders and flexure statics: {each}): nothing held")

    def _on_settle(self, batch, contacts, t):
        self._observe(batch)
        self._track_kept(batch, contacts, t)
        self.lift_after(self.p["settle_s"], batch, t)
        return self.hold_move(batch, contacts)

    def _on_lift(self, batch, contacts, t):
        self._observe(batch)
        self._track_kept(batch, contacts, t)
        return super()._on_lift(batch, contacts, t)
