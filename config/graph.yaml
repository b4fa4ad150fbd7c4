# The default grasp_nodes graph (docs/design.md "Topics"), started by `grasp launch` /
# grasp_nodes.launch.run(). launch/grasp_graph.launch.py is the launch_ros equivalent: keep
# the two in step. Shape and validation: grasp_nodes/launch/graph.py (unknown keys are errors).
# Parameter files are relative to this file, in ROS params format (`<node>: ros__parameters:`
# or `/**: ros__parameters:`).
# viz (off by default): `grasp launch --viz[=PORT]` (launch_ros: viz:=true) appends the
# Foxglove server node, not required (grasp_nodes/cli/viz_cli.py viz_node_spec):
#   - name: viz_bridge
#     entry: grasp_nodes.nodes.viz_bridge_node:main
#     parameters: [{host: 127.0.0.1, port: 8765}]
#     required: false
domain_id: null          # null: $ROS_DOMAIN_ID if set, else a free id in 101..232
env: {}
nodes:
  - name: sim_bridge
    entry: sim_bridge.node:main
    parameters: [sim_bridge.yaml]
    required: true
    wait_for:
      topics: [/sim/tick, /clock, /hand/piezo, /hand/taxels]
  - name: contact_detector
    entry: grasp_nodes.nodes.contact_detector_node:main
    parameters: [contact_detector.yaml, {hand: ihy}]   # the hand sim_bridge.yaml loads
    required: true
    wait_for:
      topics: [/contacts]
  - name: space_sweeper
    entry: grasp_nodes.nodes.space_sweeper_node:main
    parameters: [space_sweeper.yaml, {hand: ihy}]   # the hand sim_bridge.yaml loads
    required: true
    wait_for:
      topics: [/map/snapshot]
  - name: skill_executor
    entry: grasp_nodes.nodes.skill_executor_node:main
    parameters: [skill_executor.yaml, {hand: ihy}]   # the hand sim_bridge.yaml loads
    required: true
    wait_for:
      topics: [/skills/state, /control/command]
