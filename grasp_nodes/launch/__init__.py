"""Python launch API (launch_ros is not installable here; `launch/grasp_graph.launch.py` is the
launch_ros equivalent for real ROS 2 installs).

    from grasp_nodes.launch import launch, load_graph
    with launch(load_graph("config/graph.yaml")) as running:
        running.wait_ready(timeout=30)
        ...

`run(graph, composed=False)` blocks (the `grasp launch` CLI); `python -m grasp_nodes.launch
[GRAPH.yaml] [--composed]` does the same.
"""

from grasp_nodes.launch.component import resolve_node_class
from grasp_nodes.launch.environment import child_env, claim_domain_id, default_profile
from grasp_nodes.launch.graph import GraphSpec, NodeSpec, graph_from_dict, load_graph
from grasp_nodes.launch.process_launcher import Running, launch, run
from grasp_nodes.launch.readiness import NodeDiedError, ReadinessTimeoutError

__all__ = [
    "GraphSpec",
    "NodeDiedError",
    "NodeSpec",
    "ReadinessTimeoutError",
    "Running",
    "child_env",
    "claim_domain_id",
    "default_profile",
    "graph_from_dict",
    "launch",
    "load_graph",
    "resolve_node_class",
    "run",
]
