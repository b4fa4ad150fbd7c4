"""Pieces shared by the i-HY skills (thesis §5.4, §6.3): per-finger tendon travel control.

Target convention for i-HY skills: the believed pre-grasp palm pose [x, y, z, yaw]; the hand
is mounted palm-down (design.md "Frames": z = palm height above the table, fingers closing
along palm x). A finger "is in contact" when any of its links is, as fused by the contact
detector, counting only the sources the skill trusts: the taxels (§5.3, ~40 mN, §5.4.1)
always, the distal-deflection channel (§6.3) only with `use_deflection` = 1.

Deflection: the detector's i-HY model (grasp_nodes.core.deflection_contact.IhyFingerModel) now
puts the tendon zero at the open stop and removes tendon stretch, so a free close reads no
deflection over the whole travel (sim: max |δ| 0.011 rad at 10 mm/s, threshold 0.05); the
preshape motion reads 0.05-0.14 rad with nothing touching, but no skill acts on contacts then
(session 10, docs/generality/surface_pinch_defl_on_seed3_session10/comparison.md). Default 0
here (the §5.4 closes and the fingerwalk name tactile sensing); surface_grasp and pinch_grasp set
1 (Algs. 2-3: "tactile sensing and joint deflection").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.hand_port import ArmCmd, HandCmd, HandInfo
from grasp_nodes.core.skills.base import Param, Skill, pose_plus
from grasp_nodes.core.skills.guarded import GuardedMove

CONTROL_DT = 0.01  # s, design.md control tick

IHY_PARAMS = {
    "use_deflection": Param(0.0, 0.0, 1.0, "1 = count distal-deflection contacts (§6.3); 0 "
                            "where the skill's algorithm senses by taxels only (§5.4.1, Alg. 4); "
                            "Algs. 2-3 (surface_grasp, pinch_grasp) default to 1"),
    "approach_speed_m_s": Param(0.05, 0.001, 0.25, "arm speed to the pre-grasp pose; assumed"),
    "close_rate_m_s": Param(0.01, 0.0005, 0.1, "tendon travel rate while closing; assumed"),
    "max_travel_m": Param(0.045, 0.001, 0.045, "servo spool travel limit (RX-28 range)"),
    "lift_m": Param(0.08, 0.0, 0.3, "lift after the grasp; assumed"),
    "lift_speed_m_s": Param(0.05, 0.001, 0.25, "lift speed; assumed"),
    "settle_s": Param(0.5, 0.0, 5.0, "wait after tightening; assumed"),
}


PRESHAPE_NAMES = ("power", "spherical", "pinch")  # §6.3 fourth motor


def tighten_param(why: str) -> Param:
    """Tendon tightening after contact: the 4 mm of §5.4.3."""
    return Param(0.004, 0.0, 0.02, why)


def descent_params(preshape_why: str) -> dict[str, Param]:
    """Parameters of the preshape wait and guarded descent to the support (§6.3.1-6.3.2)."""
    return {
        "preshape_s": Param(0.5, 0.0, 5.0, preshape_why),
        "descend_m": Param(0.15, 0.0, 0.5, "max guarded descent; assumed"),
        "descend_speed_m_s": Param(0.02, 0.001, 0.25, "guarded descent speed; assumed (slow "
                                   "near contact, §2.6)"),
    }


def preshape_param(default: str, why: str) -> Param:
    return Param(float(PRESHAPE_NAMES.index(default)), 0.0, 2.0,
                 f"fourth-motor preshape 0 power / 1 spherical / 2 pinch (§6.3); {why}")


def preshape_angle(hand: HandInfo, index: float) -> float:
    """Angle (rad) of a named preshape of the hand (HandInfo.params["preshapes"]); NaN if the
    hand has none (the preshape is then left unchanged)."""
    name = PRESHAPE_NAMES[round(index)]
    return float(hand.params.get("preshapes", {}).get(name, float("nan")))


def finger_actuator(hand: HandInfo, finger: str) -> str:
    return next(a for a in hand.actuators if a.startswith(finger))


TRUSTED_SOURCES = frozenset({"tactile"})
DEFLECTION = "deflection"


def trusted_sources(p: dict) -> frozenset[str]:
    """The contact sources a skill with parameters `p` acts on (module doc)."""
    return TRUSTED_SOURCES | ({DEFLECTION} if p.get("use_deflection", 0.0) >= 0.5 else set())


def link_touching(state, sources: frozenset[str] = TRUSTED_SOURCES) -> bool:
    return bool(state.in_contact and set(state.sources) & sources)


def touching_links(hand: HandInfo, contacts, finger: str,
                   sources: frozenset[str] = TRUSTED_SOURCES):
    """(link info, contact state) of each link of `finger` touching by one of `sources`."""
    for n, s in contacts.links.items():
        lk = hand.link(n)
        if lk.finger == finger and link_touching(s, sources):
            yield lk, s


def finger_in_contact(hand: HandInfo, contacts, finger: str, links=(0, 1),
                      sources: frozenset[str] = TRUSTED_SOURCES) -> bool:
    return any(lk.index in links for lk, _ in touching_links(hand, contacts, finger, sources))


def fingers_in_contact(hand: HandInfo, contacts, fingers,
                       sources: frozenset[str] = TRUSTED_SOURCES) -> set[str]:
    """The subset of `fingers` with a link touching by one of `sources`."""
    return {f for f in fingers if finger_in_contact(hand, contacts, f, sources=sources)}


def touching_on(sources: frozenset[str], links=None):
    """GuardedMove stop condition: any of `links` (None: any) touching by a trusted source."""
    wanted = None if links is None else frozenset(links)

    def cond(contacts) -> list[str]:
        return [n for n, s in contacts.links.items()
                if (wanted is None or n in wanted) and link_touching(s, sources)]

    return cond


def finger_force(hand: HandInfo, contacts, finger: str) -> float:
    f = [s.force_n for n, s in contacts.links.items() if hand.link(n).finger == finger]
    return float(np.nansum(f)) if f else 0.0


def palm_in_contact(contacts, sources: frozenset[str] = TRUSTED_SOURCES) -> bool:
    s = contacts.links.get("palm")
    return bool(s is not None and link_touching(s, sources))


def proximal_angles(batch) -> dict[str, float]:
    """Latest proximal encoder angle per joint name from the batch (empty if none)."""
    if not batch.encoders:
        return {}
    last = batch.encoders[-1]
    return {n: float(v) for n, v in zip(last.names, np.asarray(last.position), strict=True)}


class Travel:
    """Commanded spool travel per finger, clipped to [0, max]."""

    def __init__(self, hand: HandInfo, max_travel: float) -> None:
        self.hand, self.max = hand, float(max_travel)
        self.s = dict.fromkeys(hand.fingers, 0.0)
        self.preshape = float("nan")

    def add(self, finger: str, ds: float) -> None:
        self.s[finger] = float(np.clip(self.s[finger] + ds, 0.0, self.max))

    def cmd(self) -> HandCmd:
        return HandCmd("position", {finger_actuator(self.hand, f): v for f, v in self.s.items()},
                       preshape_rad=self.preshape)


class LiftPhase:
    """Lift the palm `lift_m` straight up. Ends when the arm arrives or once the move's own
    duration (lift_m / lift_speed_m_s + settle_s) has passed, never on the guarded move's
    stall test: Baxter's series-elastic arm (§5.4.1: "positioning errors of several cm under
    load, especially in the z-direction") barely moves at first under a heavy object (the
    1.5 kg bottle of §5.4.2) while its spring takes up the weight, which the stall test read as
    "blocked" and ended the lift before the object left the table."""

    def __init__(self, p: dict, pose) -> None:
        self.move = GuardedMove(pose_plus(np.asarray(pose, float), np.array([0, 0, p["lift_m"]])),
                                p["lift_speed_m_s"])
        self.duration_s = p["lift_m"] / p["lift_speed_m_s"] + p["settle_s"]
        self.t0: float | None = None
        self.done = False

    def step(self, batch, contacts, t: float) -> ArmCmd:
        if self.t0 is None:
            self.t0 = t
        arm = self.move.command(batch, contacts)
        self.done = self.move.status == "arrived" or t - self.t0 >= self.duration_s
        return arm

    @property
    def finished(self) -> bool:
        return self.done


SLID_FRACTION = 0.5  # LiftSlide: midpoint between a held contact (0) and one left behind (1)


def contact_along_finger(hand: HandInfo, contacts, finger: str,
                         sources: frozenset[str] = TRUSTED_SOURCES) -> float:
    """Distance (m) from the finger's base to its distal-most taxel contact, measured along
    the finger (the links' lengths before the touching link plus the taxel centroid's
    location on it); NaN if no link of it touches by taxels."""
    links = sorted((lk for lk in hand.links if lk.finger == finger), key=lambda lk: lk.index)
    best = math.nan
    before = 0.0
    for lk in links:
        s = contacts.links.get(lk.name)
        if s is not None and link_touching(s, sources) and "tactile" in s.sources and \
                math.isfinite(s.location_along_link):
            best = before + float(s.location_along_link)  # later links lie further out
        before += float(lk.length_m)
    return best


def taxel_pitch(hand: HandInfo, fingers) -> float:
    """Largest spacing between neighbouring taxels on the links of `fingers` (m; inf if no
    link has two): how coarsely a taxel contact's location is known."""
    wanted = set(fingers)
    gaps = [float(g) for lk in hand.links if lk.finger in wanted
            for g in np.diff(lk.taxel_positions_m)]
    return max(gaps) if gaps else math.inf


class LiftSlide:
    """Did the fingers slide over an object that stayed behind during the lift? Judged from
    the taxel contact locations along the fingers and the arm's measured palm height (a
    sensor-based rule a real hand can run; no simulator truth).

    A held object moves with the hand, so its contacts stay put on the fingers (slide 0). If
    the object stays where it was, each finger's contact point is fixed in the world while the
    finger rises past it, so the contact moves towards the fingertip by the palm's rise times
    the cosine of the finger's tilt from vertical (about the rise for the near-vertical fingers
    of an overhead grasp: slide / rise 1). Measured per finger from the lift's first tick to
    its last (the finger's distal-most taxel contact, contact_along_finger; positive towards
    the tip), for the fingers reading a contact at both ends.

    Verdict "slid off" iff EVERY such finger slid by at least SLID_FRACTION (0.5: the midpoint
    between 0 and 1) of the palm's rise: the object can stay behind only if it stays behind
    every finger; one finger whose contact stayed put carried it along (sim, ch5-forces x +10
    mm: f1 0 mm while f0 / f2 slid 46 / 35 mm of a 45 mm rise, and the cylinder was lifted).
    The rule needs the palm to have risen at least two taxel pitches (taxel_pitch), so that
    half the rise is more than the location's resolution; below that, or with no finger in
    contact at both ends, there is no verdict. Premise: the fingers keep their tendon travel
    during the lift; a skill whose loop keeps moving them can move the contacts along the
    fingers with the object in hand (OverheadIhySkill.CHECK_LIFT_SLIDE). The threshold and
    the every-finger statistic were set after helper H3's session-8 measurement had been seen
    (docs/parameters.md, session 8): they come from the physics above, not from H3's
    numbers."""

    def __init__(self, hand: HandInfo, fingers, sources: frozenset[str]) -> None:
        self.hand, self.fingers, self.sources = hand, tuple(fingers), sources
        self.z0 = self.z1 = math.nan
        self.at_start: dict[str, float] = {}
        self.at_end: dict[str, float] = {}

    def observe(self, batch, contacts) -> None:
        """One lift tick: the palm's measured height and each finger's contact location (a
        tick without an arm pose is skipped: no verdict rather than a crash)."""
        if batch.arm_pose is None:
            return
        at = {f: contact_along_finger(self.hand, contacts, f, self.sources)
              for f in self.fingers}
        if not math.isfinite(self.z0):
            self.z0, self.at_start = float(batch.arm_pose[2]), at
        self.z1, self.at_end = float(batch.arm_pose[2]), at

    @property
    def rise_m(self) -> float:
        return self.z1 - self.z0

    def slides_m(self) -> dict[str, float]:
        """Slide of each finger in contact at both ends of the lift (m, + towards the tip)."""
        return {f: self.at_end[f] - self.at_start[f] for f in self.fingers
                if math.isfinite(self.at_start.get(f, math.nan))
                and math.isfinite(self.at_end.get(f, math.nan))}

    def record(self) -> dict:
        """What was measured (JSON-safe), for the skill's `extra`."""
        rise = self.rise_m
        return {"palm_rise_m": rise if math.isfinite(rise) else None,
                "slide_m": self.slides_m(), "fraction": SLID_FRACTION}

    def verdict(self) -> str:
        """Why the fingers slid off the object ("": no such evidence; class doc)."""
        rise, slides = self.rise_m, self.slides_m()
        if not slides or not rise >= 2.0 * taxel_pitch(self.hand, self.fingers):
            return ""
        if min(slides.values()) < SLID_FRACTION * rise:
            return ""
        each = ", ".join(f"{f} {v * 1000:.0f} mm" for f, v in sorted(slides.items()))
        return (f"every finger's taxel contact slid towards its tip ({each}) over the palm's "
                f"{rise * 1000:.0f} mm rise (>= {SLID_FRACTION:.0%} of it): the fingers slid "
                "over the object, which rose less than half as far as the hand, if at all")


def fingertip_end_contact(hand: HandInfo, contacts, finger: str,
                          sources: frozenset[str] = TRUSTED_SOURCES) -> bool:
    """The finger touches only with the end of its fingertip: its distal link is in contact
    by taxels and the contact centroid lies at the distal-most taxel (only that taxel reads
    it; tactile_contact puts the centroid at the taxels above the release floor), and its
    proximal link is free. With the finger open, that is the tip end resting on something
    below it, not its palmar face against an object's side."""
    return _only_end_taxel_contact(hand, contacts, finger, 1, sources)


def _only_end_taxel_contact(hand: HandInfo, contacts, finger: str, link_index: int,
                            sources: frozenset[str]) -> bool:
    """`finger` touches, and only with the distal-most taxel of its link `link_index` (by
    taxels: the centroid at that taxel); no other link of it touches."""
    touching = False
    for lk, s in touching_links(hand, contacts, finger, sources):
        if lk.index != link_index or not lk.taxel_positions_m or "tactile" not in s.sources:
            return False
        if not s.location_along_link >= max(lk.taxel_positions_m) - 1e-9:  # NaN: not at the end
            return False
        touching = True
    return touching


FREE_MODEL_ERROR_M = 0.002  # free_fingertip vs the simulated link boxes (its docstring)


@dataclass(frozen=True)
class CloseGeometry:
    """What the hand description says about a free close in one preshape (proprioception
    only: tendon travel, no sensor).

    `meeting_pair` (f0, f1) close towards each other in the spherical / pinch preshapes; their
    free fingertips meet at `meeting_travel_m` of tendon (inf: they never meet, as in the power
    preshape where they close parallel). `outward_travel_m`: below this travel a free
    proximal link still points outward (proximal angle < the open splay), so its distal end
    (the flexure knuckle) is its lowest, outermost point."""

    meeting_pair: tuple[str, str] | None
    meeting_travel_m: float
    outward_travel_m: float
    # the two sides of the grasp: the preshape fingers (one side of the palm) and the fingers
    # opposing them (the thumb); () if the hand does not say
    sides: tuple[tuple[str, ...], ...] = ()
    # tendon travel at which a free fingertip's inner edge reaches the palm centre (inf: the
    # hand lacks the geometry); i-HY: 8.9 mm
    centre_travel_m: float = math.inf

    @classmethod
    def of(cls, hand: HandInfo, preshape_rad: float) -> CloseGeometry:
        q = hand.params
        pair = tuple(q.get("preshape_fingers", ()))
        meet = preshape_meeting_travel(hand, preshape_rad) if len(pair) == 2 else math.inf
        others = tuple(f for f in hand.fingers if f not in pair)
        sides = (pair, others) if pair and others else ()
        return cls(pair if math.isfinite(meet) else None, meet, outward_travel(hand), sides,
                   centre_travel(hand))

    def partner(self, finger: str) -> str | None:
        if self.meeting_pair is None or finger not in self.meeting_pair:
            return None
        a, b = self.meeting_pair
        return b if finger == a else a


def _travel_where(hand: HandInfo, cond, step_m: float = 5e-5) -> float:
    """Smallest tendon travel in [0, travel_max] at which `cond(travel)` holds (inf: none)."""
    s, top = 0.0, float(hand.params.get("travel_max", 0.045))
    while s <= top + 1e-12:
        if cond(s):
            return s
        s += step_m
    return math.inf


def preshape_meeting_travel(hand: HandInfo, preshape_rad: float,
                            margin_m: float = FREE_MODEL_ERROR_M) -> float:
    """Tendon travel at which the free fingertips of the two preshape fingers meet, less the
    free model's error (m; inf if they never meet or the hand lacks the geometry).

    The preshape motor turns f0 (palm z = +finger_z) and f1 (-finger_z) by `preshape_rad`
    towards each other about the palm normal, so each closes along its own radial direction
    at that angle from palm x (free_fingertip gives the inner edge's distance from the palm
    centre along it, i.e. finger_base_x + radial offset). The fingertip's footprint nearest
    the other finger is its inner edge, less half the finger width turned by the same angle:
    z_min = finger_z + (inner - finger_base_x) sin(a) - (width / 2) cos(a). By symmetry they
    meet at z = 0; the model's 2 mm error moves the inner edge, so the travel returned is where
    z_min reaches +margin_m. Spherical i-HY (a = 0.82 rad): 7.6 mm (measured in the sim: the
    pair's taxels read each other at 8.1 and 12.1 mm commanded travel, objects 4 and 12 of
    `grasp generality --seed 3`)."""
    q = hand.params
    if not all(k in q for k in ("finger_z_m", "finger_width_m", "finger_base_x_m")) or \
            not math.isfinite(preshape_rad):
        return math.inf
    a = float(preshape_rad)
    z_f, half_w, x_b = (float(q["finger_z_m"]), 0.5 * float(q["finger_width_m"]),
                        float(q["finger_base_x_m"]))

    def z_min(s: float) -> float:
        inner, _ = free_fingertip(hand, s)
        return z_f + (inner - x_b) * math.sin(a) - half_w * math.cos(a)

    return _travel_where(hand, lambda s: z_min(s) <= margin_m)


def outward_travel(hand: HandInfo) -> float:
    """Tendon travel at which the free proximal link turns past the palm normal (its angle
    from the open stop reaches open_splay); inf if the hand lacks the geometry. i-HY: 6.6 mm."""
    q = hand.params
    if "open_splay_rad" not in q or "r_prox_m" not in q:
        return math.inf
    splay = float(q["open_splay_rad"])
    return _travel_where(hand, lambda s: free_finger_angles(hand, s)[0] >= splay)


def centre_travel(hand: HandInfo) -> float:
    """Tendon travel at which a free fingertip's inner edge reaches the palm centre
    (free_fingertip, the same end point as closing_sweep_depth's); inf if the hand lacks the
    geometry. i-HY: 8.9 mm."""
    q = hand.params
    if not all(k in q for k in ("r_prox_m", "finger_base_x_m", "open_splay_rad")):
        return math.inf
    return _travel_where(hand, lambda s: free_fingertip(hand, s)[0] <= 0.0)


def knuckle_rest_contact(hand: HandInfo, contacts, finger: str,
                         sources: frozenset[str] = TRUSTED_SOURCES) -> bool:
    """The finger touches only with the distal end of its proximal link (the flexure
    knuckle): only the proximal strip's distal-most taxel reads it and nothing else of the
    finger touches. While the free proximal link still points outward (CloseGeometry's
    outward_travel_m; the caller checks) the knuckle is the link's lowest, outermost corner:
    it rests on the object's top (sim, objects 4 and 12 of `grasp generality --seed 3`: the
    contact normal is the palm normal within 2 deg); the palmar face against the object's
    side is, for an outward-pointing link, first met near the pin."""
    return _only_end_taxel_contact(hand, contacts, finger, 0, sources)


class ContactRelativeClose:
    """§5.4.3: each finger closes independently until it touches, or until it has travelled
    `beyond_m` more than the fingers already in contact; then all tighten by `tighten_m`.

    "Stopping when it contacts an object" means a contact the closing finger makes. A finger
    whose fingertip end already rests on the object when the close starts (the hand came down
    on its top rim: fingertip_end_contact) is not stopped by that contact, which cannot oppose
    the other fingers; it keeps closing until the contact ends or moves onto the finger's
    palmar taxels (then it stops there), or until its travel limit. Any other contact present
    at the start (the palmar face against the object's side) stops the finger at once.

    With `geometry` (CloseGeometry of the preshape; the contact-relative skill passes it) two
    more contacts are told from "contact with an object" by proprioception:

    * finger on finger: the two preshape fingers' taxels cannot tell each other from the
      object. When both have closed, without an object contact, to the travel at which their
      free fingertips meet (geometry.meeting_travel_m), what they touch is each other (`met`
      records the travel at which each read it). If no other finger has stopped on the
      object yet, that contact does not stop them: they keep closing as fingers that have
      not touched (towards an object they have not reached, the thesis' "pulling it towards
      the center"), to the thesis' limit ("or have moved beyond the other fingers by a
      maximum threshold"), their travel limit, or until another finger stops on the object.
      Once another finger (the thumb) has, the met pair is one finger opposing it and stops
      there, as the old rule did: an object between the thumb and the pair's meeting point
      is pinched by them (sim, object 0 nominal, a 23 mm sphere: the pair going on 10 mm
      past the thumb's contact swept it out, pushed_away; stopped at the meeting it holds).
      A preshape finger whose partner stopped on the object earlier is not at the meeting
      point, so a contact past the meeting travel still stops it (sim: object 1's and 26's
      f1 touched the object at 10.5 and 11.8 mm after f0 had stopped on it).
    * the knuckle on the object's top (knuckle_rest_contact), at the start or while the free
      proximal link still points outward: like the fingertip end on the rim, the force is
      along the palm normal and cannot oppose the others, so the finger keeps closing until
      that contact ends or another part of the finger touches (the distal link curling onto
      the object's side; then it stops), or its limit. Why not stop: §5.4.3 names the cost of
      stopping on such a contact ("a single finger contacting the object would stop and wait
      for other fingers to arrive, rather than pulling it towards the center") and says the
      controller's stops are meant to be "against the object rather than pushing it away";
      measured (objects 4, 12: box 117x29x71 mm, mesh 46x39x56 mm) the thumb stopped on its
      knuckle at 0-0.6 mm travel, the other two closed onto each other, nothing held. A
      palmar contact elsewhere on the proximal link (object 26: taxel 3 of 5, normal along
      the palmar face) still stops the finger.

    With `geometry`, the pull towards the centre (§5.4.3 names it as the capability this
    controller lacked: "a single finger contacting the object would stop and wait for other
    fingers to arrive, rather than pulling it towards the center as in the open loop
    stiff-finger case. This capability could be added programatically"). When every finger
    has stopped and the fingers stopped on the object are all on ONE side of the grasp
    (geometry.sides, from the hand description: the preshape fingers vs the fingers opposing
    them), the other side having stopped without touching it (limit, max, or the met pair
    reading each other), a tighten there holds the object by one side only (session 7,
    objects 12 and 3 at their offsets: nothing held, or lifted by two fingers and thrown out
    in the shake). Instead the fingers on the object keep closing, pulling it towards the
    centre, while the other side holds its travel, until the other side reads a new
    contact: a link / taxel it did not read when the pull started, or, for the met pair, one
    of them reading while its partner reads nothing (two fingers pressing only on each other
    both read; sim, object 12: the object pushed onto f0's tip taxel, the one it had read f1
    on, and parted f1 from it); or until the pulling fingers reach the travel at which a free
    fingertip's inner edge is at the palm centre (geometry.centre_travel_m, 8.9 mm: "towards
    the centre", and no further, is the bound; nothing fitted). Then the 4 mm tighten as
    before. `pulled` records what happened (None: no pull).
    """

    def __init__(self, travel: Travel, fingers, rate: float, beyond_m: float, tighten_m: float,
                 dt: float, sources: frozenset[str] = TRUSTED_SOURCES,
                 geometry: CloseGeometry | None = None) -> None:
        self.tr, self.fingers, self.sources = travel, tuple(fingers), sources
        self.rate, self.beyond, self.tighten, self.dt = rate, beyond_m, tighten_m, dt
        self.geometry = geometry
        self.stopped: dict[str, str] = {}
        self.met: dict[str, float] = {}  # finger -> travel at which it read its partner
        self.tightened = False
        self._resting: set[str] | None = None  # fingertips resting on the object at the start
        self._knuckle: set[str] = set()  # knuckles resting on the object's top
        self._touched: set[str] = set()  # fingers that have read any contact
        self.pulled: dict | None = None  # what the pull towards the centre did (class doc)
        self._pull: _Pull | bool | None = False  # False: not yet decided; None: no pull

    def _at_meeting(self, finger: str) -> bool:
        """`finger` and its preshape partner have both closed, without an object contact, to
        the travel at which their free fingertips meet."""
        g = self.geometry
        other = None if g is None else g.partner(finger)
        if other is None:
            return False
        return (self.tr.s[finger] >= g.meeting_travel_m
                and self.tr.s[other] >= g.meeting_travel_m
                and (self.stopped.get(other) != "contact" or other in self.met))

    def _opposed(self, finger: str) -> bool:
        """A finger outside `finger`'s preshape pair has stopped on the object."""
        pair = {finger, self.geometry.partner(finger)} if self.geometry else {finger}
        return any(why == "contact" and g not in pair for g, why in self.stopped.items())

    def _knuckle_resting(self, hand: HandInfo, contacts, finger: str) -> bool:
        """Keep or start a knuckle rest (class doc). It starts only with the finger's first
        contact, while the free proximal link points outward, and ends for good once the
        finger's contact is anything else (the blocked link no longer follows the free
        close, so the travel does not end it)."""
        g = self.geometry
        if g is None:
            return False
        if finger in self._knuckle:
            resting = knuckle_rest_contact(hand, contacts, finger, self.sources)
        else:
            resting = (finger not in self._touched and self.tr.s[finger] < g.outward_travel_m
                       and knuckle_rest_contact(hand, contacts, finger, self.sources))
        (self._knuckle.add if resting else self._knuckle.discard)(finger)
        return resting

    def step(self, hand: HandInfo, contacts) -> bool:
        """One tick; True once every finger stopped and the tighten was applied."""
        touching_now = fingers_in_contact(hand, contacts, self.fingers, self.sources)
        at_tip = {f for f in touching_now
                  if fingertip_end_contact(hand, contacts, f, self.sources)}
        if self._resting is None:
            self._resting = set(at_tip)
        self._resting &= at_tip  # that contact ended or moved onto the palmar face
        knuckle = {f for f in touching_now if self._knuckle_resting(hand, contacts, f)}
        self._touched |= touching_now
        for f in self.fingers:
            if f in self.stopped:
                continue
            if f in touching_now and f not in self._resting and f not in knuckle:
                if not self._at_meeting(f):
                    self.stopped[f] = "contact"
                    continue
                self.met.setdefault(f, self.tr.s[f])
                if self._opposed(f):  # the met pair closes on the object as one finger
                    self.stopped[f] = "contact"
                    continue
            touching = [self.tr.s[g] for g, why in self.stopped.items() if why == "contact"]
            if touching and self.tr.s[f] > max(touching) + self.beyond:
                self.stopped[f] = "limit"
            elif self.tr.s[f] >= self.tr.max:
                self.stopped[f] = "max"
            else:
                self.tr.add(f, self.rate * self.dt)
        if len(self.stopped) == len(self.fingers) and not self.tightened:
            if self._pulling(hand, contacts):
                return False
            for f in self.fingers:
                self.tr.add(f, self.tighten)
            self.tightened = True
        return self.tightened

    @property
    def object_contacts(self) -> list[str]:
        """Fingers that stopped on a contact counted as the object's."""
        return [f for f, why in self.stopped.items() if why == "contact"]

    # ---- the pull towards the centre (class doc) -------------------------------------------

    def _start_pull(self, hand: HandInfo, contacts) -> _Pull | None:
        """Every finger has stopped: a pull if the object's contacts are on one side of the
        grasp only (None: no pull)."""
        g = self.geometry
        if g is None or not g.sides or not math.isfinite(g.centre_travel_m):
            return None
        on_object = {f for f in self.object_contacts if f not in self.met}
        sides = [tuple(f for f in side if f in self.fingers) for side in g.sides]
        touched = [side for side in sides if on_object & set(side)]
        if len(touched) != 1:  # both sides on the object, or none (nothing to pull)
            return None
        waiting = tuple(f for side in sides if side is not touched[0] for f in side)
        if not waiting:
            return None
        pulling = tuple(f for f in touched[0] if f in on_object)
        bound = min(g.centre_travel_m, self.tr.max)
        return _Pull(pulling, waiting, bound,
                     {f: taxels_read(hand, contacts, f, self.sources) for f in waiting},
                     {f: self.tr.s[f] for f in pulling})

    def _pulling(self, hand: HandInfo, contacts) -> bool:
        """One tick of the pull; False once there is none or it has ended."""
        if self._pull is False:
            self._pull = self._start_pull(hand, contacts)
        pull = self._pull
        if pull is None or pull.ended:
            return False
        read = {f: taxels_read(hand, contacts, f, self.sources) for f in pull.waiting}
        new = {f: [f"{n}#{i}" for n, i in sorted(read[f] - pull.read_at_start[f])]
               for f in pull.waiting}
        for f in pull.waiting:  # a met finger still reading while its partner reads nothing
            other = self.geometry.partner(f)
            if f in self.met and other in self.met and other in read and read[f] \
                    and not read[other]:
                new[f].append(f"{other} released")
        new = {f: v for f, v in new.items() if v}
        left = [f for f in pull.pulling if self.tr.s[f] < pull.bound_m - 1e-12]
        if new or not left:
            pull.ended = "contact" if new else "bound"
            self.pulled = {"fingers": list(pull.pulling), "waiting": list(pull.waiting),
                           "from_m": dict(pull.from_m),
                           "to_m": {f: self.tr.s[f] for f in pull.pulling},
                           "bound_m": pull.bound_m, "ended": pull.ended,
                           "new_contacts": new}
            return False
        for f in left:
            self.tr.add(f, min(self.rate * self.dt, pull.bound_m - self.tr.s[f]))
        return True


@dataclass
class _Pull:
    """A pull towards the centre in progress (ContactRelativeClose class doc)."""

    pulling: tuple[str, ...]  # the fingers on the object, closing
    waiting: tuple[str, ...]  # the other side, holding its travel
    bound_m: float  # the pulling fingers' travel bound (CloseGeometry.centre_travel_m)
    read_at_start: dict[str, set[tuple[str, int]]]  # waiting finger -> taxels read at the start
    from_m: dict[str, float]  # pulling finger -> travel at the start
    ended: str = ""  # "contact" (the waiting side read a new contact) | "bound"


def taxels_read(hand: HandInfo, contacts, finger: str,
                sources: frozenset[str] = TRUSTED_SOURCES) -> set[tuple[str, int]]:
    """(link, taxel index) of each link of `finger` touching by a trusted source: the taxel
    nearest the contact's centroid (-1 without a taxel location, e.g. by deflection)."""
    out = set()
    for lk, s in touching_links(hand, contacts, finger, sources):
        loc, pos = s.location_along_link, lk.taxel_positions_m
        if pos and math.isfinite(loc):
            out.add((lk.name, int(np.argmin([abs(loc - x) for x in pos]))))
        else:
            out.add((lk.name, -1))
    return out


def free_finger_angles(hand: HandInfo, travel_m: float) -> tuple[float, float]:
    """(proximal, distal) joint angles from the open stop of a finger closed by `travel_m` of
    tendon with nothing touching it (the statics of free_fingertip; not clipped at the
    joints' stops)."""
    q = hand.params
    r_p, r_d, k_p, k_d = (float(q[k]) for k in ("r_prox_m", "r_dist_m", "k_prox_nm_per_rad",
                                                 "k_dist_nm_per_rad"))
    pre, k_t = float(q["preload_prox_nm"]), float(q["k_tendon_n_per_m"])
    # s = r_p qp + r_d (k_p qp + pre) r_d / (k_d r_p) + (k_p qp + pre) / (r_p k_t)
    a = r_p + r_d * r_d * k_p / (k_d * r_p) + k_p / (r_p * k_t)
    b = r_d * r_d * pre / (k_d * r_p) + pre / (r_p * k_t)
    q_p = max(0.0, (float(travel_m) - b) / a)
    q_d = (k_p * q_p + pre) * r_d / (r_p * k_d) if travel_m > b else 0.0
    return q_p, q_d


def free_fingertip(hand: HandInfo, travel_m: float) -> tuple[float, float]:
    """(inner edge |x|, depth below the palm) of a fingertip closed by `travel_m` of tendon
    with nothing touching it, in the palm's closing plane (m).

    Statics of the hand description (§6.3 "Hand Hardware"): the tendon, taut at the open stop,
    spans the proximal pin (moment arm r_prox, return spring k_prox with its preload) and the
    distal flexure (r_dist, k_dist) and stretches (k_tendon), so a free close takes
    s = r_prox q_p + r_dist q_d + T / k_tendon with T r_prox = k_prox q_p + preload and
    T r_dist = k_dist q_d: linear in q_p. The straight links then hang from the pin tilted
    outward by the open splay less q_p (proximal) and less q_d more (distal). The depth is the
    fingertip's lowest corner, the inner edge its palmar face at the tip. Simulated i-HY
    (3-10 mm of travel): within 2 mm of the link boxes (gravity is neglected)."""
    q = hand.params
    q_p, q_d = free_finger_angles(hand, travel_m)
    l_p = float(q["prox_length_m"])
    l_d = float(q["finger_length_m"]) - l_p
    splay = float(q["open_splay_rad"])
    phi_p, phi_d = splay - q_p, splay - q_p - q_d  # from the palm normal, + = outward
    half_t = 0.5 * float(q["finger_thickness_m"])
    depth = l_p * math.cos(phi_p) + l_d * math.cos(phi_d) + half_t * abs(math.sin(phi_d))
    inner = (float(q["finger_base_x_m"]) + l_p * math.sin(phi_p) + l_d * math.sin(phi_d)
             - half_t * math.cos(phi_d))
    return inner, depth


# ---- targets from a perception estimate (§5.4.1: centroid + major axis of the blob) ------
ELONGATED_RATIO = 1.2  # as grasp_nodes.experiments.trial: below this the axis is ambiguous
CLEARANCE_M = 0.03  # open fingertips this far above the object's top. Assumed: larger than
# the Baxter profile's worst believed-vs-true z error (offset 10 mm + backlash 8 mm,
# config/sim.yaml), so the hand never lands on the object before the guarded move starts.
TABLE_MARGIN_M = 0.015  # closing fingertips this far above the table at their deepest: the
# Baxter profile's z calibration offset (10 mm) plus half its 8 mm backlash (config/sim.yaml)
HEIGHT_PARAM = Param(0.10, 0.0, 0.5, "object height assumed when perception gives none: "
                     "§5.4.1 sets the z-height per object; the default clears objects up to "
                     "10 cm and the guarded descent finds the surface")
OVERHEAD_PARAMS = {**IHY_PARAMS, "object_height_m": HEIGHT_PARAM}
HEIGHT_MODES = ("descend", "palm_above", "power", "close")


def wrap_axis_yaw(yaw: float) -> float:
    """An axis direction's yaw in [-pi/2, pi/2): yaw and yaw + pi are the same axis."""
    return float((yaw + math.pi / 2) % math.pi - math.pi / 2)


def closing_sweep_depth(hand: HandInfo, step_m: float = 5e-4) -> float:
    """Deepest point below the palm that the free fingertips pass while closing from the open
    stop until their inner edges reach the palm centre (free_fingertip)."""
    depths, s = [], 0.0
    while s <= float(hand.params.get("travel_max", 0.045)):
        inner, depth = free_fingertip(hand, s)
        depths.append(depth)
        if inner <= 0.0:
            break
        s += step_m
    return max(depths)


def pregrasp_height(hand: HandInfo, mode: str, top_z: float, reach: float) -> float:
    """Palm height of an overhead pre-grasp pose over an object on the table whose top is at
    `top_z`, the fingers reaching `reach` below the palm (m). One rule for the trial protocol
    and for perception targets.

    "descend" (surface / pinch, §6.3.1-6.3.2): the tips CLEARANCE_M above the top, a guarded
    move finds the table. "palm_above" (fingerwalk, §6.3.3): the palm CLEARANCE_M above the
    top, so the walk starts with the palm in reach (objects shorter than the closing sweep
    are outside its class: the tips would pinch at the table). "power" (§5.4.2 "the fingers
    wrap around the body"): the palm CLEARANCE_M above the top. "close" (§5.4.3: "the
    fingers are closed around the expected object position"): the open tips at the object's
    mid-height. "power" and "close" also keep the fingertips' whole
    closing sweep (closing_sweep_depth, ~20 mm deeper than the open tips with the i-HY's
    0.6 rad splay) TABLE_MARGIN_M above the table: a fingertip that meets the table stops a
    contact-relative close on the table instead of on the object.
    """
    if mode not in HEIGHT_MODES:
        raise SkillError(f"height mode {mode!r} not one of {HEIGHT_MODES}")
    if mode == "descend":
        return top_z + reach + CLEARANCE_M
    if mode == "palm_above":
        return top_z + CLEARANCE_M
    table = closing_sweep_depth(hand) + TABLE_MARGIN_M
    if mode == "power":
        return max(top_z + CLEARANCE_M, table)
    return max(top_z / 2.0 + reach, table)


def overhead_target(estimate, hand: HandInfo, p: dict, mode: str,
                    reach: float | None = None) -> np.ndarray:
    """Palm pose [x, y, z, yaw] over a perceived object for an overhead i-HY skill.

    The palm goes over the centroid; the fingers (closing along palm x) close across the
    minor axis (Alg. 2 step 2: "align hand to object major axis"), so yaw = major axis + 90°
    unless the blob is nearly round. Height: pregrasp_height for `mode` with the object's top
    at estimate.height_m if perception measured it, else at the skill's `object_height_m`.
    `reach`: how far the fingers reach below the palm as the skill approaches (default: the
    open hand's).
    """
    x, y = (float(v) for v in estimate.centroid_xy)
    major = float(estimate.major_axis_length_m)
    minor = float(estimate.minor_axis_length_m)
    elongated = np.isfinite(major) and np.isfinite(minor) and major > ELONGATED_RATIO * minor
    yaw = float(estimate.major_axis_yaw) + np.pi / 2 if elongated else 0.0
    yaw = wrap_axis_yaw(yaw)
    height = float(getattr(estimate, "height_m", float("nan")))
    if not np.isfinite(height):
        height = float(p["object_height_m"])
    if reach is None:
        reach = float(hand.params.get("open_finger_reach_m", 0.1))
    return np.array([x, y, pregrasp_height(hand, mode, height, reach), yaw])


class OverheadIhySkill(Skill):
    """States shared by the overhead i-HY skills (§5.4, §6.3): `move_to_target` with the hand
    preshaped, hold the arm there while the fingers work, wait, `lift`.

    A subclass implements `on_arrived` (the approach ended) and its own states and calls
    `lift_after` to end them; one without a `preshape` parameter overrides `first_state` and
    calls `begin_overhead`.
    """

    hands: ClassVar[tuple[str, ...]] = ("ihy",)
    TARGET_MODE: ClassVar[str] = "close"  # overhead_target mode
    # palm yaw relative to "palm x across the object's minor axis" at which the skill's
    # fingers close across that axis (0: the fingers close along palm x)
    CLOSING_YAW: ClassVar[float] = 0.0
    LIFTED: ClassVar[str] = "lifted"  # reason of the success at the end of the lift
    # end the lift `slipped` when LiftSlide says the fingers slid over the object, which
    # stayed behind. Measured (extra["lift_slide"]) in every overhead skill; acted on only where
    # its premise holds and the trials were checked: contact_relative_close (session 8). Not
    # tactile_force_close: its force loop keeps moving the tendons during the lift, so the
    # contacts can move along the fingers with the object in hand (ch5-forces x -10 / 0
    # mm with the rule forced on: every finger 64-66 mm over a 56-59 mm rise, and the judge
    # found the cylinder lifted and held: 2 of 9 cells would turn false `slipped`). Forced on,
    # open_loop_close (ch5-forces PD 9 cells, ch5-bottle stiff + compliant 24) and
    # surface_grasp (ch6-wrench 21 cells) changed no outcome; left off there until decided.
    CHECK_LIFT_SLIDE: ClassVar[bool] = False

    def target_from_estimate(self, estimate, hand: HandInfo) -> np.ndarray:
        """Overhead pre-grasp pose over the perceived object (overhead_target)."""
        target = overhead_target(estimate, hand, self.p, self.height_mode(self.p),
                                 self.approach_reach(hand, self.p))
        target[3] = wrap_axis_yaw(target[3] + self.CLOSING_YAW)
        return target

    @classmethod
    def height_mode(cls, p: dict) -> str:
        """pregrasp_height mode: TARGET_MODE; a closing skill in the power preshape: "power"."""
        if cls.TARGET_MODE == "close" and round(p.get("preshape", -1.0)) == \
                PRESHAPE_NAMES.index("power"):
            return "power"
        return cls.TARGET_MODE

    @classmethod
    def approach_reach(cls, hand: HandInfo, p: dict) -> float:
        """How far the fingers reach below the palm during the approach (m): the open hand."""
        return float(hand.params.get("open_finger_reach_m", 0.1))

    def first_state(self) -> str:
        """Default: approach the target with the skill's `preshape` parameter."""
        self.begin_overhead(self.target, preshape_angle(self.hand, self.p["preshape"]))
        return "move_to_target"

    def begin_overhead(self, goal, preshape_rad: float) -> None:
        """Open travel with the preshape motor at `preshape_rad`; approach move to `goal`."""
        self.src = trusted_sources(self.p)
        self.tr = Travel(self.hand, self.p["max_travel_m"])
        self.tr.preshape = preshape_rad
        self.move = GuardedMove(goal, self.p["approach_speed_m_s"])

    def contact_close(self, fingers, beyond_m: float, sources: frozenset[str] | None = None,
                      geometry: CloseGeometry | None = None) -> ContactRelativeClose:
        """A §5.4.3 close of `fingers` at the skill's rate and tightening (sources: self.src;
        geometry: ContactRelativeClose's proprioceptive rules, off when None)."""
        return ContactRelativeClose(self.tr, fingers, self.p["close_rate_m_s"], beyond_m,
                                    self.p["tighten_m"], CONTROL_DT,
                                    sources=self.src if sources is None else sources,
                                    geometry=geometry)

    def on_arrived(self, t: float) -> None:
        """The approach move ended: go to the skill's first working state."""
        raise NotImplementedError

    def _on_move_to_target(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.finished:
            self.on_arrived(t)
        return arm, self.tr.cmd()

    def hold_move(self, batch, contacts) -> tuple[ArmCmd, HandCmd]:
        """Keep commanding the last arm move (the arm stays at its goal) and the travel."""
        return self.move.command(batch, contacts), self.tr.cmd()

    def lift_after(self, wait_s: float, batch, t: float) -> None:
        """Start the lift from the current palm pose once this state has lasted `wait_s`."""
        if self.elapsed(t) >= wait_s:
            self.lift = LiftPhase(self.p, batch.arm_pose)
            self.lift_slide = LiftSlide(self.hand, self.hand.fingers, self.src)
            self.goto("lift", t)

    def _on_lift(self, batch, contacts, t):
        arm = self.lift.step(batch, contacts, t)
        self.lift_slide.observe(batch, contacts)
        if self.lift.finished:
            self.extra["lift_slide"] = self.lift_slide.record()
            empty = self.holds_nothing(contacts)
            slid = self.lift_slide.verdict() if self.CHECK_LIFT_SLIDE else ""
            if slid:  # the more specific cause: fingers that slid off also let go
                self.finish("slipped", slid, t)
            elif empty:
                self.finish("missed", empty, t)
            else:
                self.finish("success", self.LIFTED, t)
        return arm, self.tr.cmd()

    def holds_nothing(self, contacts) -> str:
        """Why the lifted hand holds nothing, judged from the skill's own sensing ("": it may
        hold the object, the default)."""
        return ""


class DescendingIhySkill(OverheadIhySkill):
    """Overhead skills that find the support first (§6.3.1 Alg. 2 steps 1-4, §6.3.2 Alg. 3
    steps 1-4): `move_over` and preshape, then a guarded `descend` until a trusted contact.
    A subclass implements `on_surface` (the descent touched)."""

    TARGET_MODE: ClassVar[str] = "descend"

    PRESHAPE_TRAVEL: ClassVar[dict[str, str]] = {}  # finger -> travel parameter at approach

    @classmethod
    def approach_reach(cls, hand: HandInfo, p: dict) -> float:
        """The preshaped fingers' depth below the palm (free_fingertip); open fingers count
        with zero travel."""
        return max(free_fingertip(hand, p[cls.PRESHAPE_TRAVEL[f]] if f in cls.PRESHAPE_TRAVEL
                                  else 0.0)[1] for f in hand.fingers)

    def descent_floor(self) -> float:
        """Lowest palm height the descent commands: where the preshaped fingertips would
        stand on a table at z = 0, less the distal link the compliant tip can bend away.
        Deeper, the fingers cannot go (the palm is never commanded there)."""
        return self.approach_reach(self.hand, self.p) - float(self.hand.params["distal_length_m"])

    def _on_move_over(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.finished and self.elapsed(t) >= self.p["preshape_s"]:
            goal = pose_plus(np.asarray(batch.arm_pose), np.array([0, 0, -self.p["descend_m"]]))
            goal[2] = max(goal[2], self.descent_floor())
            self.move = GuardedMove(goal, self.p["descend_speed_m_s"], touching_on(self.src))
            self.goto("descend", t)
        return arm, self.tr.cmd()

    def _on_descend(self, batch, contacts, t):
        arm = self.move.command(batch, contacts)
        if self.move.finished:
            if self.move.status != "contact":
                self.finish("missed", "no contact with the supporting surface", t)
            else:
                self.extra["surface_contact"] = list(self.move.contact_links)
                self.on_surface(batch, t)
        return arm, self.tr.cmd()

    def on_surface(self, batch, t: float) -> None:
        """The guarded descent stopped on a contact."""
        raise NotImplementedError

    def hold_pose(self, pose) -> ArmCmd:
        """Hold the palm at `pose` at the descent speed."""
        return ArmCmd("position", np.asarray(pose, dtype=float), self.p["descend_speed_m_s"])
