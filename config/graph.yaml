# The default grasp_nodes graph (docs/design.md "Topics"), started by `grasp launch` /
# grasp_nodes.launch.run(), and by launch/grasp_graph.launch.py (`ros2 launch`), which reads this
# file through the same reader (grasp_nodes.launch.load_graph): one description, two launchers.
# Shape and validation: grasp_nodes/launch/graph.py (unknown keys are errors).
# Parameter files are relative to this file, in ROS params format (`<node>: ros__parameters:`
# or `/**: ros__parameters:`); inline parameters are applied after them.
# Launch arguments (grasp_nodes/launch/arguments.py): `grasp launch hand:=sdm object:=pvc_tube`
# or `ros2 launch grasp_nodes grasp_graph.launch.py hand:=sdm`; `$(var NAME)` below is the
# argument's value, typed like `-p name:=value` unless the argument says `type: string` (a name:
# kept as typed, `object:=on` is no bool) or `type: namespace` (a string that must be a ROS
# namespace, else refused). Both launchers also take record:=DIR (record
# every topic) and viz:=true (the Foxglove server node viz_bridge, not required; grasp
# launch --viz[=PORT] too; grasp_nodes/cli/viz_cli.py viz_node_spec).
domain_id: null          # null: $ROS_DOMAIN_ID if set, else a free id in 101..232
env: {}
arguments:
  hand:
    default: ihy
    type: string
    choices: [ihy, sdm, test_finger, ihy_stiff, sdm_stiff, test_finger_stiff]
    description: the simulated hand (config/hands/), given to every node that models it
  object:
    default: allen_wrench
    type: string
    description: "object spec or config/objects.yaml name (e.g. pvc_tube); 'none' = no object"
  mount:
    default: free
    type: string
    choices: [free, fixed, seated]   # grasp_nodes.core.mounts.MOUNTS
    description: "fixed: the object on the F/T mount (thesis 2.4, square peg); free: on the
      table; seated: on the F/T plate without the peg (a push can dislodge it)"
  pacing:
    default: lockstep
    type: string
    choices: [lockstep, realtime]
    description: "lockstep: the simulator waits for every tick's command (deterministic)"
  use_sim_time:
    default: false
    choices: [true, false]
    description: every node's ROS clock follows the simulator's /clock
  namespace:
    default: ""
    type: namespace        # namespace:=yes is /yes with frame_prefix 'yes', not the bool true
    description: "every node's namespace ('' = none; left -> /left/sim/tick, /left/skills/...)
      and its frame_prefix (left -> left/world); /clock, /tf, /tf_static, /diagnostics stay
      global (docs/design.md \"Names\")"
nodes:
  - name: sim_bridge
    entry: sim_bridge.node:main
    namespace: $(var namespace)
    parameters:
      - sim_bridge.yaml
      - {hand: $(var hand), object: $(var object), mount: $(var mount), pacing: $(var pacing),
         use_sim_time: $(var use_sim_time), frame_prefix: $(var namespace)}
    required: true
    wait_for:  # relative names: in the node's namespace
      topics: [sim/tick, /clock, hand/piezo, hand/taxels]
  - name: contact_detector
    entry: grasp_nodes.nodes.contact_detector_node:main
    namespace: $(var namespace)
    parameters: [contact_detector.yaml, {hand: $(var hand), use_sim_time: $(var use_sim_time),
                                         frame_prefix: $(var namespace)}]
    required: true
    wait_for:
      topics: [contacts]
  - name: space_sweeper
    entry: grasp_nodes.nodes.space_sweeper_node:main
    namespace: $(var namespace)
    parameters: [space_sweeper.yaml, {hand: $(var hand), use_sim_time: $(var use_sim_time),
                                      frame_prefix: $(var namespace)}]
    required: true
    wait_for:
      topics: [map/snapshot]
  - name: skill_executor
    entry: grasp_nodes.nodes.skill_executor_node:main
    namespace: $(var namespace)
    parameters: [skill_executor.yaml, {hand: $(var hand), use_sim_time: $(var use_sim_time),
                                       frame_prefix: $(var namespace)}]
    required: true
    wait_for:
      topics: [skills/state, control/command]
      # the tick moves: the executor answers while idle (skill_executor.yaml answer_when_idle)
      # and every leg of the lockstep loop has delivered, not only appeared in the graph
      advancing: [sim/tick]
