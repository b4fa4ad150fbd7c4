"""The robot model (URDF) of a described hand on the Cartesian arm: one source for the
simulator and for ROS (`/robot_description`, `/joint_states`, `/tf`), no simulator, no ROS.

`robot_model(description, stiff, arm)` builds links and joints from the hand's description
(`grasp_nodes.core.hand_description`, config/hands/<hand>.yaml) and the arm's geometry; the
simulator loads exactly `RobotModel.to_xml()` into pybullet (`sim_bridge.world`), the simulator
node publishes the same text, so geometry, joint axes and limits cannot disagree.

Names (stable; docs/design.md "Frames"):

* arm: links ``arm_base`` (fixed at the world origin) -> ``carriage_x`` -> ``carriage_y`` ->
  ``carriage_z`` -> ``flange``; joints ``arm_x``, ``arm_y``, ``arm_z`` (prismatic, m) and
  ``arm_yaw`` (revolute about the vertical). The flange is the palm-centre frame of
  ``SensorBatch.arm_pose``.
* every hand: fixed joint ``palm_mount`` flange -> ``palm``.
* i-HY (model ihy): per finger f: ``f_knuckle`` on ``f_preshape`` (revolute, the fourth motor,
  preshape fingers) or on the fixed ``f_mount`` (thumb); ``f_proximal`` link on the
  ``f_proximal`` pin joint; the distal flexure as the flexion joint ``f_distal_flex`` ->
  carrier link ``f_flex_mid`` -> twist joint ``f_distal_twist`` -> ``f_distal``. Stiff
  variant: ``f_distal_flex`` is one fixed joint ``f_proximal`` -> ``f_distal`` (§5.4.2).
* SDM (model sdm): per finger f: ``f_proximal`` on ``f_proximal_joint``, ``f_distal`` on
  ``f_distal_joint`` (fixed in the stiff variant).
* test finger (model test_finger): fixed ``tf_mount`` flange -> ``tf_base``, ``tf_joint``
  (fixed in the stiff variant) -> ``tf_distal``.

Forward kinematics (`forward_kinematics`, `joint_transforms`) follows the URDF rules
(origin, then the joint's motion about/along its axis), as robot_state_publisher does.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from grasp_nodes.core.errors import ConfigError, SpecError
from grasp_nodes.core.hand_description import HandDescription
from grasp_nodes.core.urdf_xml import Shape, Vec3, joint_xml, link_xml, robot_xml

ARM_JOINTS = ("arm_x", "arm_y", "arm_z", "arm_yaw")
ARM_LINKS = ("arm_base", "carriage_x", "carriage_y", "carriage_z", "flange")
ARM_BASE = "arm_base"
FLANGE = "flange"
MOVABLE = ("revolute", "prismatic", "continuous")


# ------------------------------------------------------------------------------ elements
@dataclass(frozen=True)
class Link:
    """A URDF <link> (see `urdf_xml.link_xml` for inertia and collision rules)."""

    name: str
    mass: float
    shapes: tuple[Shape, ...] = ()
    inertia: Vec3 | None = None
    com: Vec3 | None = None
    collide: bool = True

    def xml(self) -> str:
        return link_xml(self.name, self.mass, self.shapes, inertia=self.inertia, com=self.com,
                        collide=self.collide)


@dataclass(frozen=True)
class Joint:
    """A URDF <joint>: kind fixed | revolute | prismatic | continuous."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 1000.0
    velocity: float = 10.0

    @property
    def movable(self) -> bool:
        return self.kind in MOVABLE

    def xml(self) -> str:
        return joint_xml(self.name, self.kind, self.parent, self.child, xyz=self.xyz,
                         rpy=self.rpy, axis=self.axis, lower=self.lower, upper=self.upper,
                         effort=self.effort, velocity=self.velocity)

    def origin(self) -> np.ndarray:
        """4x4 transform parent link frame -> joint frame at q = 0."""
        return transform(self.xyz, rpy_matrix(self.rpy))

    def motion(self, q: float) -> np.ndarray:
        """4x4 transform of the joint's own motion by ``q`` (rad or m) about/along its axis."""
        if not self.movable:
            return np.eye(4)
        axis = np.asarray(self.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        if self.kind == "prismatic":
            return transform(axis * q, np.eye(3))
        return transform((0.0, 0.0, 0.0), axis_angle_matrix(axis, q))

    def transform(self, q: float = 0.0) -> np.ndarray:
        """4x4 transform parent link frame -> child link frame at joint position ``q``."""
        return self.origin() @ self.motion(q)

    @cached_property
    def _origin_quaternion(self) -> Quat:
        return rpy_quaternion(self.rpy)

    @cached_property
    def _unit_axis(self) -> Vec3:
        x, y, z = (float(v) for v in self.axis)
        n = math.sqrt(x * x + y * y + z * z)
        return (x / n, y / n, z / n)

    def pose(self, q: float = 0.0) -> tuple[Vec3, Quat]:
        """(translation, quaternion x, y, z, w) parent link frame -> child link frame at ``q``:
        `transform` in plain floats, cheap enough for every control tick (the /tf path)."""
        xyz, q0 = tuple(float(v) for v in self.xyz), self._origin_quaternion
        if not self.movable or q == 0.0:
            return xyz, q0
        ax, ay, az = self._unit_axis
        if self.kind == "prismatic":  # along the axis, in the rotated joint frame
            dx, dy, dz = rotate(q0, (ax * q, ay * q, az * q))
            return (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz), q0
        s, c = math.sin(q / 2.0), math.cos(q / 2.0)
        return xyz, quat_multiply(q0, (ax * s, ay * s, az * s, c))


Element = Link | Joint
Quat = tuple[float, float, float, float]  # x, y, z, w


@dataclass(frozen=True)
class ArmGeometry:
    """What the URDF needs of an arm profile (config/sim.yaml ``arms``, sim_bridge.arm)."""

    name: str
    link_masses_kg: tuple[float, float, float, float]
    lower: tuple[float, float, float, float]  # workspace x, y, z (m), yaw (rad)
    upper: tuple[float, float, float, float]
    base_z: float = 0.0


@dataclass(frozen=True)
class RobotModel:
    """Links and joints of one robot, in the order pybullet loads them."""

    name: str
    elements: tuple[Element, ...]

    @property
    def links(self) -> tuple[Link, ...]:
        return tuple(e for e in self.elements if isinstance(e, Link))

    @property
    def joints(self) -> tuple[Joint, ...]:
        return tuple(e for e in self.elements if isinstance(e, Joint))

    @property
    def movable_joints(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if j.movable)

    @property
    def root(self) -> str:
        children = {j.child for j in self.joints}
        roots = [lk.name for lk in self.links if lk.name not in children]
        if len(roots) != 1:
            raise ConfigError(f"robot {self.name}: expected one root link, got {roots}")
        return roots[0]

    def to_xml(self) -> str:
        """The URDF document (one element per line: pybullet refuses very long lines)."""
        return robot_xml(self.name, [e.xml() for e in self.elements]).replace("><", ">\n<")

    def validate(self) -> None:
        """ConfigError unless names are unique and the joints form one tree over the links."""
        links = [lk.name for lk in self.links]
        joints = [j.name for j in self.joints]
        for kind, names in (("link", links), ("joint", joints)):
            if len(set(names)) != len(names):
                dup = sorted({n for n in names if names.count(n) > 1})
                raise ConfigError(f"robot {self.name}: duplicate {kind} names {dup}")
        known = set(links)
        for j in self.joints:
            if j.parent not in known or j.child not in known:
                raise ConfigError(f"robot {self.name}: joint {j.name} joins unknown links")
        children = [j.child for j in self.joints]
        if len(set(children)) != len(children):
            raise ConfigError(f"robot {self.name}: a link has two parent joints")
        self.root  # noqa: B018 - raises unless exactly one root


# ------------------------------------------------------------------------------ rotations
def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """URDF fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, pch, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(pch), math.sin(pch),
                              math.cos(y), math.sin(y))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rpy_quaternion(rpy: Sequence[float]) -> Quat:
    """Quaternion (x, y, z, w) of URDF roll, pitch, yaw (= qz(yaw) qy(pitch) qx(roll))."""
    r, pch, y = (float(v) / 2.0 for v in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(pch), math.sin(pch),
                              math.cos(y), math.sin(y))
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product a b (rotate by b, then by a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def rotate(q: Quat, v: Sequence[float]) -> Vec3:
    """Vector ``v`` rotated by the unit quaternion ``q``."""
    x, y, z, w = q
    vx, vy, vz = v
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def transform(xyz: Iterable[float], rot: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = np.asarray(list(xyz), dtype=float)
    return out


def quaternion_xyzw(rot: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0 (Shepperd's method)."""
    m = np.asarray(rot, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = (s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s)
    arr = np.asarray(q, dtype=float)
    arr /= np.linalg.norm(arr)
    if arr[3] < 0.0:
        arr = -arr
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]))


# ------------------------------------------------------------------------------ kinematics
def joint_transforms(model: RobotModel, positions: Mapping[str, float]
                     ) -> list[tuple[Joint, np.ndarray]]:
    """(joint, parent -> child transform) of every joint; movable joints take their position
    from ``positions`` (KeyError names a missing one), fixed joints their origin."""
    out = []
    for j in model.joints:
        q = float(positions[j.name]) if j.movable else 0.0
        out.append((j, j.transform(q)))
    return out


def forward_kinematics(model: RobotModel, positions: Mapping[str, float],
                       root_pose: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """World 4x4 pose of every link frame (the root at ``root_pose``, default identity)."""
    poses = {model.root: np.eye(4) if root_pose is None else np.asarray(root_pose, float)}
    pending = joint_transforms(model, positions)
    while pending:
        rest = []
        for j, t in pending:
            if j.parent in poses:
                poses[j.child] = poses[j.parent] @ t
            else:
                rest.append((j, t))
        if len(rest) == len(pending):
            raise ConfigError(f"robot {model.name}: links {[j.child for j, _ in rest]} are not "
                              "connected to the root")
        pending = rest
    return poses


# ------------------------------------------------------------------------------ the arm
def arm_elements(arm: ArmGeometry, palm_normal: str = "horizontal") -> list[Element]:
    """Links/joints of the arm, from a massless world-fixed ``arm_base`` to ``flange``.

    ``palm_normal`` only places the (visual, non-colliding) flange disc behind the palm: at
    -y for a side-mounted hand, above the palm (+z) for an overhead one (hands/base.py).
    """
    if palm_normal not in ("horizontal", "down"):
        raise ConfigError(f"palm_normal must be 'horizontal' or 'down', got {palm_normal!r}")
    if palm_normal == "down":
        disc_xyz, disc_rpy = (0.0, 0.0, 0.05), (0.0, 0.0, 0.0)
    else:
        disc_xyz, disc_rpy = (0.0, -0.035, 0.0), (math.pi / 2, 0.0, 0.0)
    m, lo, hi, base_z = arm.link_masses_kg, arm.lower, arm.upper, arm.base_z
    grey = (0.3, 0.3, 0.35, 1.0)
    # Carriage shapes are small and do not collide: the real arm links are out of the scene.
    return [
        Link("arm_base", 0.0, (), collide=False),
        Link("carriage_x", m[0], (Shape("box", size=(0.06, 0.06, 0.06), rgba=grey),),
             collide=False),
        Link("carriage_y", m[1], (Shape("box", size=(0.05, 0.05, 0.05), rgba=grey),),
             collide=False),
        Link("carriage_z", m[2], (Shape("box", size=(0.04, 0.04, 0.04), rgba=grey),),
             collide=False),
        Link("flange", m[3], (Shape("cylinder", radius=0.03, length=0.03, xyz=disc_xyz,
                                    rpy=disc_rpy, rgba=grey),), collide=False),
        Joint("arm_x", "prismatic", "arm_base", "carriage_x", xyz=(0, 0, base_z),
              axis=(1, 0, 0), lower=lo[0], upper=hi[0], effort=1e4, velocity=10),
        Joint("arm_y", "prismatic", "carriage_x", "carriage_y", axis=(0, 1, 0),
              lower=lo[1], upper=hi[1], effort=1e4, velocity=10),
        Joint("arm_z", "prismatic", "carriage_y", "carriage_z", axis=(0, 0, 1),
              lower=lo[2] - base_z, upper=hi[2] - base_z, effort=1e4, velocity=10),
        Joint("arm_yaw", "revolute", "carriage_z", "flange", axis=(0, 0, 1),
              lower=lo[3], upper=hi[3], effort=1e4, velocity=10),
    ]


# ------------------------------------------------------------------------------ the hands
# Positions along a link (LinkInfo taxel positions, contact locations) are measured from the
# link frame's origin (its joint) along this unit axis of the URDF link frame: fingers extend
# along +y when open; the i-HY palm's taxels run across the palm from its -x edge.
DEFAULT_LINK_AXIS: Vec3 = (0.0, 1.0, 0.0)
LINK_AXES: dict[str, dict[str, Vec3]] = {"ihy": {"palm": (1.0, 0.0, 0.0)}}


def link_axis(model: str, link: str) -> Vec3:
    """Unit axis along link ``link`` of a hand of model ``model`` (see LINK_AXES)."""
    return LINK_AXES.get(model, {}).get(link, DEFAULT_LINK_AXIS)


def palm_normal(description: HandDescription) -> str:
    """"horizontal" (side mounting) or "down" (overhead), as `HandInfo.params` says."""
    return description.info(False).params["palm_normal"]


def palm_rpy_in_flange(description: HandDescription) -> Vec3:
    """Fixed rotation (URDF rpy) from the flange frame to the palm frame (hands/base.py)."""
    return (-math.pi / 2, 0.0, 0.0) if palm_normal(description) == "down" else (0.0, 0.0, 0.0)


def preshape_signs(preshape_fingers: Sequence[str]) -> dict[str, float]:
    """The first preshape finger (at +z) and the second (at -z) turn towards each other."""
    return {preshape_fingers[0]: -1.0, preshape_fingers[1]: 1.0}


def _ihy_elements(d: HandDescription, stiff: bool, parent: str) -> list[Element]:
    g = d.data["geometry"]
    w, h, t = g["palm_width"], g["palm_height"], g["palm_thickness"]
    out: list[Element] = [
        # palm link frame at the palm's -x edge so palm taxel positions run 0..palm_width;
        # turned so the palm normal points down for the overhead mounting (hands/base.py)
        Joint("palm_mount", "fixed", parent, "palm", xyz=(-w / 2, 0.0, 0.0),
              rpy=palm_rpy_in_flange(d)),
        Link("palm", g["palm_mass"], (Shape("box", size=(w, t, h), xyz=(w / 2, -t / 2, 0.0),
                                            rgba=(0.3, 0.3, 0.35, 1.0)),)),
    ]
    for f in d.fingers:
        out.extend(_ihy_finger(d, f, stiff))
    return out


def _ihy_finger(d: HandDescription, f: str, stiff: bool) -> list[Element]:
    g = d.data["geometry"]
    w = g["palm_width"]
    pre_fingers = tuple(d.data["preshape_fingers"])
    thumb, (upper, lower) = d.data["thumb"], pre_fingers
    x = g["finger_x"] if f != thumb else -g["finger_x"]
    z = {upper: g["finger_z"], lower: -g["finger_z"], thumb: 0.0}[f]
    base = (x + w / 2, 0.0, z)  # in the palm link frame (origin at the palm's -x edge)
    # thumb frame turned by pi about the palm normal so that it, too, closes towards -x
    rpy = (0.0, math.pi, 0.0) if f == thumb else (0.0, 0.0, 0.0)
    fw, ft = g["finger_width"], g["finger_thickness"]
    lp, lf, ftk = g["proximal_length"], g["flexure_length"], g["flexure_thickness"]
    l_tip = g["distal_length"] - g["flexure_length"]
    grey, pad = (0.75, 0.75, 0.7, 1.0), (0.2, 0.2, 0.2, 1.0)
    knuckle = Shape("box", size=(0.012, 0.006, fw), xyz=(0.0, -0.003, 0.0), rgba=grey)
    out: list[Element] = []
    if f in pre_fingers:
        pmin, pmax = d.data["preshape"]["min"], d.data["preshape"]["max"]
        sign = preshape_signs(pre_fingers)[f]
        lo, hi = sorted((sign * pmin, sign * pmax))
        out.append(Joint(f"{f}_preshape", "revolute", "palm", f"{f}_knuckle", xyz=base, rpy=rpy,
                         axis=(0.0, 1.0, 0.0), lower=lo, upper=hi))
    else:
        out.append(Joint(f"{f}_mount", "fixed", "palm", f"{f}_knuckle", xyz=base, rpy=rpy))
    out.append(Link(f"{f}_knuckle", g["knuckle_mass"], (knuckle,), collide=False))
    # proximal pin joint; the open stop (q = 0) tilts the finger outward by open_splay
    out.append(Joint(f"{f}_proximal", "revolute", f"{f}_knuckle", f"{f}_proximal",
                     xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, -g["open_splay"]),
                     axis=(0.0, 0.0, 1.0), lower=0.0, upper=g["proximal_max"]))
    out.append(Link(f"{f}_proximal", g["proximal_mass"], (
        Shape("box", size=(ft, lp, fw), xyz=(0.0, lp / 2, 0.0), rgba=grey),
        Shape("box", size=(ftk, lf / 2, fw * 0.9), xyz=(0.0, lp + lf / 4, 0.0), rgba=pad),
    )))
    flex_origin = (0.0, lp + lf / 2, 0.0)
    tip = Shape("box", size=(ft, l_tip, fw), xyz=(0.0, lf / 2 + l_tip / 2, 0.0), rgba=grey)
    distal_shapes = (Shape("box", size=(ftk, lf / 2, fw * 0.9), xyz=(0.0, lf / 4, 0.0),
                           rgba=pad), tip)
    if stiff:
        # rigid block across the distal joint (§5.4.2, Fig. 5.7): one fixed joint
        out.append(Joint(f"{f}_distal_flex", "fixed", f"{f}_proximal", f"{f}_distal",
                         xyz=flex_origin))
    else:
        # flexure = flexion joint -> tiny carrier -> twist joint (its softest modes, §3.3)
        tiny = Shape("box", size=(0.004, 0.004, 0.004))
        out.append(Joint(f"{f}_distal_flex", "revolute", f"{f}_proximal", f"{f}_flex_mid",
                         xyz=flex_origin, axis=(0.0, 0.0, 1.0), lower=g["distal_min"],
                         upper=g["distal_max"]))
        out.append(Link(f"{f}_flex_mid", 0.002, (tiny,), collide=False))
        out.append(Joint(f"{f}_distal_twist", "revolute", f"{f}_flex_mid", f"{f}_distal",
                         axis=(0.0, 1.0, 0.0), lower=-g["twist_limit"], upper=g["twist_limit"]))
    # the inertia of the distal link is that of its fingertip block
    out.append(Link(f"{f}_distal", g["distal_mass"], distal_shapes,
                    inertia=tip.inertia(g["distal_mass"]), com=tip.xyz))
    return out


def _sdm_elements(d: HandDescription, stiff: bool, parent: str) -> list[Element]:
    k = d.mechanics
    w, dz = k["palm_width_m"], k["finger_spacing_z_m"] / 2
    t, h = k["link_thickness_m"], k["link_height_m"]
    l1, l2 = k["proximal_length_m"], k["distal_length_m"]
    palm = Shape("box", size=(w + 2 * t, 0.02, 2 * dz + h + 0.01), xyz=(0, -0.01, 0),
                 rgba=(0.2, 0.2, 0.2, 1.0))
    out: list[Element] = [Link("palm", k["palm_mass_kg"], (palm,)),
                          Joint("palm_mount", "fixed", parent, "palm")]
    sides = d.data["finger_sides"]
    for i, f in enumerate(d.fingers):
        side = float(sides[f])  # x side of the palm
        z = dz if i % 2 == 0 else -dz
        axis = (0.0, 0.0, side)  # closing = rotating the tip towards x = 0
        prox = Shape("box", size=(t, l1, h), xyz=(0, l1 / 2, 0), rgba=(0.85, 0.5, 0.2, 1))
        dist = Shape("box", size=(t, l2, h), xyz=(0, l2 / 2, 0), rgba=(0.9, 0.6, 0.3, 1))
        out.append(Link(f"{f}_proximal", k["proximal_mass_kg"], (prox,)))
        out.append(Link(f"{f}_distal", k["distal_mass_kg"], (dist,)))
        # rest: proximal splayed outwards by proximal_rest, distal bent inwards by distal_rest
        out.append(Joint(
            f"{f}_proximal_joint", "revolute", "palm", f"{f}_proximal",
            xyz=(side * w / 2, 0.0, z), rpy=(0, 0, -side * k["proximal_rest_rad"]), axis=axis,
            lower=-k["proximal_backbend_rad"], upper=k["proximal_range_rad"], effort=100,
            velocity=50))
        distal_rpy = (0, 0, side * k["distal_rest_rad"])
        if stiff:
            out.append(Joint(f"{f}_distal_joint", "fixed", f"{f}_proximal", f"{f}_distal",
                             xyz=(0, l1, 0), rpy=distal_rpy))
        else:
            out.append(Joint(
                f"{f}_distal_joint", "revolute", f"{f}_proximal", f"{f}_distal",
                xyz=(0, l1, 0), rpy=distal_rpy, axis=axis, lower=-k["distal_backbend_rad"],
                upper=k["distal_range_rad"], effort=100, velocity=50))
    return out


def _test_finger_elements(d: HandDescription, stiff: bool, parent: str) -> list[Element]:
    k, f = d.mechanics, d.fingers[0]
    l0, l1, w = k["base_length_m"], k["distal_length_m"], k["link_width_m"]
    base = Shape("box", size=(w, l0, w), xyz=(0, l0 / 2, 0), rgba=(0.2, 0.4, 0.8, 1))
    tip = Shape("box", size=(w, l1, w), xyz=(0, l1 / 2, 0), rgba=(0.3, 0.5, 0.9, 1))
    b, dl, j = f"{f}_base", f"{f}_distal", f"{f}_joint"
    out: list[Element] = [Link(b, k["link_mass_kg"], (base,)),
                          Link(dl, k["link_mass_kg"], (tip,)),
                          Joint(f"{f}_mount", "fixed", parent, b)]
    if stiff:
        out.append(Joint(j, "fixed", b, dl, xyz=(0, l0, 0)))
    else:
        r = k["joint_range_rad"]
        out.append(Joint(j, "revolute", b, dl, xyz=(0, l0, 0), axis=(0, 0, 1), lower=-r,
                         upper=r, effort=100, velocity=50))
    return out


_HAND_ELEMENTS = {"ihy": _ihy_elements, "sdm": _sdm_elements,
                  "test_finger": _test_finger_elements}


def hand_elements(description: HandDescription, stiff: bool = False,
                  parent: str = FLANGE) -> list[Element]:
    """Links/joints of a described hand, rooted at a fixed joint to link ``parent``."""
    build = _HAND_ELEMENTS.get(description.model)
    if build is None:
        raise SpecError(f"hand {description.name}: no URDF rules for model "
                        f"{description.model!r} (known: {sorted(_HAND_ELEMENTS)})")
    return build(description, bool(stiff), parent)


def robot_model(description: HandDescription, stiff: bool, arm: ArmGeometry,
                name: str | None = None) -> RobotModel:
    """The hand on the arm as one robot (the multibody the simulator loads)."""
    hand = description.name + ("_stiff" if stiff else "")
    model = RobotModel(name or f"{hand}_on_{arm.name}", tuple(
        [*arm_elements(arm, palm_normal(description)),
         *hand_elements(description, stiff, FLANGE)]))
    model.validate()
    return model

