# The i-HY hand variant of thesis §6.3: hand description, read by
# grasp_nodes.core.hand_description (model ihy) and built by sim_bridge.hands.ihy_hand.IhyHand.
#
# Thesis: Jentoft, "Sensing and Control for Robust Grasping with Simple Hardware", §6.3 "Hand
# Hardware", §5.4.1-5.4.3, Figs. 5.6-5.9, 6.7. Hand design: Odhner et al., "A compliant,
# underactuated hand for robust manipulation", IJRR 2014 (thesis ref. [25]).
#
# Units: m, kg, rad, N, N*m, N*m/rad, N/m, s, Hz. Frames: the palm (= flange) frame of
# grasp_nodes.core.hand_port: origin at the centre of the palm surface, +y palm normal,
# +x across the palm. The two fingers (f0, f1) sit at +x, the thumb (f2) at -x.
#
# "assumed" = not given in the thesis; the number was chosen within the ranges the brief gives
# (the i-HY of Odhner et al. 2014: proximal ~60-70 mm, distal ~40-50 mm, palm ~100 mm) or so
# that the mechanism shows the behaviour §6.3 describes. Numbers moved after a trial result was
# seen are listed with that result in docs/parameters.md (open_splay among them).

model: ihy                 # rules: grasp_nodes.core.hand_description._IhyModel
fingers: [f0, f1, f2]      # links <finger>_proximal/_distal with taxel strips, palm taxels (§6.3)
thumb: f2                  # opposite the two others, at -x
preshape_fingers: [f0, f1] # the fourth motor turns these two about the palm normal (§6.3)

# Mounting and arm (sim_bridge.world.SimWorld.load_scene may override both):
# overhead = palm down, fingers pointing at the table: §5.4.1 (Fig. 5.6b: "a Baxter robot to
# position the hand for overhead grasps") and §6.3 (Algorithms 2-4 approach from above).
# side = palm normal horizontal (+y), as the SDM hand of §2.4.
mounting: overhead
arm: baxter                # §5.4.1: Baxter's series-elastic arm (profile in config/sim.yaml)
arm_start:                 # palm-centre pose [x, y, z, yaw] at load, per mounting (assumed)
  # overhead: palm 0.30 m above the table, so the open fingertips (reach ~0.10 m) clear every
  # catalog object (<= 0.15 m + mount plate); 0.20 m to the side of the origin so the hand does
  # not hide an object at the origin from the overhead camera (§5.4.1 Kinect)
  overhead: [0.0, -0.20, 0.30, 0.0]
  side: [0.0, -0.20, 0.10, 0.0]

geometry:
  palm_width: 0.100        # across the palm (x); assumed, ~100 mm (Odhner et al. 2014)
  palm_height: 0.090       # along z; assumed
  palm_thickness: 0.030    # behind the palm surface (-y); assumed
  palm_mass: 0.60          # palm + 4 servos (RX-28 is 72 g each, Robotis e-manual); assumed
  finger_x: 0.035          # |x| of the finger bases; assumed
  finger_z: 0.025          # |z| of the two fingers f0 (+z), f1 (-z); the thumb is at z = 0
  finger_width: 0.022      # along the joint axis; assumed
  finger_thickness: 0.016  # across the finger; assumed
  proximal_length: 0.065   # proximal link, pin joint to flexure start; ~60-70 mm (Odhner 2014)
  distal_length: 0.045     # flexure + fingertip; ~40-50 mm (Odhner 2014)
  flexure_length: 0.012    # elastomer flexure at the distal joint (no taxels there, §6.3)
  flexure_thickness: 0.004
  proximal_mass: 0.030     # 3D-printed link (§5.4.1 "3D printed version"); assumed
  distal_mass: 0.020       # assumed
  knuckle_mass: 0.010      # preshape gear/knuckle carrying a finger; assumed
  open_splay: 0.60         # finger tilt outward (away from the palm centre) at the open stop;
                           # derived from the §5.4.3 protocol (not given anywhere): the tape
                           # roll (115 mm) was grasped at 2 cm offsets "until the edges of the
                           # graspable region were discovered", so the open tips must clear it
                           # by a few grid steps: 0.60 rad -> tips ~194 mm apart, ~40 mm clear
                           # per side (0.40 rad cleared it by 13-20 mm: every +-40 mm cell
                           # failed by geometry for every controller; docs/status.md)
  proximal_max: 1.75       # proximal pin joint closing stop (from the open stop)
  distal_min: -0.50        # flexure hyper-extension limit
  distal_max: 1.70         # flexure bending limit
  twist_limit: 0.50        # |twist| limit; the §3.3 fibre sensor measures +-20 deg of twist

springs:
  k_prox: 0.05             # proximal return spring, N*m/rad; assumed
  preload_prox: 0.03       # proximal spring preload against the open stop, N*m; assumed
  c_prox: 0.005            # proximal joint viscous damping, N*m*s/rad; assumed
  k_dist: 0.60             # distal flexure bending stiffness, N*m/rad; assumed
  preload_dist: 0.0        # the flexure is straight when unloaded (no preload)
  c_dist: 0.002            # flexure damping (elastomer loss), N*m*s/rad; assumed
  k_twist: 0.80            # flexure twist, N*m/rad: GJ/EI = 4G/E = 4/3 for a thin rubber strip
                           # (J = w t^3/3, I = w t^3/12, G = E/3), so k_twist = 4/3 * k_dist
  c_twist: 0.0003          # N*m*s/rad; assumed

tendon:
  # Pulley radii: with k_prox/r_prox << k_dist/r_dist the tendon first closes the proximal
  # joint (low tension) and bends the flexure only once the proximal link is stopped (§6.3).
  r_prox: 0.010            # tendon moment arm at the proximal pin joint; assumed
  r_dist: 0.006            # tendon moment arm at the distal flexure; assumed
  k_tendon: 30000.0        # tendon stiffness, N/m (braided line ~0.25 m long); assumed
  c_tendon: 20.0           # tendon damping, N*s/m; assumed

servo:
  # Dynamixel RX-28 (Robotis e-manual): 193:1 gear, 3.7 N*m stall at 18.5 V, 85 rpm no load,
  # 0.29 deg resolution; thesis §6.3: servo encoders 0.3 deg sampled at 20 Hz; §5.4.1: driven
  # by a torque-limited PD position loop.
  r_spool: 0.010           # tendon spool radius; assumed
  stall_torque: 3.7        # N*m (RX-28 at 18.5 V)
  no_load_speed: 8.9       # rad/s (85 rpm)
  torque_limit: 1.2        # N*m, PD output limit; assumed (Robotis: continuous load <= ~1/3 stall)
  kp: 20.0                 # N*m/rad; assumed (~ torque limit over the RX compliance slope)
  kd: 0.0                  # N*m*s/rad (the RX-28 loop is proportional; back-EMF damps)
  rotor_inertia: 0.003     # reflected rotor inertia at the output, kg*m^2; assumed (~8e-8 * 193^2)
  resolution_deg: 0.3      # §6.3
  rate_hz: 20.0            # §6.3
  travel_min: 0.0          # spool travel command range, m
  travel_max: 0.045        # m (RX-28 300 deg range x r_spool = 0.052 m)

preshape:
  # Fourth motor: coupled rotation of f0, f1 about the palm normal (§6.3). 0 = power (fingers
  # parallel, opposing the thumb), pinch = pi/2 (the two fingers meet in the centre). The
  # spherical angle is computed from the geometry (f0/f1 close towards the finger-base centroid).
  torque_limit: 1.2        # N*m per finger joint; assumed
  max_speed: 8.9           # rad/s (RX-28 no-load speed)
  min: 0.0
  max: 1.5707963267948966

sensors:
  encoder_bits: 14         # §6.3: 14-bit magnetic encoders (AMS) on the proximal joints
  encoder_rate_hz: 200.0   # §6.3
  taxels_proximal: 5       # §6.3
  taxels_distal: 3         # §6.3
  taxels_palm: 5           # §6.3
  flexure:                 # §3.3 optical-fibre joint-angle sensor in every distal flexure
    type: fibre            # (§3.3.3: "integrated into the sensing system of the i-HY Hand",
                           # Fig. 3.13); model sim_bridge.sensors.flexure_optics
    rate_hz: 100.0         # assumed: ch. 3 gives no sample rate (one sample per 10 ms tick)
    unit_seeds:            # one physical unit per joint: its manufacturing variation is
      f0_distal_flex: 1    # default_rng(seed) (= grasp calibrate-flexure --seed); per-unit
      f1_distal_flex: 2    # calibrations in config/flexure_calibration.yaml `units.ihy`
      f2_distal_flex: 3

contact:
  finger_mu: 1.0           # rubber over-moulded taxel strips (§5.3); assumed
  palm_mu: 1.0             # assumed
