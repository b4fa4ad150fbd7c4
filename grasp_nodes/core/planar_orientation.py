"""The yaw of a requested orientation quaternion, after checking it is one the arm can take.

Requests carry a geometry_msgs/Quaternion (a skill target, an object pose), but the arm is
x, y, z + yaw (sim_bridge/arm.py) and object specs carry only a yaw. A quaternion that is not
finite, not of unit norm (the zero quaternion is no rotation at all) or tilted away from
vertical cannot be honoured: it is refused with the reason instead of silently becoming some
yaw.
"""

from __future__ import annotations

import math

from grasp_nodes.core.errors import CommandError

NORM_TOLERANCE = 0.01  # |‖q‖ - 1|: clients normalise; 1 % admits hand-typed 4-digit values
MAX_TILT_RAD = 0.01  # tilt of the rotated z axis: rounding only, the arm has no roll/pitch


def planar_yaw(x: float, y: float, z: float, w: float, what: str) -> float:
    """Yaw (rad, about world z) of the rotation (x, y, z, w); CommandError if it is not a
    finite unit quaternion rotating about z only."""
    q = (x, y, z, w)
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in q):
        raise CommandError(f"{what}: quaternion {q} must be finite")
    norm = math.sqrt(sum(v * v for v in q))
    if abs(norm - 1.0) > NORM_TOLERANCE:
        raise CommandError(f"{what}: quaternion {q} has norm {norm:.4g}, not 1 (an orientation "
                           "is a unit quaternion; identity is w = 1)")
    x, y, z, w = (v / norm for v in q)
    tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
    if tilt > MAX_TILT_RAD:
        raise CommandError(f"{what}: orientation tilts {math.degrees(tilt):.1f} deg from "
                           "vertical; only a rotation about z (yaw) can be reached")
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
