# Simulation parameters (sim_bridge.world.SimConfig, sim_bridge.arm.ArmParams).
# Units: SI (m, kg, s, N, rad). "thesis" = Jentoft, Sensing and Control for Robust Grasping
# with Simple Hardware. Values marked "assumed" are not in the thesis.

sim:
  physics_dt: 0.001        # s; 1 kHz. 1/240 s was measured unstable for grasps (stiff springs,
                           # light finger links); also the rate of the arm PID (§2.4: 1000 Hz)
  control_period: 0.01     # s; control tick (design.md)
  gravity: -9.81           # m/s^2
  solver_iterations: 50    # pybullet numSolverIterations (assumed: enough for stable grasps)
  arm: null                # arm profile below; null = the hand's own (config/hands/<hand>.yaml
                           # `arm`: SDM -> wam §2.4, i-HY -> baxter §5.4.1); a name overrides it
  arm_start: null          # palm pose [x, y, z, yaw] at load; null = the hand's own `arm_start`
                           # (SDM [0, -0.20, 0.075, 0]: §2.4 starts 100 mm before the zero
                           # position; i-HY overhead: palm 0.30 m above the table)
  piezo_rate_hz: 1000.0    # design.md; §2.2 pads, §2.4 F/T planar forces at 1 kHz
  ft_rate_hz: 1000.0       # §2.4: "Planar forces were sampled at 1KHz"
  encoder_rate_hz: 200.0   # §6.3: 14-bit magnetic proximal encoders at 200 Hz
  encoder_bits: 14         # §6.3
  taxel_rate_hz: 100.0     # design.md (barometer taxels, §5.3)

fixed_mount:               # sim_bridge.objects.FixedMount (§2.4: objects "mounted to the force
                           # sensor mount via a square peg ... yet could be lifted up out")
  source: >-
    §2.4 gives the peg's purpose, not its size. mount "fixed" = the peg (planar position and yaw
    held; measured: a 200 N push moves the tube by 3 um); "seated" = the same F/T plate without
    the peg, the "unfixed object" of §2.4 that a push dislodges once it beats friction or tips
    it (measured session 9: tube 0.31 N, block 0.78 N at mid-height).
  peg_depth_m: 0.02        # assumed: the thesis gives no depth of the square peg
  plate_mu: 0.5            # assumed = the table's (objects.TABLE_MU): no plate material given
  dislodged_m: 0.002       # assumed: "moved" = 2 mm in the plane (above the soft contacts'
                           # creep, below the 10 mm grid step of §2.4)
  dislodged_rad: 0.05      # assumed: or tilted ~3 deg

arms:
  wam:
    source: >-
      §2.4: WAM in a planar configuration, Cartesian position commands converted to
      trajectories, PID at 1000 Hz with a feed-forward model (gravity), arrival = within 1 mm.
      §2.6: manipulator inertia dominates the contact forces. Masses and gains are assumed:
      ~5 kg effective planar moving mass (WAM endpoint inertia is a few kg), gains give a
      ~20 rad/s closed-loop bandwidth and are not from the thesis.
    link_masses_kg: [2.0, 1.5, 0.5, 0.5]   # carriages x, y, z and flange (x sees the sum)
    kp: [2000.0, 2000.0, 4000.0, 20.0]     # N/m (x, y, z), N m/rad (yaw)
    ki: [4000.0, 4000.0, 8000.0, 20.0]     # N/(m s), N m/(rad s)
    kd: [180.0, 180.0, 250.0, 0.5]         # N s/m, N m s/rad
    force_limit: [150.0, 150.0, 300.0, 20.0]  # N, N m (assumed actuator limits)
    default_speed: 0.05    # m/s (assumed: slow approach, §2.6 asks for low speed near contact)
    max_speed: 0.25        # m/s velocity limit (assumed)
    yaw_speed: 1.0         # rad/s (assumed)
    max_accel: 1.0         # m/s^2 of the reference trajectory (assumed)
    stop_decel_m_s2: 1.0   # a guarded "stop" brakes the reference at this rate from its
                           # velocity (§2.4: commands are "converted to trajectories"; §2.6:
                           # "by the time the manipulator was able to be stopped, the applied
                           # force rose substantially"). Assumed = max_accel: the trajectory
                           # generator stops at the rate it starts. From 0.05 m/s: 1.25 mm,
                           # 50 ms. Session 9 (H2, #13); was an instant freeze of the
                           # reference (0.6 mm servo overshoot; docs/parameters.md)
    arrive_tol_m: 0.001    # §2.4
    workspace_lo: [-0.6, -0.6, 0.0, -3.14159]
    workspace_hi: [0.6, 0.6, 0.6, 3.14159]
    gravity_ff: true       # §2.4 feed-forward gravity model
    backlash_m: [0.0, 0.0, 0.0, 0.0]
    offset_m: [0.0, 0.0, 0.0, 0.0]

  ideal:
    source: >-
      The wam controller with every imperfection zero (no backlash, no calibration offset,
      integral action): for tests and baselines, e.g. an i-HY hand without the §5.4.1 errors.
    link_masses_kg: [2.0, 1.5, 0.5, 0.5]
    kp: [2000.0, 2000.0, 4000.0, 20.0]
    ki: [4000.0, 4000.0, 8000.0, 20.0]
    kd: [180.0, 180.0, 250.0, 0.5]
    force_limit: [150.0, 150.0, 300.0, 20.0]
    default_speed: 0.05
    max_speed: 0.25
    yaw_speed: 1.0
    max_accel: 1.0
    stop_decel_m_s2: 0.0   # ideal: a stop freezes the reference at the measured pose
    arrive_tol_m: 0.001
    workspace_lo: [-0.6, -0.6, 0.0, -3.14159]
    workspace_hi: [0.6, 0.6, 0.6, 3.14159]
    gravity_ff: true
    backlash_m: [0.0, 0.0, 0.0, 0.0]
    offset_m: [0.0, 0.0, 0.0, 0.0]

  baxter:
    source: >-
      §5.4.1: Baxter's series-elastic arms; backlash and friction give positioning errors of
      several cm under load, especially in z. Modelled as a soft position servo without
      integral action (series elastic), a backlash dead band and a calibration offset. With
      kp_z = 500 N/m a 1.5 kg load (§5.4.2 water bottle) sags 2.9 cm + backlash. All numbers
      assumed to reproduce "several cm, z worst"; set kp high, ki > 0 and zeros for ideal.
    link_masses_kg: [3.0, 2.0, 1.0, 0.5]
    kp: [1500.0, 1500.0, 500.0, 10.0]
    ki: [0.0, 0.0, 0.0, 0.0]
    kd: [120.0, 120.0, 60.0, 0.3]
    force_limit: [150.0, 150.0, 300.0, 20.0]
    default_speed: 0.05
    max_speed: 0.25
    gravity_ff: true       # compensates the arm + hand, not the payload
    backlash_m: [0.004, 0.004, 0.008, 0.01]
    offset_m: [0.005, -0.005, -0.010, 0.0]
