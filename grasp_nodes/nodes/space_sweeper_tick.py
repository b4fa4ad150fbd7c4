"""Per-tick work of the space_sweeper node, shared by the node and `grasp bag reprocess`
(grasp_nodes.experiments.reprocess): the same pairing of a tick with its ContactState, the
same finger pose, the same map update, the same snapshot message. ROS message types only: no
node, no executor.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from grasp_interfaces.msg import ContactState, LinkContact, MapSnapshot

from grasp_nodes.core.space_sweeper import SpaceSweeper
from grasp_nodes.core.space_sweeper.finger_state import finger_pose_from_batch


def point_msg(v) -> Point:
    """A geometry_msgs Point from a 2- or 3-vector (z = 0 for a planar map)."""
    v = [float(x) for x in v] + [0.0] * (3 - len(v))
    return Point(x=v[0], y=v[1], z=v[2])


def ready_ticks(batches: dict, contacts: dict, wait_ticks: int) -> list[tuple[object, object]]:
    """Pop the assembled ticks that can be mapped now, oldest first, with their ContactState
    (None once `wait_ticks` newer ticks came without it); stale ContactStates are dropped."""
    newest = max([*batches, *contacts], default=-1)
    out = []
    for tick in sorted(batches):
        contact = contacts.pop(tick, None)
        if contact is None and newest - tick < wait_ticks:
            break
        out.append((batches.pop(tick), contact))
    for tick in [k for k in contacts if k < newest - 10 * max(wait_ticks, 1)]:
        del contacts[tick]
    return out


def map_tick(sweeper: SpaceSweeper, kin, dims: int, q, batch, contact: ContactState | None,
             angles: list[tuple[float, object]]):
    """Map one tick (Alg. 1: sweep, a distal onset opens a contact set); the new joint angles.

    `angles` are recent calibrated (t, JointSample) from /hand/joint_angles; those of this tick
    are preferred over the encoders. Raises GraspNodesError (map unchanged) if unmappable."""
    cal = [s for t, s in angles if abs(t - batch.t) <= 0.0101]
    if cal:
        batch.encoders = [*batch.encoders, *cal]
    pose, q = finger_pose_from_batch(batch, kin, dims, q)
    onset = contact is not None and any(
        lc.link_name == kin.distal and lc.in_contact
        and lc.event == LinkContact.EVENT_ONSET for lc in contact.links)
    sweeper.update(pose, {kin.distal: True} if onset else False)
    return q


def snapshot_msg(sw: SpaceSweeper, frame_id: str, stamp) -> MapSnapshot:
    """/map/snapshot of the current map (leaves, counts, open contact sets)."""
    centres, sizes, states = sw.leaves()
    msg = MapSnapshot()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.dims = sw.dims
    msg.volume_min, msg.volume_max = point_msg(sw.tree.volume_min), point_msg(sw.tree.volume_max)
    msg.min_node_size_m = float(sw.min_node_size)
    msg.n_nodes = len(states)
    c3 = np.zeros((len(states), 3), np.float32)
    c3[:, : sw.dims] = centres
    msg.centers = c3.ravel().tolist()
    msg.sizes = sizes.astype(np.float32).tolist()
    msg.states = states.astype(np.uint8).tobytes()
    msg.count_per_state = [int(v) for v in sw.counts()]
    msg.open_contact_sets = sum(s.status == "open" for s in sw.contact_sets())
    return msg
