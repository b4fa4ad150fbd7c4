# Contact detector defaults, with their reasons. The values are those of the one table,
# grasp_nodes.nodes.contact_detector_node.PARAMS: the detector's own
# (grasp_nodes.core.contact_fusion.DETECTOR_PARAMS: piezo, truth_table, tactile, deflection,
# stale.*_timeout_s) and the node-level ones (hand ... qos_reliable, at the end).
# test/test_param_schema.py checks every key is a parameter with a valid value equal to the
# default. ROS 2 flattens the nesting to dotted names, e.g. "piezo.snr_threshold"; those are
# the names SetThreshold accepts.
# One section, `/**/contact_detector`: the wildcard matches the node in any namespace
# (/contact_detector, /left/contact_detector). A bare `contact_detector:` key would be the
# node /contact_detector only, so an edit there would not reach a namespaced graph's detector.
/**/contact_detector:
  ros__parameters:
    piezo:
      # §2.2: signal/noise = |LPF_500Hz(x)| / LPF_0.1Hz(|x|), thresholded to a binary contact.
      # The thesis gives no threshold value. 7 is chosen from the noise statistics: with white
      # noise snr ≈ 1.2|z|, so P(false onset) ≈ 5e-9 per sample (≈ 0.02 per pad-hour at 1 kHz);
      # a fast step must then exceed 7 × 0.8 × 0.015 N ≈ 0.085 N (§2.2: 1.38 V/N, 0.015 N RMS).
      snr_threshold: 7.0
      baseline_cutoff_hz: 0.1      # §2.2
      signal_cutoff_hz: 500.0      # §2.2
      release_ratio: 0.5           # excursion ends below 0.5 × threshold (one event per transient)
      baseline_mode: literal       # §2.2 literal: baseline always adapts; "gated": not in contact
      latch_timeout_s: 0.0         # piezo contact latched onset -> removal; 0 = no timeout
    truth_table:
      window_s: 0.02               # §2.3: onsets within 20 ms (2 ticks) are one event
      same_finger_sharp: true      # proximal+distal of one finger = one sharp hit (ringing)
      dominance_ratio: 0.0         # 0 = off; else strongest >= ratio × next counts as sharp
      ambiguous_hold_s: 0.5        # how long the "ambiguous" error is reported
    tactile:
      threshold_n: 0.04            # §5.4.1: "contact threshold is set to approximately 40mN"
      release_ratio: 0.5           # release below 20 mN (hysteresis)
      drift_tau_s: 5.0             # baseline drift tracking while not in contact (no thesis value)
      newton_per_pa: 6.666666666666667e-05  # 0.01 N (§5.3 sensitivity) per 0.15 kPa count (§5.3)
    deflection:
      angle_threshold_rad: 0.05    # §4.2 angle threshold; value not in thesis (≈ 3°)
      accel_threshold_rad_s2: 100.0  # §4.2/Fig. 4.1b snap-back; value not in thesis
      settle_s: 0.05               # re-arm after |deflection| stays below threshold this long
      release_ratio: 0.7
      use_accel_threshold: true
      snap_velocity_rad_s: 1.0     # snap-back also moves toward rest faster than a slow press
    stale:                         # sensor-time silence before "sensor_stale" (design.md rates)
      piezo_timeout_s: 0.05        # 1 kHz in 10 ms batches
      taxels_timeout_s: 0.1        # 100 Hz
      encoders_timeout_s: 0.05     # 200 Hz
      servos_timeout_s: 0.25       # 20 Hz
      flexure_timeout_s: 0.05
      # node level (contact_detector_node.PARAMS): wall-time silence, any tick source
      wall_timeout_s: 0.5          # wall-time silence -> WARN on /diagnostics (stale in timer mode)
      wall_error_s: 2.0            # wall-time silence -> ERROR on /diagnostics
    # Node-level parameters of grasp_nodes/nodes/contact_detector_node.py. `hand` is the one
    # value that is not the node's default (sdm): the default graph simulates the i-HY.
    hand: ihy                      # a described hand, config/hands/ (+ "_stiff"); live
    tick_source: sim_tick          # sim_tick: assemble ticks from /sim/tick; timer: hardware
    timer_period_s: 0.01           # timer mode tick = design.md control period (10 ms)
    tick_timeout_s: 0.2            # wall s before an incomplete announced tick is processed
    diagnostics_period_s: 0.5
    frame_id: palm                 # the hand's root link in the URDF / TF tree
    frame_prefix: ""               # before frame_id ('left/'); graph.yaml: the namespace
    flexure_calibration_file: ""   # "" = config/flexure_calibration.yaml
    qos_depth: 100
    qos_reliable: true
