"""§5.4.3 contact-relative close told finger-on-finger and knuckle-on-top contacts from
contact with the object by proprioception (ihy_common.CloseGeometry): scripted contact
streams on the i-HY hand description, no simulation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from grasp_nodes.core.contact_fusion import HandContactState, LinkContactState
from grasp_nodes.core.hand_description import hand_info
from grasp_nodes.core.skills import SkillRequest, make_skill
from grasp_nodes.core.skills.ihy_common import (
    CloseGeometry,
    ContactRelativeClose,
    LiftSlide,
    Travel,
    contact_along_finger,
    free_fingertip,
    preshape_meeting_travel,
    taxel_pitch,
)
from grasp_nodes.core.skills.runner import run_skill
from skills.test_skill_units import FakePort  # the scripted port of the skill unit tests

pytestmark = pytest.mark.unit

IHY = hand_info("ihy")
SPHERICAL = IHY.params["preshapes"]["spherical"]
GEO = CloseGeometry.of(IHY, SPHERICAL)
RATE, BEYOND, TIGHTEN, DT = 0.01, 0.01, 0.004, 0.01


def _taxels(link: str) -> tuple[float, ...]:
    return IHY.link(link).taxel_positions_m


def _state(where: dict[str, float]) -> HandContactState:
    """Contact on the links of `where` (taxel centroid position along the link)."""
    links = {lk.name: LinkContactState(lk.name, lk.name in where,
                                       frozenset({"tactile"} if lk.name in where else ()),
                                       location_along_link=where.get(lk.name, math.nan))
             for lk in IHY.links}
    return HandContactState(0, 0.0, links)


def _close(contacts_of, geometry=GEO) -> tuple[ContactRelativeClose, Travel]:
    """Run a close whose contact stream is `contacts_of(travel dict)`."""
    tr = Travel(IHY, 0.045)
    crc = ContactRelativeClose(tr, IHY.fingers, RATE, BEYOND, TIGHTEN, DT, geometry=geometry)
    for _ in range(5000):
        if crc.step(IHY, _state(contacts_of(dict(tr.s)))):
            break
    return crc, tr


def test_meeting_travel_is_where_the_free_fingertips_of_f0_and_f1_meet():
    """The spherical preshape's f0 / f1 close towards each other; power keeps them parallel
    (they never meet). The meeting travel is the free close's (free_fingertip), just short of
    the inner edges' z = 0 (the model's 2 mm error), and inside the travel range."""
    s = preshape_meeting_travel(IHY, SPHERICAL)
    assert 0.0 < s < IHY.params["travel_max"]
    a, z_f, w = SPHERICAL, IHY.params["finger_z_m"], IHY.params["finger_width_m"]

    def z_min(t):
        return z_f + (free_fingertip(IHY, t)[0] - IHY.params["finger_base_x_m"]) * \
            math.sin(a) - w / 2 * math.cos(a)

    assert z_min(s) <= 0.002 < z_min(s - 1e-4)
    assert math.isinf(preshape_meeting_travel(IHY, IHY.params["preshapes"]["power"]))
    assert CloseGeometry.of(IHY, 0.0).meeting_pair is None
    assert GEO.meeting_pair == ("f0", "f1")


def test_f0_f1_reading_each_other_at_the_meeting_travel_keep_closing():
    """Session 6, object 4: f0 and f1 pressed on each other at 8.1 mm and their taxels read
    it as contact; the old rule stopped both there (and tightened 4 mm on nothing). With no
    other finger on the object yet they keep closing as fingers that have not touched, until
    the thumb stops on the object (here at 12 mm, its own travel lagging the pair's by 3 mm);
    then the met pair is one finger opposing it and stops."""
    s_meet, tip = GEO.meeting_travel_m, _taxels("f0_distal")[-1]

    def contacts(s):
        where = {}
        if s["f0"] >= s_meet and s["f1"] >= s_meet:  # pressing on each other
            where.update({"f0_distal": tip, "f1_distal": tip})
        if s["f2"] >= 0.012:
            where["f2_distal"] = _taxels("f2_distal")[1]
        return where

    def lagging_thumb(s):  # the thumb starts 3 mm behind (knuckle rest, say)
        return contacts({**s, "f2": s["f2"] - 0.003})

    crc, tr = _close(lagging_thumb)
    assert crc.stopped == {"f2": "contact", "f0": "contact", "f1": "contact"}
    assert crc.met["f0"] == pytest.approx(s_meet, abs=2 * RATE * DT)
    assert set(crc.met) == {"f0", "f1"}
    # the pair went on to the thumb's stop (its command 15 mm), not stopped at 7.6 mm
    assert tr.s["f0"] == pytest.approx(0.015 + TIGHTEN, abs=3 * RATE * DT)
    # the old rule (no geometry): both stop at the meeting travel
    old, old_tr = _close(lagging_thumb, geometry=None)
    assert old.stopped["f0"] == old.stopped["f1"] == "contact"
    assert old_tr.s["f0"] == pytest.approx(s_meet + TIGHTEN, abs=2 * RATE * DT)


def test_the_met_pair_stops_at_the_meeting_when_the_thumb_already_holds_the_object():
    """Object 0 nominal (a 23 mm sphere): the thumb touched it at 7.7 mm, the pair met just
    after. The pair pinches it against the thumb from the meeting point (going on 10 mm swept
    it out); both fingers are recorded as met."""
    s_meet, tip = GEO.meeting_travel_m, _taxels("f0_distal")[-1]

    def contacts(s):
        where = {}
        if s["f2"] >= 0.005:
            where["f2_distal"] = _taxels("f2_distal")[-1]
        if s["f0"] >= s_meet and s["f1"] >= s_meet:
            where.update({"f0_distal": tip, "f1_distal": tip})
        return where

    crc, tr = _close(contacts)
    assert crc.stopped == {"f2": "contact", "f0": "contact", "f1": "contact"}
    assert set(crc.met) == {"f0", "f1"}
    assert tr.s["f1"] == pytest.approx(s_meet + TIGHTEN, abs=2 * RATE * DT)


def test_a_contact_past_the_meeting_travel_stops_a_finger_whose_partner_stopped_earlier():
    """Sessions 6 objects 1 and 26: f0 stopped on the object at 6 mm, f1 went on and touched
    it at 10.5 mm. f0 is not at the meeting point, so f1's contact is the object's."""
    def contacts(s):
        where = {}
        if s["f0"] >= 0.006:
            where["f0_distal"] = _taxels("f0_distal")[1]
        if s["f1"] >= 0.0105:
            where["f1_distal"] = _taxels("f1_distal")[-1]
        if s["f2"] >= 0.003:
            where["f2_distal"] = _taxels("f2_distal")[1]
        return where

    crc, tr = _close(contacts)
    assert crc.stopped == {"f2": "contact", "f0": "contact", "f1": "contact"}
    assert not crc.met
    assert tr.s["f1"] == pytest.approx(0.0105 + TIGHTEN, abs=2 * RATE * DT)


def test_a_knuckle_resting_on_the_top_keeps_closing_until_the_distal_link_touches():
    """Session 6, objects 4 and 12: the thumb's knuckle (the proximal strip's distal-most
    taxel) rests on the object's top when the close starts; it used to stop the thumb at
    0 mm. It keeps closing until its distal link curls onto the object's side (4 mm here)."""
    knuckle = _taxels("f2_proximal")[-1]

    def contacts(s):
        where = {"f2_proximal": knuckle}
        if s["f2"] >= 0.004:
            where["f2_distal"] = _taxels("f2_distal")[0]
        if s["f0"] >= 0.005:
            where["f0_distal"] = _taxels("f0_distal")[1]
        if s["f1"] >= 0.005:
            where["f1_distal"] = _taxels("f1_distal")[1]
        return where

    crc, tr = _close(contacts)
    assert crc.stopped["f2"] == "contact"
    assert tr.s["f2"] == pytest.approx(0.004 + TIGHTEN, abs=2 * RATE * DT)
    _, old_tr = _close(contacts, geometry=None)
    assert old_tr.s["f2"] == pytest.approx(TIGHTEN, abs=2 * RATE * DT)  # the old stop at 0


def test_a_palmar_proximal_contact_at_the_start_still_stops_the_finger():
    """Object 26: the thumb's palmar face (taxel 3 of 5) against the ring's rim stops it."""
    mid = _taxels("f2_proximal")[2]

    def contacts(s):
        return {"f2_proximal": mid, **({"f0_distal": 0.02, "f1_distal": 0.02}
                                       if s["f0"] >= 0.005 else {})}

    crc, tr = _close(contacts)
    assert crc.stopped["f2"] == "contact"
    assert tr.s["f2"] == pytest.approx(TIGHTEN, abs=2 * RATE * DT)


def test_a_knuckle_contact_once_the_link_points_inward_stops_the_finger():
    """Past the free close's outward travel the knuckle is no longer the link's lowest
    corner: a first contact there is the palmar face, and stops the finger. (f0 touches the
    object too: with the thumb alone on it the close would go on to pull it to the centre.)"""
    knuckle = _taxels("f2_proximal")[-1]
    at = GEO.outward_travel_m + 0.001

    def contacts(s):
        where = {"f0_distal": _taxels("f0_distal")[1]} if s["f0"] >= 0.005 else {}
        return {"f2_proximal": knuckle, **where} if s["f2"] >= at else where

    crc, tr = _close(contacts)
    assert crc.stopped["f2"] == "contact"
    assert tr.s["f2"] == pytest.approx(at + TIGHTEN, abs=2 * RATE * DT)


class _TravelPort(FakePort):
    """Arm already at the target; the contact stream is a function of the last travel
    command (the fingers follow it at once)."""

    def __init__(self) -> None:
        super().__init__(IHY)
        self.pose = np.array([0.0, 0.0, 0.2, 0.0])
        self.travel = dict.fromkeys(IHY.fingers, 0.0)

    def send(self, cmd) -> None:
        if cmd.arm.mode == "position":
            self.pose[:3] = cmd.arm.target[:3]
        for f in IHY.fingers:
            self.travel[f] = float(cmd.hand.setpoints.get(f"{f}_tendon", self.travel[f]))


class _TravelDetector:
    def __init__(self, port: _TravelPort, contacts_of) -> None:
        self.port, self.contacts_of = port, contacts_of

    def update(self, batch) -> HandContactState:
        st = _state(self.contacts_of(self.port.travel))
        st.t = batch.t
        return st


def test_the_skill_does_not_claim_a_lift_when_only_the_met_fingers_read_contact():
    """Session 6 object 4 ended `success` from the skill (the judge found the box on the
    table): f0 / f1 pressed on each other, nothing else touched. Now the skill says so."""
    tip = _taxels("f0_distal")[-1]

    def contacts(s):
        both = s["f0"] >= GEO.meeting_travel_m and s["f1"] >= GEO.meeting_travel_m
        return {"f0_distal": tip, "f1_distal": tip} if both else {}

    port = _TravelPort()
    res = run_skill(make_skill("contact_relative_close"), port, _TravelDetector(port, contacts),
                    SkillRequest(target=(0.0, 0.0, 0.2, 0.0)))
    assert res.outcome == "missed" and not res.success, res.reason
    assert "met each other" in res.reason
    assert set(res.extra["met_each_other_at_m"]) == {"f0", "f1"}


def test_the_skill_lifts_when_the_thumb_holds_the_object_too():
    tip = _taxels("f0_distal")[-1]

    def contacts(s):
        where = {}
        if s["f0"] >= GEO.meeting_travel_m and s["f1"] >= GEO.meeting_travel_m:
            where.update({"f0_distal": tip, "f1_distal": tip})
        if s["f2"] >= 0.01:
            where["f2_distal"] = _taxels("f2_distal")[1]
        return where

    port = _TravelPort()
    res = run_skill(make_skill("contact_relative_close"), port, _TravelDetector(port, contacts),
                    SkillRequest(target=(0.0, 0.0, 0.2, 0.0)))
    assert res.outcome == "success", res.reason


# ---- the pull towards the centre (§5.4.3's missing capability) ---------------------------


def test_centre_travel_is_where_the_free_fingertip_reaches_the_palm_centre():
    s = GEO.centre_travel_m
    assert free_fingertip(IHY, s)[0] <= 0.0 < free_fingertip(IHY, s - 1e-4)[0]
    assert GEO.sides == (("f0", "f1"), ("f2",))


def test_the_thumb_on_the_object_pulls_it_to_the_met_pair_which_waits():
    """Session 7, object 12 at its offset: the thumb stopped on the object at 1.5 mm, f0 and
    f1 met each other at the meeting travel short of it (stopped there, as one finger
    opposing the thumb) and nothing was held. Now the thumb keeps closing while the pair
    holds, until the object pushed onto f0 parts it from f1 (sim: f1's contact ended, f0
    read on) at 7 mm; then all tighten. The old rule tightened where they stopped."""
    s_meet, tip = GEO.meeting_travel_m, _taxels("f0_distal")[-1]

    def contacts(s):
        where = {}
        if s["f2"] >= 0.0015:
            where["f2_distal"] = _taxels("f2_distal")[0]
        if s["f0"] >= s_meet and s["f1"] >= s_meet:
            where["f0_distal"] = tip
            if s["f2"] < 0.007:  # the object arrives at f0's tip and parts it from f1
                where["f1_distal"] = tip
        return where

    crc, tr = _close(contacts)
    assert crc.pulled is not None and crc.pulled["ended"] == "contact"
    assert crc.pulled["fingers"] == ["f2"] and crc.pulled["waiting"] == ["f0", "f1"]
    assert crc.pulled["new_contacts"] == {"f0": ["f1 released"]}
    assert crc.pulled["from_m"]["f2"] == pytest.approx(0.0015, abs=2 * RATE * DT)
    assert tr.s["f2"] == pytest.approx(0.007 + TIGHTEN, abs=2 * RATE * DT)
    assert tr.s["f0"] == pytest.approx(s_meet + TIGHTEN, abs=2 * RATE * DT)  # it held
    old, old_tr = _close(contacts, geometry=None)
    assert old.pulled is None
    assert old_tr.s["f2"] == pytest.approx(0.0015 + TIGHTEN, abs=2 * RATE * DT)


def _pair_on_object_thumb_at_4_3_mm(s):
    """Object 3 (session 7): the pair's palmar faces on it until 3 mm of their travel, the
    thumb's proximal taxel 4 reads it once the pair has closed 4.3 mm."""
    face = _taxels("f0_proximal")[3]
    where = {}
    if s["f0"] < 0.003:
        where.update({"f0_proximal": face, "f1_proximal": face})
    if s["f0"] >= 0.0043:
        where["f2_proximal"] = _taxels("f2_proximal")[3]
    return where


def test_the_pair_on_the_object_pulls_it_to_the_thumb_at_its_limit():
    """Session 7, object 3 at its offset: f0 and f1's palmar faces on it at 0 mm, the thumb
    went to the limit 10 mm past them without touching; lifted by two fingers and thrown
    out in the shake. Now the pair keeps closing until the thumb reads a contact (sim: its
    proximal taxel 4 at 4.3 mm of the pair's travel)."""
    contacts = _pair_on_object_thumb_at_4_3_mm
    crc, tr = _close(contacts)
    assert crc.stopped == {"f0": "contact", "f1": "contact", "f2": "limit"}
    assert crc.pulled["fingers"] == ["f0", "f1"] and crc.pulled["ended"] == "contact"
    assert crc.pulled["new_contacts"] == {"f2": ["f2_proximal#3"]}
    assert tr.s["f0"] == pytest.approx(0.0043 + TIGHTEN, abs=2 * RATE * DT)
    assert tr.s["f2"] == pytest.approx(BEYOND + TIGHTEN, abs=2 * RATE * DT)  # held
    _, old_tr = _close(contacts, geometry=None)
    assert old_tr.s["f0"] == pytest.approx(TIGHTEN, abs=2 * RATE * DT)


def test_the_pull_ends_at_the_centre_travel_when_the_other_side_reads_nothing():
    face = _taxels("f0_proximal")[3]

    def contacts(s):
        return {"f0_proximal": face, "f1_proximal": face}

    crc, tr = _close(contacts)
    assert crc.pulled["ended"] == "bound"
    assert crc.pulled["bound_m"] == GEO.centre_travel_m
    assert tr.s["f0"] == pytest.approx(GEO.centre_travel_m + TIGHTEN, abs=1e-9)


def test_no_pull_when_both_sides_stopped_on_the_object():
    def contacts(s):
        where = {}
        if s["f2"] >= 0.004:
            where["f2_distal"] = _taxels("f2_distal")[1]
        if s["f0"] >= 0.005:
            where["f0_distal"] = _taxels("f0_distal")[1]
        return where

    crc, tr = _close(contacts)
    assert crc.stopped["f2"] == crc.stopped["f0"] == "contact"
    assert crc.pulled is None
    assert tr.s["f2"] == pytest.approx(0.004 + TIGHTEN, abs=2 * RATE * DT)


def test_the_skill_records_the_pull():
    contacts = _pair_on_object_thumb_at_4_3_mm
    port = _TravelPort()
    res = run_skill(make_skill("contact_relative_close"), port, _TravelDetector(port, contacts),
                    SkillRequest(target=(0.0, 0.0, 0.2, 0.0)))
    assert res.outcome == "success", res.reason
    assert res.extra["pulled"]["ended"] == "contact"
    assert res.extra["pulled"]["fingers"] == ["f0", "f1"]


# ---- the lift: fingers sliding over an object that stays behind (ihy_common.LiftSlide) ----

PROX_LEN = IHY.link("f0_proximal").length_m


def _on_finger(finger: str, along_m: float) -> dict[str, float]:
    """Contact `along_m` from the finger's base (past the proximal link: on the distal)."""
    if along_m < PROX_LEN:
        return {f"{finger}_proximal": along_m}
    return {f"{finger}_distal": along_m - PROX_LEN}


class _PalmDetector:
    """Contacts as a function of the measured palm height (batch.arm_pose[2])."""

    def __init__(self, contacts_of) -> None:
        self.contacts_of = contacts_of

    def update(self, batch) -> HandContactState:
        st = _state(self.contacts_of(float(batch.arm_pose[2])))
        st.t = batch.t
        return st


START_ALONG_M = 0.03  # every finger's palmar face on the object (proximal taxel 3 of 5)
TARGET_Z = 0.2


def _grip(slides: dict[str, float]):
    """Each finger touches at START_ALONG_M from its base; during the lift its contact moves
    towards the tip by slides[finger] x the palm's rise (0: the object moves with it)."""
    def contacts(z):
        rise = max(0.0, z - TARGET_Z)
        where = {}
        for f in IHY.fingers:
            where.update(_on_finger(f, START_ALONG_M + slides.get(f, 0.0) * rise))
        return where
    return contacts


@pytest.mark.parametrize(("slides", "outcome"), [
    ({"f0": 1.0, "f1": 1.0, "f2": 1.0}, "slipped"),  # the object stayed on the table
    ({"f0": 0.6, "f1": 0.6, "f2": 0.6}, "slipped"),  # it rose less than half the lift
    ({}, "success"),  # held: the contacts stay put on the fingers
    ({"f0": 1.0, "f1": 1.0}, "success"),  # the thumb's contact stayed: it carried the object
])
def test_the_skill_does_not_claim_a_lift_its_fingers_slid_off(slides, outcome):
    """Session 8, ch5-forces x -10 / 0 mm: the fingers stopped on the cylinder's top rim and
    slid up over it in the lift while the taxels still read contact; the skill claimed the
    lift. Now every finger's contact moving along it by >= half the palm's rise ends the lift
    `slipped`; one finger whose contact stayed put means the object came along."""
    port = _TravelPort()
    port.pose[2] = TARGET_Z
    res = run_skill(make_skill("contact_relative_close"), port, _PalmDetector(_grip(slides)),
                    SkillRequest(target=(0.0, 0.0, TARGET_Z, 0.0)))
    assert res.outcome == outcome, res.reason
    lift = res.extra["lift_slide"]
    assert lift["palm_rise_m"] == pytest.approx(0.08, abs=1e-6)
    for f in IHY.fingers:
        assert lift["slide_m"][f] == pytest.approx(slides.get(f, 0.0) * 0.08, abs=1e-6)
    if outcome == "slipped":
        assert "slid over the object" in res.reason


def test_lift_slide_has_no_verdict_below_two_taxel_pitches_of_rise():
    """Half the rise must exceed the taxel location's resolution (taxel_pitch, 13 mm)."""
    pitch = taxel_pitch(IHY, IHY.fingers)
    assert pitch == pytest.approx(0.013)
    for rise, fired in ((2 * pitch - 1e-4, False), (2 * pitch + 1e-4, True)):
        ls = LiftSlide(IHY, IHY.fingers, frozenset({"tactile"}))
        for z in (0.0, rise):
            ls.observe(SimpleNamespace(arm_pose=np.array([0.0, 0.0, z, 0.0])),
                       _state({f"{f}_proximal": START_ALONG_M + z for f in IHY.fingers}))
        assert bool(ls.verdict()) is fired, (rise, ls.record())


def test_contact_along_finger_counts_the_proximal_link_before_a_distal_contact():
    both = _state({"f0_proximal": 0.02, "f0_distal": 0.01})
    assert contact_along_finger(IHY, both, "f0") == pytest.approx(PROX_LEN + 0.01)
    assert contact_along_finger(IHY, _state({"f0_proximal": 0.02}), "f0") == \
        pytest.approx(0.02)
    assert math.isnan(contact_along_finger(IHY, _state({}), "f0"))


# ---- a finger that sprang closed let go of the object (session 10) ----------------------


class _EncoderPort(_TravelPort):
    """_TravelPort whose proximal encoders read `angle_of(finger, travel, t)` (rad)."""

    def __init__(self, angle_of) -> None:
        super().__init__()
        self.angle_of = angle_of

    def read(self):
        from grasp_nodes.core.hand_port import JointSample

        batch = super().read()
        names = tuple(IHY.params["finger_encoder"][f] for f in IHY.fingers)
        batch.encoders = [JointSample(names, batch.t, np.array(
            [self.angle_of(f, self.travel[f], batch.t) for f in IHY.fingers]))]
        return batch


def _held_then(release_at: float | None):
    """Every finger touches an object 3 mm into the close and is held 15 deg open of its free
    angle; from `release_at` (s) on, the object is gone: each finger sits at its free angle,
    while f1 goes on reading contact (it now presses on f2)."""
    from grasp_nodes.core.skills.ihy_common import free_finger_angles

    def gone(t: float) -> bool:
        return release_at is not None and t >= release_at

    def angle_of(f: str, s: float, t: float) -> float:
        free = free_finger_angles(IHY, s)[0]
        return free if gone(t) else max(0.0, free - math.radians(15.0))

    port = _EncoderPort(angle_of)

    def contacts(s):
        where = {f"{f}_distal": _taxels(f"{f}_distal")[1] for f in IHY.fingers
                 if s[f] >= 0.003}
        if gone(port.now()):
            where = {"f1_distal": _taxels("f1_distal")[1]}
        return where

    return port, _TravelDetector(port, contacts)


def test_a_finger_reading_contact_after_it_sprang_closed_does_not_keep_the_claim():
    port, det = _held_then(release_at=None)
    res = run_skill(make_skill("contact_relative_close"), port, det,
                    SkillRequest(target=(0.0, 0.0, 0.2, 0.0)))
    assert res.outcome == "success", res.reason
    assert "sprang_closed_at_s" not in res.extra
    settle = next(t for t, s in res.state_trace if s == "settle")  # the fake lift is instant
    port, det = _held_then(release_at=settle + 0.2)
    res = run_skill(make_skill("contact_relative_close"), port, det,
                    SkillRequest(target=(0.0, 0.0, 0.2, 0.0)))
    assert res.outcome == "missed" and not res.success, res.reason
    assert "f1 sprang closed" in res.reason
    assert set(res.extra["sprang_closed_at_s"]) == {"f1"}
    assert set(res.extra["contact_broke_at_s"]) == {"f0", "f2"}
