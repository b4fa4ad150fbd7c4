"""Where the i-HY finger links are, from the hand's own readings, and which taxel contacts are
explained by one finger pressing on another (thesis §5.4.3, §6.3).

The taxels cannot tell a finger touching another finger from a finger touching the object
(session 10, ch5-tape (-80, -80) mm: f1 and f2 closed onto each other beside the roll and both
read contact through the lift). The hand's proprioception can: the preshape motor's commanded
angle, the proximal encoders (§6.3: 14-bit magnetic encoders) and the distal flexure angle that
the spool travel, the encoder and the servo load imply (deflection_contact.IhyFingerModel, the
same statics the §6.3 deflection channel uses) place every link in the palm frame by forward
kinematics of the hand description (grasp_nodes.core.urdf._ihy_finger builds the same chain):

* finger bases on the palm surface at x = +finger_base_x (the preshape fingers, at palm z =
  +-finger_z, turned by the preshape angle about the palm normal towards each other) and at
  x = -finger_base_x (the thumb, turned by pi so it too closes towards the centre);
* the proximal link from its pin, tilted outward by open_splay less the encoder angle, the
  distal link from the flexure axis (prox_length_m out) tilted by the flexure angle more;
* each link's sensing part a box: finger thickness across the finger, finger width along the
  joint axis, and along the link the extent of its taxel strip (the strip covers the link's
  contact face; LinkInfo.taxel_positions_m are the strip's equally spaced centres).

Two links "press on each other" when these boxes are closer than `contact_margin`: what the
readings place within the placement's own error of touching (contact_margin). The twist of the
distal flexure is not measured (no sensor reads it) and is left at zero; the margin covers what
it moved in the measured trials (contact_margin's doc).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.deflection_contact import IHY_REQUIRED_KEYS, IhyFingerModel
from grasp_nodes.core.hand_port import HandInfo, LinkInfo
from grasp_nodes.core.skills.ihy_common import FREE_MODEL_ERROR_M, proximal_angles

GEOMETRY_KEYS = ("finger_base_x_m", "finger_z_m", "finger_width_m", "finger_thickness_m",
                 "open_splay_rad", "prox_length_m", "preshape_fingers")
SAMPLE_STEP_M = 0.001  # surface sampling of box_distance: its error is below step / sqrt(2)


@dataclass(frozen=True)
class LinkBox:
    """The sensing part of one link as an oriented box in the palm frame."""

    name: str
    finger: str
    centre: np.ndarray  # (3,) m
    axes: np.ndarray  # (3, 3) rows: across the finger (palmar normal is -row 0), along, joint
    half: np.ndarray  # (3,) half extents along those axes (m)


def has_geometry(hand: HandInfo) -> bool:
    """The description carries what the forward kinematics and the distal statics need."""
    return all(k in hand.params for k in (*GEOMETRY_KEYS, *IHY_REQUIRED_KEYS))


def contact_margin(hand: HandInfo) -> float:
    """Largest box distance (m) at which two links count as pressing on each other.

    Two links in contact are placed apart by what the placement gets wrong: the hand
    description's bound on its finger model against the link boxes is FREE_MODEL_ERROR_M (2 mm,
    ihy_common), once per finger, plus box_distance's sampling (SAMPLE_STEP_M): i-HY 5 mm.
    Measured (session 11, ch5-tape cells -80/-80, +40/-80, +60/+40, +40/+20 mm): pads pressed
    on each other placed 0.0-0.3 mm apart (pybullet's closest points 1.0-1.1 mm, its contact
    margin), other pairs within 1.3 mm of pybullet's distance; the measured flexure angles
    within 0.3 deg of the joints', the unmeasured twist 0-3.4 deg. The margin stays far
    below what an object between two pads leaves: the open-hand class's thinnest object is a
    finger width (22 mm, config/object_classes.yaml), so a pad on the object is never taken
    for a pad on another finger through the object."""
    return 2.0 * FREE_MODEL_ERROR_M + SAMPLE_STEP_M


def _strip_extent(link: LinkInfo) -> tuple[float, float]:
    """(start, end) along the link (m) of its taxel strip: equally spaced centres, so the
    strip starts half a pitch before the first; a link without taxels: the whole link."""
    pos = link.taxel_positions_m
    if len(pos) >= 2:
        pitch = (pos[-1] - pos[0]) / (len(pos) - 1)
        return pos[0] - pitch / 2.0, pos[-1] + pitch / 2.0
    return 0.0, float(link.length_m)


def _finger_frame(hand: HandInfo, finger: str, preshape_rad: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(base, outward, joint axis) of `finger` in the palm frame: the pin's position on the
    palm surface, the unit direction in the palm plane the open finger tilts towards (away
    from the palm centre), and the unit flexion axis (module doc)."""
    q = hand.params
    pre = tuple(q["preshape_fingers"])
    x_b, z_f = float(q["finger_base_x_m"]), float(q["finger_z_m"])
    if finger in pre:
        side = 1.0 if finger == pre[0] else -1.0  # the first at +z, turned towards -z
        a = preshape_rad if math.isfinite(preshape_rad) else 0.0
        base = np.array([x_b, 0.0, side * z_f])
        outward = np.array([math.cos(a), 0.0, side * math.sin(a)])
    else:  # the thumb
        base = np.array([-x_b, 0.0, 0.0])
        outward = np.array([-1.0, 0.0, 0.0])
    normal = np.array([0.0, 1.0, 0.0])  # palm normal: along the open fingers
    axis = np.cross(normal, outward)
    return base, outward, axis / np.linalg.norm(axis)


def finger_boxes(hand: HandInfo, preshape_rad: float, q_prox: Mapping[str, float],
                 q_dist: Mapping[str, float]) -> list[LinkBox]:
    """The boxes of the links of every finger with a proximal angle in `q_prox` (rad from the
    open stop, the encoder's) and a distal angle in `q_dist` (rad, flexion; missing: 0)."""
    q = hand.params
    splay, l_p = float(q["open_splay_rad"]), float(q["prox_length_m"])
    half_t, half_w = 0.5 * float(q["finger_thickness_m"]), 0.5 * float(q["finger_width_m"])
    normal = np.array([0.0, 1.0, 0.0])
    out: list[LinkBox] = []
    for f in hand.fingers:
        if f not in q_prox:
            continue
        base, outward, axis = _finger_frame(hand, f, preshape_rad)
        phi_p = splay - float(q_prox[f])  # from the palm normal, + = outward
        phi_d = phi_p - float(q_dist.get(f, 0.0))
        starts = {0: base, 1: base + l_p * (math.sin(phi_p) * outward + math.cos(phi_p) * normal)}
        for lk in sorted((lk for lk in hand.links if lk.finger == f), key=lambda lk: lk.index):
            if lk.index not in starts:
                continue
            phi = phi_p if lk.index == 0 else phi_d
            along = math.sin(phi) * outward + math.cos(phi) * normal
            across = math.cos(phi) * outward - math.sin(phi) * normal  # palmar face is -across
            a, b = _strip_extent(lk)
            out.append(LinkBox(lk.name, f, starts[lk.index] + 0.5 * (a + b) * along,
                               np.stack([across, along, axis]),
                               np.array([half_t, 0.5 * (b - a), half_w])))
    return out


def _surface_points(box: LinkBox, step: float) -> np.ndarray:
    """Points covering the box's surface at most `step` apart (palm frame, (n, 3))."""
    grids = [np.linspace(-h, h, max(2, math.ceil(2 * h / step) + 1)) for h in box.half]
    pts = []
    for k in range(3):  # the two faces normal to axis k
        i, j = [m for m in range(3) if m != k]
        u, v = np.meshgrid(grids[i], grids[j], indexing="ij")
        for sign in (-1.0, 1.0):
            local = np.zeros((u.size, 3))
            local[:, i], local[:, j], local[:, k] = u.ravel(), v.ravel(), sign * box.half[k]
            pts.append(local)
    local = np.concatenate(pts)
    return box.centre + local @ box.axes


def box_distance(a: LinkBox, b: LinkBox, step: float = SAMPLE_STEP_M) -> float:
    """Distance (m) between two boxes, 0 if they overlap: from a's surface points (at most
    `step` apart, so within step / sqrt(2) of exact) to b, exactly (clamped in b's frame)."""
    local = (_surface_points(a, step) - b.centre) @ b.axes.T
    outside = np.maximum(np.abs(local) - b.half, 0.0)
    return float(np.sqrt((outside ** 2).sum(axis=1)).min())


class MeasuredFingers:
    """The latest proximal angle, spool travel and servo load per finger from the sensor
    batches (the flexure statics need all three of one moment; the servo reports at 20 Hz, so
    the last sample is kept), and the distal angle they imply (IhyFingerModel)."""

    def __init__(self, hand: HandInfo) -> None:
        self.hand = hand
        self.model = IhyFingerModel.from_params(hand.params)
        self.actuator = dict(hand.params.get("finger_actuator", {}))
        self.encoder = dict(hand.params.get("finger_encoder", {}))
        self.q_prox: dict[str, float] = {}
        self._servo: dict[str, tuple[float, float | None]] = {}  # finger -> (position, load)

    def observe(self, batch) -> None:
        for s in batch.servos:
            names = list(s.names)
            for f, act in self.actuator.items():
                if act in names:
                    k = names.index(act)
                    load = None if s.effort is None else float(np.asarray(s.effort)[k])
                    self._servo[f] = (float(np.asarray(s.position)[k]),
                                      load if load is not None and math.isfinite(load) else None)
        angles = proximal_angles(batch)
        for f, joint in self.encoder.items():
            if joint in angles:
                self.q_prox[f] = angles[joint]

    def q_dist(self) -> dict[str, float]:
        """Distal flexion per finger with both readings (rad)."""
        out = {}
        for f, q_p in self.q_prox.items():
            if f in self._servo:
                pos, load = self._servo[f]
                out[f] = float(self.model.measured_distal(self.model.spool_travel(pos), q_p,
                                                          load))
        return out


def pressing_pairs(hand: HandInfo, preshape_rad: float, q_prox: Mapping[str, float],
                   q_dist: Mapping[str, float], touching_links: set[str],
                   margin: float | None = None) -> dict[tuple[str, str], float]:
    """{(link, link): distance} for each pair of touching links of different fingers whose
    boxes are within `margin` (default contact_margin) of each other."""
    m = contact_margin(hand) if margin is None else margin
    boxes = [b for b in finger_boxes(hand, preshape_rad, q_prox, q_dist)
             if b.name in touching_links]
    out = {}
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            if a.finger != b.finger:
                d = box_distance(a, b)
                if d <= m:
                    out[(a.name, b.name)] = d
    return out


def links_explained(pairs: Mapping[tuple[str, str], float]) -> set[str]:
    """Links whose contact another finger's touching link explains (pressing_pairs)."""
    return {n for pair in pairs for n in pair}
