"""Finger geometry for the mapper FROM THE HAND'S OWN STATE (thesis §4.3.2).

§4.3.2: the finger surface is localised "using joint sensors and a kinematic model". This
module turns one tick's `SensorBatch` (measured palm pose + joint encoders) and the hand's
`HandInfo` into the `FingerPose` the `SpaceSweeper` consumes. It never looks at simulation
ground truth: a calibration offset of the arm or encoder quantisation shows up in the map,
exactly as it would on hardware.

Finger kinematics (`FingerKinematics`): a planar serial finger whose joints all flex about the
palm z axis (the test finger of §4.3.4 and side-mounted two-link fingers). Links are boxes,
`2 * link_radius_m` thick and `link_width_m` tall (3D). The finger's base sits at `base_xy`
in the palm frame and points along `base_heading` (palm frame, rad from palm +x); link i turns
by the sum of the joint angles up to i.

Forward-facing surface (Alg. 1 l.3): a compliant joint deflects away from the object, so the
contact lies on the side the link turned AWAY from. With a positive (counter-clockwise)
distal deflection the pad normal is the link axis turned by -90°, otherwise by +90°; the tip
face is always part of the forward surface (fingertip tracing, Fig. 4.3d).

Hands: "test_finger" (+ "_stiff"): base at the palm origin along palm +y, proximal link rigid,
distal angle = encoder `tf_joint` (the stand-in for §4.3.4's trackers: "this experiment was
performed before the creation of the sensors in Chapter 3"). Any other hand whose first finger
has two links (SDM, i-HY): that finger is used, its base at `params["palm_width_m"] / 2` across
the palm (0 if unknown), along the palm normal. Each joint's angle comes from the finger's
proximal encoder if it has one, else from the hand's ch. 3 flexure sensor on that joint (the
calibrated flexion θx from rest that the contact detector publishes on /hand/joint_angles; a
joint's sensor is named after the link it carries, "<link>_..."), else the joint stays at its
rest angle. Why the flexure sensors: §4.3.2 localises the finger "using joint sensors and a
kinematic model", and ch. 3's sensors are those joint sensors (§3.4 "serve to enable the
methods described in Chapter 4"; §3.3.4, Fig. 3.13: in the i-HY's distal flexures, "used in
both control and display"). SDM: both joints from the phototransistor units (§3.2), with the
URDF's joint-axis signs and rest angles per palm side (`finger_sides`; before session 10 the
rest angles were taken counter-clockwise on both sides, which drew f0's distal link bent
outwards); i-HY: proximal from the 14-bit encoder (§6.3), distal from the fibre unit (§3.3).
The planar model stays an approximation for the overhead i-HY (documented in the node).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grasp_nodes.core.errors import MapError
from grasp_nodes.core.hand_port import HandInfo, SensorBatch
from grasp_nodes.core.space_sweeper.finger_geometry import Box, FingerPose

DEFAULT_LINK_RADIUS_M = 0.0075  # half the test finger's 15 mm link (config/hands/test_finger.yaml)


@dataclass(frozen=True)
class FingerKinematics:
    """How one finger's links follow from the palm pose and joint angles."""

    link_names: tuple[str, ...]
    link_lengths: tuple[float, ...]
    joint_sources: tuple[str | None, ...]  # encoder joint per link, None = fixed at rest
    rest_angles: tuple[float, ...]  # rad, per link (relative to the previous link)
    base_xy: tuple[float, float] = (0.0, 0.0)  # palm frame, m
    base_heading: float = math.pi / 2  # palm frame, rad from palm +x (palm +y = normal)
    link_radius_m: float = DEFAULT_LINK_RADIUS_M
    link_width_m: float = 2 * DEFAULT_LINK_RADIUS_M
    # per link: +1 if a positive sensor reading turns the link counter-clockwise in the palm
    # frame, -1 if clockwise (None: all +1); the sign of the joint axis in the hand's URDF
    joint_signs: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        n = len(self.link_names)
        if not (n and len(self.link_lengths) == n == len(self.joint_sources)
                == len(self.rest_angles)):
            raise MapError("finger kinematics: one name, length, joint and rest angle per link")
        if self.joint_signs is not None and (len(self.joint_signs) != n or any(
                v not in (-1.0, 1.0) for v in self.joint_signs)):
            raise MapError(f"finger kinematics: joint_signs must be {n} of +1/-1, "
                           f"got {self.joint_signs!r}")
        vals = np.asarray([*self.link_lengths, self.link_radius_m, self.link_width_m], float)
        if not np.all(np.isfinite(vals)) or np.any(vals <= 0):
            raise MapError("finger link lengths, radius and width must be finite and > 0")

    @property
    def distal(self) -> str:
        return self.link_names[-1]

    def joint_angles(self, batch: SensorBatch, last: Sequence[float] | None = None
                     ) -> np.ndarray:
        """Joint angles (rad, per link) from the newest encoder sample of this tick; links
        without a sensor keep their rest angle; a joint missing this tick keeps `last`."""
        q = np.array(self.rest_angles if last is None else last, float)
        newest = sorted(batch.encoders, key=lambda s: s.t)
        for i, joint in enumerate(self.joint_sources):
            if joint is None:
                q[i] = self.rest_angles[i]
                continue
            for sample in reversed(newest):
                if joint in sample.names:
                    v = float(np.asarray(sample.position, float)[sample.names.index(joint)])
                    if math.isfinite(v):
                        sign = 1.0 if self.joint_signs is None else self.joint_signs[i]
                        q[i] = self.rest_angles[i] + sign * v
                        break
        return q

    def deflection(self, q: np.ndarray) -> float:
        """Distal deflection from rest (rad): positive = turned counter-clockwise."""
        return float(q[-1] - self.rest_angles[-1])

    def pose(self, palm_pose, q, dims: int = 2, z: float | None = None) -> FingerPose:
        """The links in the map (world) frame: 2D (x, y) or 3D at the palm height."""
        palm = np.asarray(palm_pose, float).reshape(-1)
        q = np.asarray(q, float).reshape(-1)
        if palm.size != 4 or not np.all(np.isfinite(palm)):
            raise MapError(f"palm pose must be 4 finite numbers [x, y, z, yaw], got {palm}")
        if q.size != len(self.link_names) or not np.all(np.isfinite(q)):
            raise MapError(f"need {len(self.link_names)} finite joint angles, got {q}")
        if dims not in (2, 3):
            raise MapError(f"dims must be 2 or 3, got {dims!r}")
        yaw = palm[3]
        c, s = math.cos(yaw), math.sin(yaw)
        bx, by = self.base_xy
        origin = palm[:2] + np.array([c * bx - s * by, s * bx + c * by])
        side = -1.0 if self.deflection(q) > 0 else 1.0  # contact side: away from the turn
        heading = yaw + self.base_heading
        links = []
        for name, length, qi in zip(self.link_names, self.link_lengths, q, strict=True):
            heading += qi
            axis = np.array([math.cos(heading), math.sin(heading)])
            fwd = side * np.array([-axis[1], axis[0]])
            links.append(self._box(name, origin, axis, fwd, length, dims, palm[2] if z is None
                                   else z))
            origin = origin + axis * length
        return FingerPose(tuple(links))

    def _box(self, name, origin, axis, fwd, length, dims, z) -> Box:
        if dims == 2:
            return Box(name, origin.copy(), np.column_stack([axis, fwd]), length,
                       2 * self.link_radius_m)
        a3, f3 = np.append(axis, 0.0), np.append(fwd, 0.0)
        rot = np.column_stack([a3, f3, np.cross(a3, f3)])
        return Box(name, np.append(origin, z), rot, length, 2 * self.link_radius_m,
                   self.link_width_m)


def kinematics_for(hand: HandInfo, link_radius_m: float | None = None,
                   link_width_m: float | None = None) -> FingerKinematics:
    """The mapped finger of a hand (see module doc); MapError if no finger has two links."""
    base = hand.name.removesuffix("_stiff")
    if not hand.fingers:
        raise MapError(f"hand {hand.name!r} has no fingers")
    finger = hand.fingers[0]
    links = sorted((lk for lk in hand.links if lk.finger == finger), key=lambda lk: lk.index)
    if len(links) != 2:
        raise MapError(f"hand {hand.name!r}: the mapper needs a two-link first finger, "
                       f"{finger!r} has {len(links)}")
    prm = hand.params
    width = prm.get("link_width_m", prm.get("link_thickness_m", 2 * DEFAULT_LINK_RADIUS_M))
    radius = float(link_radius_m if link_radius_m is not None else 0.5 * float(width))
    height = float(link_width_m if link_width_m is not None
                   else prm.get("link_height_m", width))
    names = tuple(lk.name for lk in links)
    lengths = tuple(float(lk.length_m) for lk in links)
    if base == "test_finger":
        joint = hand.encoder_joints[0] if hand.encoder_joints else None
        return FingerKinematics(names, lengths, (None, joint), (0.0, 0.0),
                                link_radius_m=radius, link_width_m=height)
    enc = next((j for j in hand.encoder_joints if j.startswith(finger)), None)
    rest = (float(prm.get("proximal_rest_rad", prm.get("prox_rest_rad", 0.0))),
            float(prm.get("distal_rest_rad", prm.get("dist_rest_rad", 0.0))))
    sources = (enc or _flexure_joint(hand, names[0]), _flexure_joint(hand, names[1]))
    signs = None
    side = prm.get("finger_sides", {}).get(finger)
    if side in (-1, 1):  # SDM (grasp_nodes.core.urdf._sdm_elements): joint axis z * side
        # (closing turns the tip towards x = 0), the proximal splayed out by its rest angle
        # (rpy -side * rest), the distal bent in (rpy side * rest): palm-frame angles
        signs = (float(side), float(side))
        rest = (-side * rest[0], side * rest[1])
    return FingerKinematics(names, lengths, sources, rest, joint_signs=signs,
                            base_xy=(-0.5 * float(prm.get("palm_width_m", 0.0)), 0.0),
                            link_radius_m=radius, link_width_m=height)


def _flexure_joint(hand: HandInfo, link: str) -> str | None:
    """The flexure-sensed joint that carries `link` (named "<link>_..."), None if none."""
    return next((j for j in hand.flexure_joints if j.startswith(link + "_")), None)


def finger_pose_from_batch(batch: SensorBatch, kin: FingerKinematics, dims: int = 2,
                           last_q: Sequence[float] | None = None) -> tuple[FingerPose, np.ndarray]:
    """(FingerPose, joint angles) of one tick; MapError without a measured palm pose."""
    if batch.arm_pose is None:
        raise MapError(f"tick {batch.tick}: no measured palm pose")
    q = kin.joint_angles(batch, last_q)
    return kin.pose(batch.arm_pose, q, dims), q
