"""The skill executor in a namespace (docs/design.md "Names"): its services and actions are the
namespace's, and it finds the camera in its own simulator's prefixed frame tree
(<prefix>world -> <prefix>overhead_camera on the global /tf_static), not in another graph's."""

from __future__ import annotations

import time

import launch_fixtures
import numpy as np
import pytest
from rclpy.action import get_action_server_names_and_types_by_node
from tf2_msgs.msg import TFMessage

from grasp_nodes.nodes import robot_frames as rf

pytestmark = pytest.mark.integration
ros_domain = launch_fixtures.ros_domain


def test_executor_in_a_namespace_serves_there_and_reads_its_prefixed_frames(ros_domain):
    import rclpy
    from builtin_interfaces.msg import Time
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from grasp_nodes.nodes.skill_executor_node import SkillExecutorNode

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=ros_domain,
               signal_handler_options=SignalHandlerOptions.NO)
    node = SkillExecutorNode(context=context, use_global_arguments=False, cli_args=[
        "--ros-args", "-r", "__ns:=/left", "-p", "frame_prefix:=left"])
    sims = {ns: rclpy.create_node("sim_bridge", namespace=ns, context=context)
            for ns in ("left", "right")}  # stand-ins: each publishes its graph's /tf_static
    executor = SingleThreadedExecutor(context=context)
    for n in (node, *sims.values()):
        executor.add_node(n)
    try:
        for ns, height in (("left", 1.0), ("right", 2.0)):  # the other camera is elsewhere
            pose = np.eye(4)
            pose[2, 3] = height
            sims[ns].create_publisher(TFMessage, "/tf_static", rf.LATCHED_QOS).publish(
                TFMessage(transforms=[rf.transform_msg(f"{ns}/world", f"{ns}/overhead_camera",
                                                       pose, Time())]))
        deadline = time.monotonic() + 30.0
        found = None
        while found is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            found = node._frames.lookup(node._world_frame, "left/overhead_camera")
        assert node._world_frame == "left/world"
        assert found is not None and found[2, 3] == pytest.approx(1.0)  # its own camera

        host = node._service_host.node
        assert host.get_namespace() == "/left"
        names: set[str] = set()
        while "/left/gripper_controller/gripper_cmd" not in names \
                and time.monotonic() < deadline + 30.0:
            names = {n for n, _ in get_action_server_names_and_types_by_node(
                host, host.get_name(), host.get_namespace())}
            executor.spin_once(timeout_sec=0.1)
        assert {"/left/gripper_controller/gripper_cmd", "/left/skills/surface_grasp/run"} <= names
        assert not any(n.startswith(("/skills", "/gripper_controller")) for n in names)
        services = {n for n, _ in host.get_service_names_and_types_by_node(
            host.get_name(), host.get_namespace())}
        assert {"/left/skills/surface_grasp", "/left/skills/cancel",
                "/left/skills/scene_change"} <= services, services
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        for n in sims.values():
            n.destroy_node()
        context.shutdown()
