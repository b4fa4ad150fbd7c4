"""ROS messages of a robot's frames: /robot_description, /joint_states, /tf and /tf_static.

What robot_state_publisher does for a URDF, for the robot model of `grasp_nodes.core.urdf`
(no URDF parsing: the model is the one the simulator built): movable joints become /tf
transforms at their joint positions, fixed joints /tf_static. The simulator node publishes
them together with the scene's fixed frames (camera, mount, table); docs/design.md "Frames".

Frame ids carry the node's frame prefix ('left/', robot_state_publisher's `frame_prefix`),
so two robots share /tf without colliding; the URDF and the joint names stay unprefixed, as
robot_state_publisher leaves them.

QoS as in ROS 2: /robot_description and /tf_static are transient local (a late subscriber
gets the last message), depth 1 - so each /tf_static message carries every static frame.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from grasp_nodes.core.urdf import RobotModel, quaternion_xyzw

WORLD = "world"
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # tf2_ros' default


def transform_msg(parent: str, child: str, pose: np.ndarray, stamp: Time) -> TransformStamped:
    """TransformStamped parent -> child of a 4x4 pose (the child frame in the parent's)."""
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    t = msg.transform.translation
    t.x, t.y, t.z = (float(v) for v in pose[:3, 3])
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = quaternion_xyzw(pose[:3, :3])
    return msg


def pose_from_transform(msg: TransformStamped) -> np.ndarray:
    """4x4 pose of a TransformStamped's child in its parent (the inverse of transform_msg)."""
    t, q = msg.transform.translation, msg.transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    n = x * x + y * y + z * z + w * w
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"transform {msg.header.frame_id} -> {msg.child_frame_id}: "
                         "rotation is not a quaternion")
    s = 2.0 / n
    out = np.eye(4)
    out[:3, :3] = [
        [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
    ]
    out[:3, 3] = [t.x, t.y, t.z]
    if not np.all(np.isfinite(out)):
        raise ValueError(f"transform {msg.header.frame_id} -> {msg.child_frame_id} "
                         "is not finite")
    return out


class RobotState:
    """/joint_states and /tf of one robot, the messages built once and refilled per tick
    (a control tick is 10 ms: building ~20 transforms afresh cost ~2.8 ms, refilling ~0.3)."""

    def __init__(self, model: RobotModel, prefix: str = "") -> None:
        """`prefix`: put in front of every frame id (core/ros_names.frame_prefix form)."""
        self.model = model
        self.prefix = prefix
        self._moving = model.movable_joints
        self._names = [j.name for j in self._moving]
        self.joint_state = JointState(name=list(self._names))
        self.tf = TFMessage(transforms=[
            transform_msg(prefix + j.parent, prefix + j.child, np.eye(4), Time())
            for j in self._moving])

    def update(self, positions: Mapping[str, float], stamp: Time) -> None:
        """Refill both messages with ``positions`` (every movable joint, KeyError if one is
        missing) at ``stamp``."""
        q = [float(positions[n]) for n in self._names]
        self.joint_state.header.stamp = stamp
        self.joint_state.position = q
        for joint, msg, value in zip(self._moving, self.tf.transforms, q, strict=True):
            (x, y, z), (qx, qy, qz, qw) = joint.pose(value)
            msg.header.stamp = stamp
            t, r = msg.transform.translation, msg.transform.rotation
            t.x, t.y, t.z = x, y, z
            r.x, r.y, r.z, r.w = qx, qy, qz, qw

    def fixed_transforms(self, stamp: Time) -> list[TransformStamped]:
        """The robot's fixed joints as static transforms (for /tf_static)."""
        return [transform_msg(self.prefix + j.parent, self.prefix + j.child, j.transform(),
                              stamp)
                for j in self.model.joints if not j.movable]


def static_tf(transforms: Iterable[TransformStamped]) -> TFMessage:
    """One /tf_static message of ``transforms`` (the last one per child frame wins)."""
    by_child: dict[str, TransformStamped] = {}
    for t in transforms:
        by_child[t.child_frame_id] = t
    return TFMessage(transforms=list(by_child.values()))
