"""The fixed frames a node needs, from /tf_static (a tf2 static listener, without tf2_ros).

tf2_ros is not on the package index here, and the nodes need only fixed frames (the overhead
camera in the world), so this keeps the last transform per child frame of every /tf_static
message and chains them up to the asked-for frame. /tf_static is transient local: a node that
starts after the publisher still gets the frames.
"""

from __future__ import annotations

import threading

import numpy as np
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from grasp_nodes.nodes.robot_frames import pose_from_transform

# tf2_ros' static listener QoS: one latched message per publisher, kept deep enough that
# messages of several publishers arriving together are not dropped
STATIC_LISTENER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
MAX_CHAIN = 64  # longer parent chains are taken for a loop


class StaticFrames:
    """Fixed frames of /tf_static by child frame; `lookup(target, source)` chains parents."""

    def __init__(self, node: Node, callback_group: CallbackGroup | None = None,
                 topic: str = "/tf_static") -> None:
        self._lock = threading.Lock()
        self._frames: dict[str, tuple[str, np.ndarray]] = {}
        self.dropped = 0  # malformed transforms (not a rotation, not finite)
        node.create_subscription(TFMessage, topic, self._on_static, STATIC_LISTENER_QOS,
                                 callback_group=callback_group)

    def _on_static(self, msg: TFMessage) -> None:
        for t in msg.transforms:
            try:
                pose = pose_from_transform(t)
            except ValueError:
                self.dropped += 1
                continue
            with self._lock:
                self._frames[t.child_frame_id] = (t.header.frame_id, pose)

    def lookup(self, target: str, source: str) -> np.ndarray | None:
        """4x4 pose of frame ``source`` in frame ``target`` (``target`` an ancestor of
        ``source`` in the static tree), None while the chain is not known."""
        pose = np.eye(4)
        frame = source
        with self._lock:
            for _ in range(MAX_CHAIN):
                if frame == target:
                    return pose
                link = self._frames.get(frame)
                if link is None:
                    return None
                frame, step = link
                pose = step @ pose
        return None
