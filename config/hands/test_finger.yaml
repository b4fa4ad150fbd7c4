# The two-link compliant test finger of thesis §4.3.4 (Fig. 4.4): hand description, read by
# grasp_nodes.core.hand_description (model test_finger) and built by
# sim_bridge.hands.test_finger. Units: SI (m, kg, N, rad, s); "assumed" = not from any source.

model: test_finger                # rules: grasp_nodes.core.hand_description._TestFingerModel
fingers: [tf]                     # links tf_base, tf_distal; the sensed joint tf_joint
sources: >-
  §4.3.4, Fig. 4.4: two solid links joined by a compliant joint, angle across the joint read
  by sensors (trackers, 0.5 deg angular precision; here a joint-angle encoder), contact when
  the deflection passes 15 deg; moved by hand in the thesis (here an ideal arm). Dimensions and stiffness assumed.
arm: ideal                      # §4.3.4: "To eliminate arm control issues, the position of the
                                # finger was controlled manually": the arm with no imperfection
                                # (a stop freezes; was wam, whose braking stop of session 9
                                # moved the u-channel map: docs/parameters.md)
mechanics:
  base_length_m: 0.060            # assumed: link held by the arm
  distal_length_m: 0.060          # assumed
  link_width_m: 0.015             # assumed
  link_mass_kg: 0.03              # assumed
  joint_k_nm_per_rad: 0.05        # assumed: soft enough that a gentle touch deflects >15 deg
  joint_damping_nms_per_rad: 0.0005  # assumed
  joint_range_rad: 1.2            # assumed +-range of the compliant joint
  # stiff variant: the compliant joint becomes a fixed (locked) joint, same geometry (§5.4)
  encoder_resolution_rad: 0.008727   # 0.5 deg, §4.3.4 tracker angular precision
  friction: 0.5                   # assumed
