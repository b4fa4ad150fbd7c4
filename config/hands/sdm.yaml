# The SDM Hand (thesis Fig. 1.3, §2.2, §2.4; Dollar & Howe): hand description, read by
# grasp_nodes.core.hand_description (model sdm) and built by sim_bridge.hands.sdm_hand.
# Units: SI (m, kg, N, rad, s).
# Sources: Jentoft thesis ("thesis"); A. M. Dollar and R. D. Howe, "Joint coupling design of
# underactuated grippers", ASME IDETC 2006 and "The Highly Adaptive SDM Hand: Design and
# Performance Evaluation", IJRR 29(5), 2010 ("D&H"). The D&H papers were not available offline
# while this file was written: values marked "D&H (approx.)" are recalled from them and should
# be checked against the papers; "assumed" = not from any source, picked as plausible.

model: sdm                        # rules: grasp_nodes.core.hand_description._SdmModel
fingers: [f0, f1, f2, f3]         # links <finger>_proximal/_distal, each with a piezo pad (§2.2)
finger_sides: {f0: -1, f1: -1, f2: 1, f3: 1}  # -x / +x side of the palm (two per side, stacked in z)
actuators: [tendon]               # one motor tendon through the pulley differential (Fig. 1.3)
sources: >-
  Fig. 1.3 (four fingers, one tendon, pulley differential), §2.2 (piezofilm pad in every
  link), §2.6 (grasper width 100 mm), D&H 2006/2010 (link length ratio, rest angles, soft base
  joint so the finger closes about the base first).
arm: wam                        # §2.4: the SDM hand on the planar WAM (config/sim.yaml)
arm_start: [0.0, -0.20, 0.075, 0.0]  # palm pose at load; assumed (§2.4 approach along +y)
mechanics:
  grasper_width_m: 0.10           # §2.6: "the width of the grasper (100mm)": read as the inner
                                  # aperture between the open fingertips (the widest object that
                                  # passes them). The finger base spacing is derived from it
                                  # (hand_description._SdmModel.base_spacing: 30 mm centre to centre here).
                                  # Layout constraints from the thesis (the D&H dimensions were
                                  # not available offline): §2.3 "close spacing of the proximal
                                  # finger links", distal links "wider spacing left to right";
                                  # §2.3 step g / §2.4: both the 48 mm tube and the 89 mm face of
                                  # the block are approached "until proximal contact", so the tube
                                  # must touch the proximal links before the (padless) palm (inner
                                  # base gap < R/cos(a) - R tan(a)) and the block must pass the
                                  # open fingertips and reach the proximal links (tips > 89 mm
                                  # apart). An earlier layout (25 deg splay, 45 deg distal, 100 mm
                                  # between the distal joints) converged the tips to 66 mm and
                                  # could not take the block (docs/status.md).
  finger_spacing_z_m: 0.05        # assumed: vertical spacing of the two finger pairs
  palm_mass_kg: 0.30              # assumed
  proximal_length_m: 0.070        # D&H (approx.): proximal link ~70 mm
  distal_length_m: 0.050          # D&H (approx.): distal/proximal length ratio ~0.7
  link_thickness_m: 0.012         # assumed
  link_height_m: 0.020            # assumed
  proximal_mass_kg: 0.025         # assumed (cast polyurethane link)
  distal_mass_kg: 0.015           # assumed
  proximal_rest_rad: 0.6109       # 35 deg splay outwards from the palm normal: derived (above):
                                  # the 48 mm tube meets the proximal links 7 mm short of the
                                  # palm, the 89 mm block face meets them 88 % along (D&H's
                                  # optimal rest angles are 25/45 deg in their own convention)
  distal_rest_rad: 0.5934         # 34 deg inwards w.r.t. the proximal link: the open distal links
                                  # stand ~parallel to the palm normal (derived, see above)
  proximal_range_rad: 1.9         # assumed mechanical range from rest
  distal_range_rad: 1.6           # assumed
  proximal_backbend_rad: 1.0      # assumed: the urethane flexure bends backwards (opening) too,
  distal_backbend_rad: 1.0        # against the same spring; no hard stop at the rest pose
  proximal_k_nm_per_rad: 0.04     # assumed magnitude; D&H: base joint much softer than distal
  distal_k_nm_per_rad: 0.20       # assumed; (k2/r2)/(k1/r1) = 8: base closes first (D&H)
  proximal_damping_nms_per_rad: 0.004   # assumed: damping ratio ~0.7 with the finger inertia
                                        # (urethane flexures are lossy; the fingers do not ring)
  distal_damping_nms_per_rad: 0.0022    # assumed: damping ratio ~0.7
  proximal_pulley_r_m: 0.008      # assumed tendon moment arm at the base joint
  distal_pulley_r_m: 0.005        # assumed tendon moment arm at the distal joint
  max_tension_n: 80.0             # assumed motor tendon tension limit (each finger: T/4)
  tension_tau_s: 0.02             # assumed first-order lag of the tendon motor
  series_k_n_per_m: 4000.0        # assumed series spring for actuator "position" mode
  spool_speed_m_s: 0.05           # assumed spool speed in "position" mode
  pad_friction: 1.0               # assumed: urethane fingerpads (pybullet multiplies mu)
  palm_friction: 0.5              # assumed
  contact_stiffness_n_per_m: 20000.0  # assumed: soft urethane pad (§2.2 compliant fingerpads,
                                      # sensor ~3 mm deep), E ~0.5 MPa x 1 cm^2 / 3 mm; the palm
                                      # is taken to be the same cast urethane (assumed)
  contact_damping_ns_per_m: 300.0     # assumed: ~critical for the ~5 kg arm on that spring
  servo_rate_hz: 20.0             # the tendon motor reports spool travel + tension at 20 Hz
flexure_sensor:                 # §3.2 phototransistor joint-angle sensor on every compliant
  type: phototransistor         # joint (model sim_bridge.sensors.flexure_optics); fed
  rate_hz: 100.0                # θx = joint angle from rest, θy = θz = 0 (revolute joints).
  unit_seeds:                   # rate assumed (ch. 3 gives none). One unit per joint, built
    f0_proximal_joint: 1        # from default_rng(seed) (= grasp calibrate-flexure --seed);
    f1_proximal_joint: 2        # per-unit calibrations: config/flexure_calibration.yaml
    f2_proximal_joint: 3        # `units.sdm`
    f3_proximal_joint: 4
    f0_distal_joint: 5
    f1_distal_joint: 6
    f2_distal_joint: 7
    f3_distal_joint: 8
