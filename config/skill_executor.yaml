# skill_executor node parameters (grasp_nodes/nodes/skill_executor_node.py).
# Skill parameters themselves are declared per skill (grasp skills --json) and overridden per
# request (RunSkill.param_names / param_values).
/**/skill_executor:  # in any namespace (docs/design.md "Names")
  ros__parameters:
    hand: ihy                      # must match sim_bridge's hand
    answer_when_idle: true         # hold commands while idle (false: trial scripts, lockstep)
    idle_real_time_factor: 0.1     # idle lockstep ticks: at most 0.1 sim s per wall s (10 Hz);
                                   # 0 = as fast as the graph goes (a skill is never paced)
    contacts_timeout_s: 2.0        # wall s to wait for /contacts of a tick before aborting
    detector_start_timeout_s: 30.0 # the same wait before the first /contacts this node ever
                                   # gets (a fresh detector still being discovered)
    tick_timeout_s: 5.0            # watchdog: no control tick for this long (wall s) -> the
                                   # running skill ends 'stalled', the executor is idle
    scene_change_timeout_s: 60.0   # wall s a /skills/scene_change BEGIN may go without END,
                                   # and a request waits for the current scene's first tick
    perception.centroid_sigma_m: 0.0   # perception error model (§6.2 variation budget)
    perception.axis_sigma_rad: 0.0
    perception.bias_x_m: 0.0
    perception.bias_y_m: 0.0
    perception.bias_yaw_rad: 0.0
    perception.self_filter_radius_m: 0.15   # paint the hand out of the overhead image
    perception.image_wait_s: 30.0      # wall s an empty request waits for the first overhead image
    perception.seed: 0
    action_feedback_every: 10          # action feedback every 10 control ticks (10 Hz)
    frame_prefix: ""                   # the simulator's ('left/'); graph.yaml: the namespace
    gripper.rate_m_s: 0.01             # GripperCommand (docs/design.md): tendon travel rate
    gripper.squeeze_rate_m_s: 0.002    # ... after a finger's contact, until max_effort
    gripper.settle_s: 0.3              # ... wait after every finger stopped
    gripper.tolerance_m: 0.001         # ... reached_goal: within this of the position
    gripper.timeout_s: 20.0            # ... give up (result ABORTED, outcome timeout)
