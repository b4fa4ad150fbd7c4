"""i-HY link placement from the hand's readings and the contact-relative close's verdict on
fingers pressing on each other (grasp_nodes.core.skills.ihy_pads, issue 13 session 11)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_nodes.core.hand_port import JointSample
from grasp_nodes.core.skills import SkillRequest, make_skill
from grasp_nodes.core.skills.ihy_common import free_finger_angles, free_fingertip
from grasp_nodes.core.skills.ihy_pads import (
    LinkBox,
    box_distance,
    contact_margin,
    finger_boxes,
    pressing_pairs,
)
from grasp_nodes.core.skills.runner import run_skill
from skills.test_contact_relative_geometry import (  # the i-HY and its spherical preshape
    IHY,
    SPHERICAL,
    _taxels,
    _TravelDetector,
    _TravelPort,
)

pytestmark = pytest.mark.unit

LINKS = {lk.name for lk in IHY.links if lk.finger}

# Measured in the sim (session 11, ch5-tape contact-relative, at the lift's end; deg of
# encoder / of the flexure statics, both within 0.3 deg of the simulated joints):
# (-80, -80) mm: f1 and f2 closed onto each other beside the roll, f0 free (pybullet: f1/f2
# distal links 1.0 mm apart, its contact margin); (0, 0) mm: the roll held.
PRESSING = {"f0": (28.6, 3.3), "f1": (41.5, 27.8), "f2": (40.7, 28.3)}
HELD = {"f0": (15.1, 20.0), "f1": (18.5, 21.0), "f2": (6.0, 25.1)}


def _angles(deg: dict[str, tuple[float, float]]) -> tuple[dict, dict]:
    return ({f: math.radians(p) for f, (p, _) in deg.items()},
            {f: math.radians(d) for f, (_, d) in deg.items()})


def _corners(box: LinkBox) -> np.ndarray:
    signs = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)
    return box.centre + (signs * box.half) @ box.axes


@pytest.mark.parametrize("travel_mm", [3.0, 6.0, 9.0])
def test_free_boxes_put_the_thumb_tip_where_free_fingertip_does(travel_mm):
    """The same hand description, two ways: the box chain at the free angles and
    free_fingertip's closed form (inner edge |x| at the tip's palmar face, lowest depth)."""
    q_p, q_d = free_finger_angles(IHY, travel_mm / 1000)
    tip = {b.name: b for b in finger_boxes(IHY, SPHERICAL, {"f2": q_p}, {"f2": q_d})}
    box = tip["f2_distal"]
    inner, depth = free_fingertip(IHY, travel_mm / 1000)
    palmar_tip = box.centre + box.half[1] * box.axes[1] - box.half[0] * box.axes[0]
    assert -palmar_tip[0] == pytest.approx(inner, abs=1e-9)  # the thumb sits at -x
    assert _corners(box)[:, 1].max() == pytest.approx(depth, abs=1e-9)
    assert set(tip) == {"f2_proximal", "f2_distal"}


def test_box_distance_is_the_gap_between_boxes_and_zero_when_they_overlap():
    eye = np.eye(3)
    a = LinkBox("a", "f0", np.zeros(3), eye, np.array([0.008, 0.016, 0.011]))
    b = LinkBox("b", "f1", np.array([0.026, 0.0, 0.0]), eye, a.half)
    assert box_distance(a, b) == pytest.approx(0.010, abs=1e-9)  # face to face
    c = LinkBox("c", "f1", np.array([0.026, 0.042, 0.032]), eye, a.half)  # corner to corner
    assert box_distance(a, c) == pytest.approx(math.sqrt(0.01**2 + 0.01**2 + 0.01**2),
                                               abs=0.001 / math.sqrt(2))
    d = LinkBox("d", "f1", np.array([0.010, 0.0, 0.0]), eye, a.half)
    assert box_distance(a, d) == 0.0


def test_the_margin_is_far_below_the_thinnest_open_hand_object():
    """5 mm (two fingers' model error + sampling): an object of the open-hand class between
    two pads (>= a finger width, 22 mm) keeps them far outside it."""
    assert contact_margin(IHY) == pytest.approx(0.005)
    assert contact_margin(IHY) < IHY.params["finger_width_m"] / 4


def test_fingers_on_each_other_are_told_from_fingers_around_the_roll():
    q_p, q_d = _angles(PRESSING)
    pairs = pressing_pairs(IHY, SPHERICAL, q_p, q_d, {"f1_distal", "f2_distal"})
    assert set(pairs) == {("f1_distal", "f2_distal")}
    assert pairs[("f1_distal", "f2_distal")] < 0.001
    q_p, q_d = _angles(HELD)
    assert pressing_pairs(IHY, SPHERICAL, q_p, q_d, LINKS) == {}
    # the held fingers stay well outside the margin from each other
    boxes = finger_boxes(IHY, SPHERICAL, q_p, q_d)
    tips = [b for b in boxes if b.name.endswith("distal")]
    assert min(box_distance(a, b) for i, a in enumerate(tips) for b in tips[i + 1:]) > 0.02


class _ReadingPort(_TravelPort):
    """_TravelPort whose encoders read fixed proximal angles and whose servos report the spool
    travel and load that put each flexure at a fixed angle (the tendon statics of
    IhyFingerModel: s = r_prox q_p + r_dist q_d + T / k_tendon, T = load / r_spool)."""

    LOAD_NM = 0.2

    def __init__(self, deg: dict[str, tuple[float, float]]) -> None:
        super().__init__()
        self.q_p, self.q_d = _angles(deg)

    def read(self):
        batch = super().read()
        q = IHY.params
        tension = self.LOAD_NM / q["r_spool_m"]
        fingers = IHY.fingers
        batch.encoders = [JointSample(tuple(q["finger_encoder"][f] for f in fingers), batch.t,
                                      np.array([self.q_p[f] for f in fingers]))]
        spool = [q["r_prox_m"] * self.q_p[f] + q["r_dist_m"] * self.q_d[f]
                 + tension / q["k_tendon_n_per_m"] for f in fingers]
        batch.servos = [JointSample(tuple(q["finger_actuator"][f] for f in fingers), batch.t,
                                    np.array(spool), np.full(len(fingers), self.LOAD_NM))]
        return batch


def _run(deg, also: dict[str, float] | None = None):
    """Every finger stops on a contact 3 mm into the close; f0's ends before the lift, so
    only f1 and f2 read contact after it (and the links of `also` from the tighten on)."""
    port = _ReadingPort(deg)

    def contacts(s):
        where = {f"{f}_distal": _taxels(f"{f}_distal")[1] for f in IHY.fingers
                 if s[f] >= 0.003}
        if min(s.values()) >= 0.0069:  # tightened: f0's contact gone
            where.pop("f0_distal", None)
            where.update(also or {})
        return where

    return run_skill(make_skill("contact_relative_close"), port, _TravelDetector(port, contacts),
                     SkillRequest(target=(0.0, 0.0, 0.2, 0.0)))


def test_the_skill_does_not_claim_a_lift_when_its_contacts_are_fingers_on_each_other():
    """ch5-tape (-80, -80) mm claimed the lift in all 3 repeats (the judge: the roll pushed
    36 mm, not lifted): f1 and f2 pressed on each other. Same contacts, held-roll angles: the
    claim stays."""
    res = _run(PRESSING)
    assert res.outcome == "missed" and not res.success, res.reason
    assert "pressing on another" in res.reason
    assert set(res.extra["pressing_each_other_m"]) == {"f1_distal|f2_distal"}
    res = _run(HELD)
    assert res.outcome == "success", res.reason
    assert "pressing_each_other_m" not in res.extra


def test_a_palm_contact_is_the_object_whatever_the_fingers_press_on():
    """Fingers that wrap under an object held against the palm may touch each other; the palm
    touches only the object, so its contact keeps the claim."""
    res = _run(PRESSING, also={"palm": _taxels("palm")[2]})
    assert res.outcome == "success", res.reason
