"""The node executables of this package: console-script name -> (entry point, summary).

Dependency-free on purpose: setup.py reads it to generate the console scripts, `grasp nodes`
prints it.
"""

NODE_EXECUTABLES: dict[str, tuple[str, str]] = {
    "sim_bridge": ("sim_bridge.node:main",
                   "pybullet hands/arm/objects; publishes raw sensors, takes commands"),
    "contact_detector": ("grasp_nodes.nodes.contact_detector_node:main",
                         "per-link contact state from piezo, taxels and joint deflection"),
    "space_sweeper": ("grasp_nodes.nodes.space_sweeper_node:main",
                      "space-sweeping map of object geometry (quadtree/octree)"),
    "skill_executor": ("grasp_nodes.nodes.skill_executor_node:main",
                       "grasping skills as services /skills/<name> and actions "
                       "/skills/<name>/run; control_msgs GripperCommand"),
    "bag_recorder": ("grasp_nodes.nodes.recorder_node:main",
                     "records topics to an MCAP rosbag2 directory"),
    "bag_player": ("grasp_nodes.nodes.player_node:main",
                   "plays an MCAP rosbag2 back (rate, loop, topics, clock)"),
    "contact_markers": ("grasp_nodes.nodes.contact_markers_node:main",
                        "contacts and taxel loads as MarkerArrays on the URDF links"),
    "viz_bridge": ("grasp_nodes.nodes.viz_bridge_node:main",
                   "Foxglove WebSocket server (127.0.0.1:8765) relaying the graph's topics"),
}
