"""The object estimate (thesis §5.4.1: centroid + major axis of the segmented blob) as ROS
messages: grasp_interfaces/ObjectEstimate in and out, and the estimate as a TF frame.

A skill started from perception (or from a caller's estimate) publishes what it believed on
`perception/object_estimate` and as the frame `<prefix>object_estimate` under `<prefix>world`
on /tf, so RViz / Foxglove show where the skill aimed next to where the object is.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from grasp_interfaces.msg import ObjectEstimate as ObjectEstimateMsg

from grasp_nodes.core.errors import SkillError
from grasp_nodes.core.perception import ObjectEstimate
from grasp_nodes.core.urdf import rpy_matrix, transform
from grasp_nodes.nodes.robot_frames import transform_msg

ESTIMATE_FRAME = "object_estimate"


def estimate_from_msg(msg: ObjectEstimateMsg) -> ObjectEstimate:
    """The core estimate of a request's ObjectEstimate; SkillError if it is not one (centroid
    and yaw not finite, axis lengths not finite and >= 0, height neither NaN nor >= 0)."""
    values = (msg.centroid.x, msg.centroid.y, msg.major_axis_yaw_rad)
    if not all(math.isfinite(v) for v in values):
        raise SkillError(f"object estimate must be finite, got centroid ({msg.centroid.x}, "
                         f"{msg.centroid.y}) yaw {msg.major_axis_yaw_rad}")
    lengths = (msg.major_axis_length_m, msg.minor_axis_length_m)
    if not all(math.isfinite(v) and v >= 0.0 for v in lengths):
        raise SkillError(f"object estimate axis lengths must be finite and >= 0, got {lengths}")
    if not (math.isnan(msg.height_m) or (math.isfinite(msg.height_m) and msg.height_m >= 0.0)):
        raise SkillError(f"object estimate height must be NaN (unknown) or >= 0, got "
                         f"{msg.height_m}")
    return ObjectEstimate(centroid_xy=(msg.centroid.x, msg.centroid.y),
                          major_axis_yaw=msg.major_axis_yaw_rad,
                          major_axis_length_m=msg.major_axis_length_m,
                          minor_axis_length_m=msg.minor_axis_length_m,
                          height_m=msg.height_m)


def estimate_msg(est: ObjectEstimate, frame_id: str, stamp: Time) -> ObjectEstimateMsg:
    """The estimate as an ObjectEstimate message in `frame_id` (the world frame)."""
    msg = ObjectEstimateMsg()
    msg.header.frame_id, msg.header.stamp = frame_id, stamp
    msg.centroid.x, msg.centroid.y = (float(v) for v in est.centroid_xy)
    msg.centroid.z = _centre_z(est)
    msg.major_axis_yaw_rad = float(est.major_axis_yaw)
    msg.major_axis_length_m = float(est.major_axis_length_m)
    msg.minor_axis_length_m = float(est.minor_axis_length_m)
    msg.height_m = float(est.height_m)
    return msg


def estimate_transform(est: ObjectEstimate, parent: str, child: str,
                       stamp: Time) -> TransformStamped:
    """The estimate as a frame: origin at the centroid (half the height up, on the table if
    the height is unknown), x along the major axis, z up."""
    pose = transform((*est.centroid_xy, _centre_z(est)), rpy_matrix((0.0, 0.0, est.major_axis_yaw)))
    return transform_msg(parent, child, pose, stamp)


def _centre_z(est: ObjectEstimate) -> float:
    return 0.5 * float(est.height_m) if math.isfinite(est.height_m) else 0.0
