# sim_bridge node parameters (sim_bridge/node.py). Physics/sensor figures: config/sim.yaml,
# config/hands/<hand>.yaml, config/objects.yaml.
/**/sim_bridge:  # in any namespace (docs/design.md "Names")
  ros__parameters:
    hand: ihy                # sdm | ihy | test_finger (+ _stiff)
    object: allen_wrench     # §6.3.1 template object of the surface grasp
    mount: free              # free | fixed (F/T mount, §2.4 peg) | seated (plate, no peg)
    object_pose: [0.0, 0.0, 0.0]   # [x, y, yaw] m, rad
    seed: 0
    pacing: lockstep         # lockstep (deterministic) | realtime
    real_time_factor: 1.0
    physics_dt: 0.001        # 1 kHz; 1/240 s was measured unstable for grasps
    control_period: 0.01     # control tick
    lockstep_resend_s: 0.5
    scene_change_timeout_s: 60.0   # wall s a load/reset waits for the skill executor (safe stop)
    camera_rate_hz: 2.0      # sim time; perception needs few frames
    camera_size: [160, 120]
    camera_height_m: 1.0
    # robot and frames (docs/design.md "Frames"): /robot_description, /joint_states, /tf,
    # /tf_static; the F/T mount also as geometry_msgs/WrenchStamped
    tf_arm_pose: measured          # arm joints on /joint_states + /tf: measured (= /arm/pose,
                                   # what a real arm reports) | true (where the arm is)
    robot_state_decimation: 1      # /joint_states + /tf every N control ticks
    wrench_stamped_decimation: 1   # /mount/wrench_stamped (last sample) every N F/T batches
    frame_prefix: ""               # before every frame id ('left/'); graph.yaml: the namespace
