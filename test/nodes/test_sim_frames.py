"""The simulator node's robot and frames (issue #14 parts 3-4): /robot_description,
/joint_states, /tf + /tf_static, /mount/wrench_stamped, CameraInfo without the pose hack.

The sim_bridge node runs in this process (so the test can read its pybullet world) on the
session domain; a probe node subscribes like any ROS client and drives a few lockstep ticks
of a closing i-HY hand over the tape roll on the F/T mount. Every URDF link's pose composed
from /tf_static + /tf is compared with the simulator's link frame at the same tick.
"""

from __future__ import annotations

import io
import math

import launch_fixtures
import numpy as np
import pybullet as p
import pytest
import yourdfpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from grasp_interfaces.msg import SimTick, WrenchBatch
from grasp_interfaces.srv import LoadScene
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from grasp_nodes import ros_conversions as rc
from grasp_nodes.core.hand_port import ArmCmd, ControlCmd, HandCmd
from grasp_nodes.core.pinhole import STRAIGHT_DOWN_ROTATION
from grasp_nodes.nodes.robot_frames import LATCHED_QOS, TF_QOS, pose_from_transform
from grasp_nodes.nodes.static_frames import STATIC_LISTENER_QOS
from sim_bridge.node import SimBridgeNode

ros_domain = launch_fixtures.ros_domain
ros_probe = launch_fixtures.ros_probe

pytestmark = pytest.mark.integration
TICKS = 25  # closing ticks: the fingers move, the flexures bend on the roll
WAIT_S = 30.0


class Frames:
    """What a ROS client of the simulator sees, collected by the probe node."""

    def __init__(self, probe) -> None:
        node = probe.node
        self.static: dict[str, object] = {}
        self.tf: dict[int, dict[str, object]] = {}  # stamp (ns) -> child -> transform
        self.description: list[String] = []
        self.joints: dict[int, JointState] = {}
        self.ticks: list[SimTick] = []
        self.wrench: dict[int, WrenchStamped] = {}
        self.batches: list[WrenchBatch] = []
        self.camera_info: list[CameraInfo] = []
        node.create_subscription(TFMessage, "/tf_static", self._on_static, STATIC_LISTENER_QOS)
        node.create_subscription(TFMessage, "/tf", self._on_tf, TF_QOS)
        node.create_subscription(String, "/robot_description", self.description.append,
                                 LATCHED_QOS)
        node.create_subscription(JointState, "/joint_states",
                                 lambda m: self.joints.__setitem__(_ns(m.header.stamp), m), 100)
        node.create_subscription(SimTick, "/sim/tick", self.ticks.append, 100)
        node.create_subscription(WrenchStamped, "/mount/wrench_stamped",
                                 lambda m: self.wrench.__setitem__(_ns(m.header.stamp), m), 100)
        node.create_subscription(WrenchBatch, "/mount/wrench", self.batches.append, 100)
        node.create_subscription(CameraInfo, "/camera/overhead/camera_info",
                                 self.camera_info.append, 10)

    def _on_static(self, msg: TFMessage) -> None:
        for t in msg.transforms:
            self.static[t.child_frame_id] = t

    def _on_tf(self, msg: TFMessage) -> None:
        for t in msg.transforms:
            self.tf.setdefault(_ns(t.header.stamp), {})[t.child_frame_id] = t

    def world_pose(self, frame: str, stamp_ns: int) -> np.ndarray:
        """Pose of ``frame`` in world, chained through /tf (at the stamp) and /tf_static."""
        pose = np.eye(4)
        dynamic = self.tf[stamp_ns]
        for _ in range(64):
            if frame == "world":
                return pose
            t = dynamic.get(frame) or self.static.get(frame)
            assert t is not None, f"no transform to {frame}"
            pose = pose_from_transform(t) @ pose
            frame = t.header.frame_id
        raise AssertionError("transform loop")


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _sim_link_frames(world) -> dict[str, np.ndarray]:
    kw = {"physicsClientId": world.client}
    out = {}
    for j in range(p.getNumJoints(world.body, **kw)):
        name = p.getJointInfo(world.body, j, **kw)[12].decode()
        st = p.getLinkState(world.body, j, computeForwardKinematics=True, **kw)
        pose = np.eye(4)
        pose[:3, :3] = np.asarray(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        pose[:3, 3] = st[4]
        out[name] = pose
    pos, _orn = p.getBasePositionAndOrientation(world.body, **kw)
    base = np.eye(4)
    base[:3, 3] = pos
    out[world.robot.root] = base
    return out


def _start(probe, tf_arm_pose: str, wrench_decimation: int = 1,
           arm_z: float = 0.16, hand: str = "ihy", obj: str = "tape_roll") -> SimBridgeNode:
    sim = SimBridgeNode(context=probe.context, parameter_overrides=[
        Parameter("hand", value=hand), Parameter("object", value=obj),
        Parameter("mount", value="fixed"), Parameter("arm_start", value=[0.01, 0.0, arm_z, 0.3]),
        Parameter("tf_arm_pose", value=tf_arm_pose),
        Parameter("wrench_stamped_decimation", value=wrench_decimation)])
    probe.executor.add_node(sim)
    return sim


def _run_ticks(probe, sim: SimBridgeNode, frames: Frames, n: int,
               close: HandCmd | None = None) -> SimTick:
    """Answer n lockstep ticks with a closing hand (`close`, default: the i-HY's tendons to
    30 mm); returns the tick the simulator waits at."""
    pub = probe.node.create_publisher(type(rc.command_msg(ControlCmd(tick=0), 0.0)),
                                      "/control/command", 10)
    fingers = sim.world.hand.info().fingers
    if close is None:
        close = HandCmd(mode="position", setpoints={f"{f}_tendon": 0.03 for f in fingers})
    for k in range(n):
        assert probe.spin_until(lambda k=k: any(t.tick == k for t in frames.ticks), WAIT_S)
        tick = next(t for t in frames.ticks if t.tick == k)
        cmd = ControlCmd(tick=k, arm=ArmCmd(mode="hold"), hand=close)
        pub.publish(rc.command_msg(cmd, tick.sim_time_s, tick.epoch, tick.epoch_start.sec))
    assert probe.spin_until(lambda: any(t.tick == n for t in frames.ticks), WAIT_S)
    last = next(t for t in frames.ticks if t.tick == n)
    stamp = _ns(last.header.stamp)
    assert probe.spin_until(lambda: stamp in frames.tf and stamp in frames.joints, WAIT_S)
    return last


@pytest.fixture
def closed(ros_probe):
    frames = Frames(ros_probe)
    sim = _start(ros_probe, "true", wrench_decimation=3)
    try:
        last = _run_ticks(ros_probe, sim, frames, TICKS)
        yield ros_probe, sim, frames, last
    finally:
        ros_probe.executor.remove_node(sim)
        sim.destroy_node()


def test_every_urdf_link_has_a_transform_matching_the_simulator(closed):
    _probe, sim, frames, last = closed
    stamp = _ns(last.header.stamp)
    sim_frames = _sim_link_frames(sim.world)
    assert set(sim_frames) == {lk.name for lk in sim.world.robot.links}
    worst_mm, worst_rot = 0.0, 0.0
    for link, truth in sim_frames.items():
        pose = frames.world_pose(link, stamp)
        worst_mm = max(worst_mm, 1e3 * float(np.linalg.norm(pose[:3, 3] - truth[:3, 3])))
        worst_rot = max(worst_rot, float(np.abs(pose[:3, :3] - truth[:3, :3]).max()))
    assert worst_mm < 1.0, f"worst link position error {worst_mm:.3f} mm"
    assert worst_rot < 1e-3
    # the flexures really moved: the comparison is not of an open hand at its zero pose
    js = frames.joints[stamp]
    q = dict(zip(js.name, js.position, strict=True))
    assert max(abs(q[f"{f}_proximal"]) for f in ("f0", "f1", "f2")) > 0.05


@pytest.mark.parametrize(("hand", "close"), [
    ("sdm", HandCmd(mode="tension", setpoints={"tendon": 6.0})),  # the one SDM tendon
    ("test_finger", HandCmd()),  # passive: no actuator
])
def test_the_other_hands_links_have_their_transforms_too(ros_probe, hand, close):
    """The Show item for every described hand, not only the i-HY: each URDF link of the SDM
    (closing on its tendon) and of the test finger has a /tf + /tf_static chain to world that
    matches the simulator's link frame within 1 mm."""
    frames = Frames(ros_probe)
    sim = _start(ros_probe, "true", hand=hand, obj="none")
    try:
        last = _run_ticks(ros_probe, sim, frames, 15, close)
        stamp = _ns(last.header.stamp)
        sim_frames = _sim_link_frames(sim.world)
        assert set(sim_frames) == {lk.name for lk in sim.world.robot.links}
        worst = max(float(np.linalg.norm(frames.world_pose(link, stamp)[:3, 3] - truth[:3, 3]))
                    for link, truth in sim_frames.items())
        worst_rot = max(float(np.abs(frames.world_pose(link, stamp)[:3, :3]
                                     - truth[:3, :3]).max())
                        for link, truth in sim_frames.items())
        assert worst < 1e-3 and worst_rot < 1e-3, (worst, worst_rot)
        if hand == "sdm":  # the tendon moved the fingers: not only the zero pose compared
            js = frames.joints[stamp]
            q = dict(zip(js.name, js.position, strict=True))
            assert max(abs(q[f"{f}_proximal_joint"]) for f in ("f0", "f1", "f2", "f3")) > 0.02
    finally:
        ros_probe.executor.remove_node(sim)
        sim.destroy_node()


def test_joint_states_name_every_movable_joint_with_flexures(closed):
    _probe, sim, frames, last = closed
    js = frames.joints[_ns(last.header.stamp)]
    movable = [j.name for j in sim.world.robot.movable_joints]
    assert list(js.name) == movable
    assert {"f0_distal_flex", "f0_distal_twist", "f0_preshape", "arm_yaw"} <= set(js.name)
    truth = sim.world.joint_positions("true")
    assert np.allclose(js.position, [truth[n] for n in movable], atol=1e-12)


def test_robot_description_is_the_simulated_urdf_and_parses(closed):
    _probe, sim, frames, _last = closed
    text = frames.description[-1].data
    assert text == sim.world.robot.to_xml()
    urdf = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False,
                              build_collision_scene_graph=False)
    assert set(urdf.link_map) == {lk.name for lk in sim.world.robot.links}


def test_static_frames_camera_table_mount(closed):
    _probe, sim, frames, _last = closed
    for name in ("arm_base", "table", "mount", "overhead_camera", "palm", "f2_knuckle"):
        assert name in frames.static, name
    cam = pose_from_transform(frames.static["overhead_camera"])
    assert frames.static["overhead_camera"].header.frame_id == "world"
    assert np.allclose(cam[:3, :3], STRAIGHT_DOWN_ROTATION, atol=1e-9)
    assert np.allclose(cam[:3, 3], [0.0, 0.0, sim.get_parameter("camera_height_m").value])
    mount = pose_from_transform(frames.static["mount"])
    assert np.allclose(mount[:3, 3], sim.world.obj.mount.origin, atol=1e-9)
    info = frames.camera_info[-1]
    assert info.header.frame_id == "overhead_camera" and len(info.d) == 5 and not any(info.d)


def test_wrench_stamped_is_the_last_sample_of_every_third_batch(closed):
    _probe, _sim, frames, _last = closed
    assert frames.wrench
    by_end = {}
    for b in frames.batches:
        t_last = rc.from_time(b.header.stamp) + (len(b.samples) - 1) * b.sample_period_s
        by_end[round(t_last * 1e9)] = b.samples[-1]
    stamps = sorted(frames.wrench)
    assert len(stamps) == math.ceil(len(frames.batches) / 3) or len(stamps) >= 2
    for ns in stamps:
        ws = frames.wrench[ns]
        assert ws.header.frame_id == "mount"
        key = min(by_end, key=lambda k: abs(k - ns))
        assert abs(key - ns) < 1000  # the same sample time (ns rounding)
        assert ws.wrench.force.z == pytest.approx(by_end[key].force.z)
    gaps = np.diff(stamps) / 1e9
    assert np.allclose(gaps, 0.03, atol=1e-6)  # every 3rd 10 ms batch


def test_measured_arm_pose_puts_the_flange_at_arm_pose(ros_probe):
    """tf_arm_pose 'measured' (the default): world -> flange is /arm/pose, where the (baxter)
    arm believes it is; its calibration offset (config/sim.yaml) separates it from the truth."""
    frames = Frames(ros_probe)
    poses: list[PoseStamped] = []
    ros_probe.node.create_subscription(PoseStamped, "/arm/pose", poses.append, 100)
    sim = _start(ros_probe, "measured")
    try:
        last = _run_ticks(ros_probe, sim, frames, 3)
        stamp = _ns(last.header.stamp)
        assert ros_probe.spin_until(lambda: any(_ns(m.header.stamp) == stamp for m in poses),
                                    WAIT_S)
        arm = next(m for m in poses if _ns(m.header.stamp) == stamp).pose.position
        flange = frames.world_pose("flange", stamp)
        assert np.allclose(flange[:3, 3], [arm.x, arm.y, arm.z], atol=1e-9)
        truth = _sim_link_frames(sim.world)["flange"][:3, 3]
        offset = np.asarray(sim.world.arm.p.offset_m[:3])
        # the arm's reading is of the last control update, one physics step (1 ms) before the
        # link frames: the arm still settles at ~um per step
        assert np.allclose(truth - flange[:3, 3], offset, atol=1e-4)
    finally:
        ros_probe.executor.remove_node(sim)
        sim.destroy_node()


def test_a_new_scene_republishes_the_robot_and_its_fixed_frames(ros_probe):
    """/tf_static keeps one latched message: after a load_scene with another hand and no
    mount, a late subscriber gets the new robot's frames (and no mount) from it alone."""
    frames = Frames(ros_probe)
    sim = _start(ros_probe, "measured")
    try:
        assert ros_probe.spin_until(lambda: "mount" in frames.static, WAIT_S)
        request = LoadScene.Request()
        request.scene.hand = "sdm"
        request.scene.object.spec = "none"
        answer = ros_probe.call(LoadScene, "/sim/load_scene", request, timeout=WAIT_S)
        assert answer is not None and answer.success, answer
        assert ros_probe.spin_until(
            lambda: frames.description and "sdm_on_wam" in frames.description[-1].data, WAIT_S)
        late = Frames(ros_probe)  # subscribes now: only the latched messages reach it
        assert ros_probe.spin_until(lambda: "palm" in late.static and late.description, WAIT_S)
        assert "mount" not in late.static and "f2_knuckle" not in late.static
        assert {"arm_base", "table", "overhead_camera"} <= set(late.static)
        assert "sdm_on_wam" in late.description[-1].data
    finally:
        ros_probe.executor.remove_node(sim)
        sim.destroy_node()


def _pybullet_contacts(world) -> dict[str, tuple[np.ndarray, float]]:
    """{robot link: (force-weighted mean contact point on the link in world, total normal
    force)} of the simulator's current contact points with other bodies."""
    kw = {"physicsClientId": world.client}
    names = {j: p.getJointInfo(world.body, j, **kw)[12].decode()
             for j in range(p.getNumJoints(world.body, **kw))}
    sums: dict[str, list] = {}
    for cp in p.getContactPoints(bodyA=world.body, **kw):
        if cp[2] == world.body or cp[9] <= 0.0:
            continue  # self-contact, or no load
        entry = sums.setdefault(names[cp[3]], [np.zeros(3), 0.0])
        entry[0] += cp[9] * np.asarray(cp[5])
        entry[1] += cp[9]
    return {link: (s / f, f) for link, (s, f) in sums.items()}


def test_a_contact_location_lands_on_the_simulated_contact_through_tf(ros_probe):
    """LinkContact.location is in the link's URDF frame: /contacts' tactile locations of an
    i-HY closing on the tape roll, taken to world through /tf + /tf_static, land where
    pybullet's contact points on those links are. In the link frame: on the taxel strip's
    surface (x, 8 mm towards the closing side) and along the finger (y) where the contact is,
    or at the strip's end taxel when the contact is beyond it (a force-weighted centroid of
    taxel positions cannot leave the strip). Across the strip (z, the joint axis) a 1-D strip
    cannot tell: not compared. A location along x (before session 8) misses by 40-57 mm."""
    from grasp_interfaces.msg import ContactState, LinkContact

    from grasp_nodes.nodes.contact_detector_node import ContactDetectorNode

    frames = Frames(ros_probe)
    contacts: dict[int, ContactState] = {}
    ros_probe.node.create_subscription(ContactState, "/contacts",
                                       lambda m: contacts.__setitem__(m.tick, m), 100)
    sim = _start(ros_probe, "true", arm_z=0.12)  # low enough for the fingertips to reach
    det = ContactDetectorNode(context=ros_probe.context,
                              parameter_overrides=[Parameter("hand", value="ihy")])
    ros_probe.executor.add_node(det)
    try:
        last = _run_ticks(ros_probe, sim, frames, 40)
        assert ros_probe.spin_until(lambda: last.tick in contacts, WAIT_S)
        truth = _pybullet_contacts(sim.world)
        stamp = _ns(last.header.stamp)
        info = sim.world.hand.info()
        checked, inside = [], []
        for lk in contacts[last.tick].links:
            if not (lk.in_contact and lk.location_valid
                    and lk.sources & LinkContact.SOURCE_TACTILE) or lk.link_name not in truth:
                continue
            pose = frames.world_pose(lk.link_name, stamp)  # link -> world through /tf
            at = pose[:3, :3] @ [lk.location.x, lk.location.y, lk.location.z] + pose[:3, 3]
            miss = pose[:3, :3].T @ (at - truth[lk.link_name][0])  # in the link frame
            real = pose[:3, :3].T @ (truth[lk.link_name][0] - pose[:3, 3])
            span = info.link(lk.link_name).taxel_positions_m
            along_miss = lk.location.y - float(np.clip(real[1], min(span), max(span)))
            print(f"{lk.link_name}: location {1e3 * np.array([lk.location.x, lk.location.y])}"
                  f" mm, pybullet {np.round(1e3 * real[:2], 2)} mm (x, y in the link frame), "
                  f"{truth[lk.link_name][1]:.1f} N")
            checked.append(lk.link_name)
            assert abs(miss[0]) < 2.5e-3, (lk.link_name, miss)  # on the strip's surface
            assert abs(along_miss) < 2e-3, (lk.link_name, along_miss, real)
            if min(span) <= real[1] <= max(span):
                inside.append(float(np.hypot(miss[0], miss[1])))
        assert checked, f"no tactile contact located at tick {last.tick}: {sorted(truth)}"
        assert inside and max(inside) < 3e-3, inside  # a mid-strip contact: within 3 mm
    finally:
        for node in (det, sim):
            ros_probe.executor.remove_node(node)
            node.destroy_node()
