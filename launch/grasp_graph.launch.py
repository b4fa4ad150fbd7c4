"""launch_ros description of the default grasp_nodes graph (`ros2 launch grasp_nodes
grasp_graph.launch.py`). A plain equivalent of config/graph.yaml, for real ROS 2 installs;
on machines without launch_ros use `grasp launch` (grasp_nodes.launch.run) instead.

Keep DDS on loopback the same way the Python launcher does by exporting
FASTDDS_DEFAULT_PROFILES_FILE=<share>/grasp_nodes/config/fastdds_localhost.xml, or point it at
your robot network's profile.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    config = os.path.join(get_package_share_directory("grasp_nodes"), "config")
    nodes = [
        Node(
            package="grasp_nodes",
            executable="sim_bridge",
            name="sim_bridge",
            parameters=[os.path.join(config, "sim_bridge.yaml")],
            output="screen",
        ),
        Node(
            package="grasp_nodes",
            executable="contact_detector",
            name="contact_detector",
            parameters=[os.path.join(config, "contact_detector.yaml")],
            output="screen",
        ),
        Node(
            package="grasp_nodes",
            executable="space_sweeper",
            name="space_sweeper",
            parameters=[os.path.join(config, "space_sweeper.yaml")],
            output="screen",
        ),
        Node(
            package="grasp_nodes",
            executable="skill_executor",
            name="skill_executor",
            parameters=[os.path.join(config, "skill_executor.yaml")],
            output="screen",
        ),
    ]
    # required: true in graph.yaml -> any node's exit shuts the whole graph down
    on_exit = [
        RegisterEventHandler(
            OnProcessExit(target_action=node, on_exit=[EmitEvent(event=Shutdown())])
        )
        for node in nodes
    ]
    # viz:=true adds the Foxglove WebSocket server (127.0.0.1:8765), not required: the
    # viewer's server never stops the graph (`grasp launch --viz` on machines without launch_ros)
    viz = Node(
        package="grasp_nodes",
        executable="viz_bridge",
        name="viz_bridge",
        output="screen",
        condition=IfCondition(LaunchConfiguration("viz")),
    )
    return LaunchDescription([
        DeclareLaunchArgument("viz", default_value="false",
                              description="also serve the graph to Foxglove (viz_bridge)"),
        *nodes, *on_exit, viz,
    ])
