"""launch_ros description of the default grasp_nodes graph, for real ROS 2 installs:

    ros2 launch grasp_nodes grasp_graph.launch.py hand:=sdm object:=pvc_tube

Nodes, parameters and arguments come from config/graph.yaml, read by the same reader as
`grasp launch` (grasp_nodes.launch.load_graph), so the two launchers start the same nodes with
the same parameters (test/launch/test_launch_api.py compares them). On machines without
launch_ros use `grasp launch hand:=sdm object:=pvc_tube` instead.

Arguments: those config/graph.yaml declares (hand, object, mount, pacing, use_sim_time,
namespace: every node's namespace and frame_prefix, docs/design.md "Names") and
the launchers' own (grasp_nodes.launch.arguments.LAUNCHER_ARGUMENTS): record:=DIR also runs
bag_recorder into DIR, viz:=true the Foxglove server viz_bridge and contact_markers (not
required). A required
node's exit shuts the whole graph down, as `grasp launch` does.

Keep DDS on loopback the same way the Python launcher does by exporting
FASTDDS_DEFAULT_PROFILES_FILE=<share>/grasp_nodes/config/fastdds_localhost.xml, or point it at
your robot network's profile. graph.yaml's domain_id is not applied here: ros2 launch uses
$ROS_DOMAIN_ID.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.ros_names import normalise_namespace
from grasp_nodes.launch.arguments import LAUNCHER_ARGUMENTS
from grasp_nodes.launch.graph import load_graph
from grasp_nodes.node_catalog import NODE_EXECUTABLES
from launch import LaunchDescription

PACKAGE = "grasp_nodes"


def graph_file() -> str:
    return os.path.join(get_package_share_directory(PACKAGE), "config", "graph.yaml")


def executable_of(spec) -> str:
    """The console script that runs a graph node (launch_ros starts executables only)."""
    if spec.is_executable:
        return spec.entry
    for name, (entry, _summary) in NODE_EXECUTABLES.items():
        if entry == spec.entry:
            return name
    raise ConfigError(f"node {spec.name!r}: entry {spec.entry!r} is no executable of "
                      f"{PACKAGE} (grasp_nodes/node_catalog.py)")


def as_given(parameters):
    """Inline parameters for launch_ros with every string kept a string: launch_ros reads a
    dict's values as YAML (some releases, ros2/launch_ros#410), so a namespace or name 'yes'
    would reach the node as the bool true; load_graph already typed each value."""
    return {k: as_given(v) if isinstance(v, dict)
            else ParameterValue(v, value_type=str) if isinstance(v, str) else v
            for k, v in parameters.items()}


def node_action(spec):
    """A graph node (grasp_nodes.launch.NodeSpec) as a launch_ros Node: param files first,
    then the inline parameters (the order `grasp launch` passes them in)."""
    extra = {"namespace": spec.namespace} if spec.namespace else {}
    if spec.respawn:
        extra.update(respawn=True, respawn_delay=spec.respawn_delay)
    return Node(
        package=PACKAGE,
        executable=executable_of(spec),
        name=spec.name,
        parameters=[*(str(p) for p in spec.param_files),
                    *([as_given(dict(spec.parameters))] if spec.parameters else [])],
        remappings=list(spec.remaps.items()),
        output="screen",
        **extra,
    )


def launch_graph(context, *_args, **_kwargs):
    """Resolve graph.yaml with the arguments' values; the node actions (OpaqueFunction)."""
    graph = load_graph(graph_file(), check_files=False)  # its declarations
    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in graph.arguments}
    graph = load_graph(graph_file(), arguments=values)
    actions = []
    for spec in graph.nodes:
        node = node_action(spec)
        actions.append(node)
        if spec.required:  # its exit shuts the whole graph down
            actions.append(RegisterEventHandler(
                OnProcessExit(target_action=node, on_exit=[EmitEvent(event=Shutdown())])))
    if LaunchConfiguration("viz").perform(context) == "true":
        from grasp_nodes.cli.viz_cli import viz_node_specs  # not required: never stop the graph

        actions += [node_action(spec) for spec in viz_node_specs(
            namespace=values.get("namespace", ""), hand=values.get("hand", "ihy"),
            use_sim_time=values.get("use_sim_time") == "true")]
    record = LaunchConfiguration("record").perform(context)
    if record:
        ns = normalise_namespace(values.get("namespace", ""))  # beside the graph's nodes
        actions.append(Node(package=PACKAGE, executable="bag_recorder", name="bag_recorder",
                            arguments=["-o", record], output="screen",
                            **({"namespace": ns} if ns else {})))
    return actions


def generate_launch_description():
    graph = load_graph(graph_file(), check_files=False)
    declared = [
        DeclareLaunchArgument(a.name, default_value=a.default, description=a.description,
                              **({"choices": list(a.choices)} if a.choices else {}))
        for a in (*graph.arguments, *LAUNCHER_ARGUMENTS)
    ]
    return LaunchDescription([*declared, OpaqueFunction(function=launch_graph)])
