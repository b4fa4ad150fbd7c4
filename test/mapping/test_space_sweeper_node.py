"""space_sweeper node (own process, launch API): snapshot before data, mapping from the topics,
reset / set_target_volume / save / load services, bad input keeps the map."""

from __future__ import annotations

import math

import launch_fixtures
import numpy as np
import pytest
from geometry_msgs.msg import Point, PoseStamped
from grasp_interfaces.msg import ContactState, LinkContact, MapSnapshot, SimTick
from grasp_interfaces.srv import MapFile, SetTargetVolume
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from grasp_nodes.launch import GraphSpec, NodeSpec
from grasp_nodes.ros_conversions import to_time

pytestmark = pytest.mark.integration

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe
start_graph = launch_fixtures.start_graph

CONFIG = launch_fixtures.TEST_DIR.parent / "config" / "space_sweeper.yaml"
NODE = "/space_sweeper"
PERIOD = 0.01


def graph(maps_dir) -> GraphSpec:
    return GraphSpec(nodes=(NodeSpec(
        "space_sweeper", "grasp_nodes.nodes.space_sweeper_node:main", param_files=(CONFIG,),
        parameters={"publish_rate_hz": 5.0, "min_node_size": 0.004, "maps_dir": str(maps_dir)},
        wait_topics=("/map/snapshot",),
        wait_services=("~/reset", "~/set_target_volume", "~/save_map", "~/load_map")),))


def _snapshot(probe) -> MapSnapshot:
    msg = probe.wait_for_message(MapSnapshot, "/map/snapshot", 30.0)
    assert msg is not None, "no /map/snapshot"
    return msg


def _feed(probe, n_ticks: int) -> None:
    """Play the simulator and the detector: the test finger sweeps in +x at y = -0.05 through
    the volume; one contact onset on the distal link at tick 10."""
    node = probe.node
    qos = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {"enc": node.create_publisher(JointState, "/hand/joint_states", qos),
            "pose": node.create_publisher(PoseStamped, "/arm/pose", qos),
            "tick": node.create_publisher(SimTick, "/sim/tick", qos),
            "contacts": node.create_publisher(ContactState, "/contacts", qos)}
    assert probe.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()),
                            10.0)
    for k in range(1, n_ticks + 1):
        t = k * PERIOD
        defl = math.radians(20.0) if k >= 10 else 0.0
        js = JointState(name=["tf_joint"], position=[defl])
        js.header.stamp = to_time(t)
        pubs["enc"].publish(js)
        ps = PoseStamped()
        ps.header.stamp = to_time(t)
        ps.pose.position.x, ps.pose.position.y = -0.08 + 0.004 * k, -0.12
        ps.pose.orientation.w = 1.0
        pubs["pose"].publish(ps)
        tick = SimTick(tick=k, sim_time_s=t, period_s=PERIOD, lockstep=True,
                       topics=["/hand/joint_states", "/arm/pose"], message_counts=[1, 1])
        tick.header.stamp = to_time(t)
        pubs["tick"].publish(tick)
        cs = ContactState(tick=k)
        cs.links = [LinkContact(link_name="tf_distal", in_contact=k >= 10,
                                event=LinkContact.EVENT_ONSET if k == 10 else 0)]
        pubs["contacts"].publish(cs)
        probe.spin_until(lambda: False, 0.005)


def _ok(probe, srv, name, req):
    resp = probe.call(srv, NODE + name, req, 10.0)
    assert resp is not None, f"{name} did not answer"
    return resp


def _volume(lo, hi, size=0.0) -> SetTargetVolume.Request:
    return SetTargetVolume.Request(volume_min=Point(x=lo[0], y=lo[1], z=0.0),
                                   volume_max=Point(x=hi[0], y=hi[1], z=0.1),
                                   min_node_size_m=size)


def test_node_maps_and_services(start_graph, ros_probe, tmp_path):
    start_graph(graph(tmp_path))
    probe = ros_probe
    first = _snapshot(probe)  # published before any data
    assert first.dims == 2 and list(first.count_per_state) == [1, 0, 0, 0]
    _feed(probe, 40)

    def mapped():
        s = _snapshot(probe)
        return s.count_per_state[1] > 0 and s.count_per_state[2] + s.count_per_state[3] > 0

    assert probe.spin_until(mapped, 30.0), "the finger sweep did not reach the map"
    snap = _snapshot(probe)
    states = np.frombuffer(bytes(snap.states), np.uint8)
    assert len(states) == snap.n_nodes == len(snap.sizes) == len(snap.centers) // 3
    saved = tuple(snap.count_per_state)

    path = tmp_path / "m.npz"
    assert _ok(probe, MapFile, "/save_map", MapFile.Request(path=path.name)).success
    # bad input is refused, the map stays
    for req in (_volume([0.0, 0.0], [0.0, 0.1]), _volume([0.1, 0.0], [0.0, 0.1]),
                _volume([float("nan"), 0.0], [0.1, 0.1]), _volume([0, 0], [0.1, 0.1], -1.0)):
        resp = _ok(probe, SetTargetVolume, "/set_target_volume", req)
        assert not resp.success and resp.message
    bad = tmp_path / "bad.npz"
    bad.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    for p in (bad, tmp_path / "missing.npz"):
        resp = _ok(probe, MapFile, "/load_map", MapFile.Request(path=p.name))
        assert not resp.success and "load failed" in resp.message
    assert tuple(_snapshot(probe).count_per_state) == saved

    assert _ok(probe, Trigger, "/reset", Trigger.Request()).success
    assert probe.spin_until(lambda: tuple(_snapshot(probe).count_per_state) == (1, 0, 0, 0), 5)
    assert _ok(probe, MapFile, "/load_map", MapFile.Request(path=path.name)).success
    assert probe.spin_until(lambda: tuple(_snapshot(probe).count_per_state) == saved, 5)

    resp = _ok(probe, SetTargetVolume, "/set_target_volume",
               _volume([-0.05, -0.05], [0.05, 0.05], 0.002))
    assert resp.success
    s = _snapshot(probe)
    assert probe.spin_until(lambda: abs(_snapshot(probe).min_node_size_m - 0.002) < 1e-12, 5)
    s = _snapshot(probe)
    assert abs(s.volume_max.x - 0.05) < 1e-9 and tuple(s.count_per_state) == (1, 0, 0, 0)
