"""URDF XML of links and joints, with the inertias of simple solids (no simulator, no ROS).

The elements `grasp_nodes.core.urdf` builds a hand + arm robot from; the simulator loads that
robot (`sim_bridge.world`) and the ROS graph publishes it (`/robot_description`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


def _f(v: Sequence[float]) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def box_inertia(mass: float, size: Vec3) -> Vec3:
    """Principal inertias (kg m^2) of a solid box with edge lengths ``size``."""
    x, y, z = size
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def cylinder_inertia(mass: float, radius: float, length: float) -> Vec3:
    """Principal inertias of a solid cylinder whose axis is local z."""
    side = mass * (3 * radius * radius + length * length) / 12
    return (side, side, mass * radius * radius / 2)


def capsule_inertia(mass: float, radius: float, length: float) -> Vec3:
    """Principal inertias of a capsule (cylinder ``length`` + two hemispheres), axis local z."""
    r, h = radius, length
    v_cyl = 3.141592653589793 * r * r * h
    v_hem = 2.0 / 3.0 * 3.141592653589793 * r**3
    m_cyl = mass * v_cyl / (v_cyl + 2 * v_hem)
    m_hem = mass * v_hem / (v_cyl + 2 * v_hem)
    axial = m_cyl * r * r / 2 + 2 * (2 / 5) * m_hem * r * r
    # each hemisphere: own inertia about its centroid + parallel axis to the capsule centre
    hem_side = (83 / 320) * m_hem * r * r + m_hem * (h / 2 + 3 * r / 8) ** 2
    side = m_cyl * (3 * r * r + h * h) / 12 + 2 * hem_side
    return (side, side, axial)


@dataclass(frozen=True)
class Shape:
    """A collision+visual primitive: kind 'box' (size) | 'cylinder'/'capsule' (radius, length)."""

    kind: str
    size: Vec3 = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)

    def geometry_xml(self) -> str:
        if self.kind == "box":
            return f'<box size="{_f(self.size)}"/>'
        if self.kind in ("cylinder", "capsule"):
            return f'<{self.kind} radius="{self.radius:.9g}" length="{self.length:.9g}"/>'
        raise ValueError(f"unknown shape kind {self.kind!r}")

    def inertia(self, mass: float) -> Vec3:
        if self.kind == "box":
            return box_inertia(mass, self.size)
        if self.kind == "cylinder":
            return cylinder_inertia(mass, self.radius, self.length)
        return capsule_inertia(mass, self.radius, self.length)


def link_xml(
    name: str,
    mass: float,
    shapes: Sequence[Shape] = (),
    inertia: Vec3 | None = None,
    com: Vec3 | None = None,
    collide: bool = True,
) -> str:
    """A <link>; inertia defaults to the first shape's (about its centre, in its frame).

    For principal inertias of a rotated shape pass ``inertia`` explicitly; the inertial frame
    takes the first shape's origin and rotation.
    """
    if mass <= 0.0:  # static/base link: explicit zero mass (pybullet would default to 1 kg)
        inertial = ('<inertial><mass value="0"/>'
                    '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>')
    else:
        first = shapes[0] if shapes else Shape("box", size=(0.01, 0.01, 0.01))
        ixx, iyy, izz = inertia or first.inertia(mass)
        xyz = com or first.xyz
        inertial = (
            f'<inertial><origin xyz="{_f(xyz)}" rpy="{_f(first.rpy)}"/><mass value="{mass:.9g}"/>'
            f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>'
            "</inertial>"
        )
    parts = [f'<link name="{name}">', inertial]
    for k, s in enumerate(shapes):
        origin = f'<origin xyz="{_f(s.xyz)}" rpy="{_f(s.rpy)}"/>'
        # one material name per colour: URDF materials are global by name (urdfdom, RViz),
        # so two visuals of a link sharing a name would both take the first one's colour
        material = f"{name}_m" if k == 0 else f"{name}_m{k}"
        parts.append(
            f"<visual>{origin}<geometry>{s.geometry_xml()}</geometry>"
            f'<material name="{material}"><color rgba="{_f(s.rgba)}"/></material></visual>'
        )
        if collide:
            parts.append(f"<collision>{origin}<geometry>{s.geometry_xml()}</geometry></collision>")
    parts.append("</link>")
    return "".join(parts)


def joint_xml(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: Vec3 = (0.0, 0.0, 0.0),
    rpy: Vec3 = (0.0, 0.0, 0.0),
    axis: Vec3 = (0.0, 0.0, 1.0),
    lower: float = 0.0,
    upper: float = 0.0,
    effort: float = 1000.0,
    velocity: float = 10.0,
    damping: float = 0.0,
) -> str:
    """A <joint> of kind fixed | revolute | prismatic | continuous."""
    s = (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_f(xyz)}" rpy="{_f(rpy)}"/>'
    )
    if kind != "fixed":
        s += f'<axis xyz="{_f(axis)}"/>'
        s += f'<dynamics damping="{damping:.9g}" friction="0"/>'
    if kind in ("revolute", "prismatic"):
        s += (
            f'<limit lower="{lower:.9g}" upper="{upper:.9g}" effort="{effort:.9g}"'
            f' velocity="{velocity:.9g}"/>'
        )
    return s + "</joint>"


def robot_xml(name: str, parts: Sequence[str]) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"
