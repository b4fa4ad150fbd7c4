# The object class each grasping skill is meant for (thesis §6.2: a skill is a template grasp
# plus the basin of objects and offsets around it), read by grasp_nodes.core.object_classes.
#
# Units: m, kg, rad. Extents are of the object's footprint and height as it rests:
#   width  = its smaller horizontal extent, length = its larger one (length >= width),
#   height = its vertical extent; across_m (hand-frame classes only) = its extent along the
#   palm's x axis, across the fingers, at the hand's fixed yaw.
# Every number carries a `source`: a thesis section, a config file it is derived from, or
# "assumed" (with the reason). Some numbers were changed after a trial result was seen: the
# surface class' length minimum (22 -> 46 mm) and width maximum (100 -> 86 mm), the fingerwalk
# class and its basin, the SDM sphere minimum and friction-limited payload; docs/parameters.md lists each with the result that moved it (and any
# later one). A number not listed there was set before its results were looked at.
#
# `skills` maps a skill to its class and to the offset basin the generality benchmark
# (`grasp generality`) draws its offset trials from. Skills that share a class and a basin get
# the same sampled objects and offsets (the comparisons of issue #18: reactive vs feed-forward,
# contact-relative vs open-loop).

hands:
  ihy:
    payload_kg:
      fingertip:
        value: 0.39
        source: >-
          §5.2 eq. 5.1, m_max = 2 k dx_max / g at the nominal dx_max = 15 mm, with the model's
          fingertip stiffness k = 126 N/m (config/hands/ihy.yaml; the table `grasp budget`
          prints, grasp_nodes.experiments.presets.hand_mass_range)
      power:
        value: 1.5
        source: "§5.4.2: the compliant i-HY held the ~1.5 kg water bottle in a power grasp"
  sdm:
    payload_kg:
      power:
        value: 0.5
        friction_grip_n: 6.2
        source: >-
          value assumed: the thesis gives no SDM payload (the D&H papers were not available
          offline), the cap. friction_grip_n measured (session 12, after the seed-11/13 SDM
          losses above the friction limit: docs/parameters.md): m_max(mu) = mu F / g,
          F the summed contact normal force the 80 N close presses with while it lifts a
          probe object (grasp_nodes.experiments.sdm_grip_force,
          docs/generality/sdm_payload/grip_force.txt): 6.2-30 N over 80-100 mm cylinders,
          spheres and blocks, falling with size; the lowest, at the 100 mm grasper width, taken
          (0.19 kg at mu 0.3, the 0.5 kg cap from mu 0.79). Was 0.5 kg at every mu

defaults:
  mass_min_kg:
    value: 0.01
    source: "issue #18; §5.2: hands should grasp 'from a few grams (e.g. a pencil)'"
  mu:
    value: [0.3, 0.9]
    source: >-
      issue #18 (assumed; §5.2: 'often between 0.2 and 0.5 for many common objects'); the
      object's pybullet coefficient, multiplied with the finger pad's 1.0
  yaw_rad:
    value: [-3.141592653589793, 3.141592653589793]
    source: "assumed: objects lie in any orientation (§5.4.1, Alg. 2 step 2 aligns the hand)"

# How a perceived ObjectEstimate (equivalent ellipse of the segmented blob, §5.4.1) is
# compared with the class (`admits`): only an estimate clearly outside is refused.
perception:
  ellipse_factor:
    value: [0.8, 1.16]
    source: >-
      second moments (grasp_nodes/core/perception.py): the equivalent-ellipse axis is 1.155 x
      a rectangle's side, 1 x an ellipse's axis, 0.82 x an equilateral triangle's side
  tolerance:
    value: 0.10
    source: "assumed: relative segmentation error of an extent (a few pixels on 5 cm)"
  height_tolerance_m:
    value: 0.005
    source: "assumed: depth-camera error of the top face"

# How the benchmark samples a class (grasp_nodes.experiments.object_sampler).
sampling:
  density_kg_m3:
    value: [100.0, 8000.0]
    source: "assumed: foam to steel; bounds the mass a sampled size can have"

classes:
  surface:
    summary: "objects lying on a surface, wider than a finger, a few mm up to about a finger length tall"
    section: "§6.3.1-6.3.2, Fig. 6.2"
    hand: ihy
    grasp: fingertip
    shapes: [box, cylinder, mesh, compound]
    compounds: [L, T, rod]
    width_m:
      value: [0.022, 0.086]
      source: >-
        min: the finger width 22 mm (config/hands/ihy.yaml geometry.finger_width; §6.3.2 'the
        Surface Grasp cannot grasp objects smaller than the width of the fingers'); max
        derived: the preshaped fingertips (surface_grasp.preshape_travel_m = 4 mm) have their
        inner edges 52 mm from the palm centre (ihy_common.free_fingertip); less the Baxter
        arm's 9 mm horizontal error (config/sim.yaml) they straddle objects up to 2 x 43 mm
        wide and land on the table beside them (was 100 mm assumed: the palm width)
    length_m:
      value: [0.046, 0.15]
      source: >-
        min derived (session 3): the skill catches only when all three fingers touch, and f0 /
        f1 sit 25 mm either side of the thumb, 22 mm wide (config/hands/ihy.yaml finger_z,
        finger_width): an object must reach 14 mm to each side, plus the Baxter arm's 9 mm
        error (config/sim.yaml): 2 x 23 mm (was 22 mm: a cylinder 30 mm across, 30 mm tall,
        was missed at the nominal pose, 'f0, f1, f2 closed to the stop', a 40 mm one held);
        max assumed: up to 1.5 palm widths (the §6.3.1 allen wrench is 114.5 mm long)
    height_m:
      value: [0.005, 0.11]
      source: >-
        issue #18 / §6.3.1: 'from a few mm tall' (5 mm assumed) 'up to about a finger length'
        (proximal 65 + distal 45 mm, config/hands/ihy.yaml)

  pinch:
    summary: "small objects on a surface, narrower than a finger"
    section: "§6.3.2"
    hand: ihy
    grasp: fingertip
    shapes: [box, cylinder, sphere, mesh]
    width_m:
      value: [0.005, 0.022]
      source: "§6.3.2: narrower than a finger (22 mm, config/hands/ihy.yaml); 5 mm assumed"
    length_m:
      value: [0.005, 0.08]
      source: >-
        assumed: the pinch aligns with the major axis; longer objects twist out of the
        fingertips under their own weight (§6.3.2)
    height_m:
      value: [0.005, 0.045]
      source: "assumed: up to the distal link (45 mm, config/hands/ihy.yaml) the tips pinch"

  open_hand:
    summary: "objects that fit inside the open hand (spherical fingertip grasp)"
    section: "§5.4, §5.4.3-5.4.4"
    hand: ihy
    grasp: fingertip
    shapes: [box, cylinder, sphere, mesh, compound]
    compounds: [ring, L, stack]
    width_m:
      value: [0.022, 0.12]
      source: >-
        min assumed: a finger width (narrower objects are the pinch's); max assumed: about
        the 115 mm tape roll of §5.4.3 and the 107 mm cylinder of §5.4.4; the open tips are
        194 mm apart (config/hands/ihy.yaml open_splay 0.60), leaving room for the offsets
    length_m:
      value: [0.022, 0.12]
      source: "as width_m"
    height_m:
      value: [0.02, 0.12]
      source: >-
        min: about the 24 mm tape roll of §5.4.3 (the closes keep their closing sweep 15 mm
        above the table, ihy_common.pregrasp_height, so lower objects are met only by the
        tips' lowest arc); max assumed: with the tips at mid-height the palm stays >= 30 mm
        above the top

  fingerwalk:
    summary: "tool handles lying on the surface: round bars the power grasp wraps"
    section: "§6.3, §6.3.3"
    hand: ihy
    grasp: fingertip
    # Narrowed in session 5 (was box/cylinder/sphere/mesh, 30-80 mm, standing), from the
    # thesis: the walk shifts "an object from a fingertip pinch (useful for lifting objects off
    # supporting surfaces) to a power grasp against the palm (a stronger grasp more suited to
    # tool use)" (§6.3.3), and the power preshape is the one "for tool handles where fingers
    # don't collide" (§6.3). A standing round object is the spherical grasp's; in the power
    # preshape f0 / f1 (palm z +-25 mm) straddle one narrower than ~60 mm (measured: ejected,
    # docs/status.md "Fingerwalk (issue 18, session 5)"). Lying boxes (vertical walls) are
    # left out by §6.3.3's own bound ("surface patch geometry in a certain range"): measured,
    # they do not walk (no wedge on a vertical wall, session 4 finding 2; session 5 trial).
    shapes: [compound]
    compounds: [rod]
    width_m:
      value: [0.022, 0.054]
      source: >-
        min: a finger width (22 mm, config/hands/ihy.yaml; narrower objects are the pinch's,
        §6.3.2); max: the gap between the proximal links' inner faces at the palm (finger
        bases at +-35 mm less half the 16 mm finger thickness: 54 mm), through which the
        object must pass to reach the palm ("the object cannot move closer than the palm",
        §6.3.3)
    length_m:
      value: [0.08, 0.15]
      source: >-
        min: both walking fingers on the handle (f0 / f1 strips reach palm z +-36 mm: 72 mm,
        plus the arm's 9 mm error; basin_rules); max assumed: as the surface class
    height_m:
      value: [0.022, 0.054]
      source: "a lying rod: its diameter (as width_m)"

  sdm_grasper:
    summary: "upright objects the 100 mm grasper takes"
    section: "§2.4, §2.6"
    hand: sdm
    grasp: power
    frame: hand
    shapes: [box, cylinder, sphere, mesh, compound]
    compounds: [stack, L, T]
    across_m:
      value: [0.02, 0.10]
      source: "§2.6: 'limited by the width of the grasper (100mm)' (config/hands.yaml grasper_width_m)"
    shape_min_m:
      sphere:
        value: 0.0884
        source: >-
          derived (session 12, after the session-11 seed-11 results: docs/parameters.md):
          both SDM skills close at the §2.4 zero position, where a round object first touches
          the four proximal links at their 35 deg rest splay, so only the distal joints turn
          in the close, by at most (80 N / 4) x 5 mm / 0.2 N m/rad = 0.5 rad
          (config/hands/sdm.yaml); a sphere's section in the finger planes (+-25 mm, 20 mm
          tall links) is smaller than its radius, and below 88.4 mm across the distals at
          that limit end short of it (80 mm: 7.3 mm; grasp_nodes.experiments.sdm_reach):
          four near-side contacts, no envelope, the sphere drops out in the lift
          (docs/generality/sdm_round_objects/README.md)
    width_m:
      value: [0.02, 0.10]
      source: "assumed: from 20 mm (the thesis' objects: the 48 mm tube, the 38 mm block) to the grasper width"
    length_m:
      value: [0.02, 0.12]
      source: >-
        assumed: the fingers (70 + 50 mm links, config/hands.yaml) wrap an object about
        their length deep
    height_m:
      value: [0.08, 0.20]
      source: >-
        min derived: the palm is 80 mm tall (finger pairs 50 mm apart + 20 mm links + 10 mm,
        config/hands.yaml, sim_bridge/hands/sdm_hand.py); centred on the object's mid-height
        (§2.4 zero position) it clears the table only above that; max assumed: the thesis'
        objects stand upright in the mount (§2.4; 150 mm assumed in config/objects.yaml)

# Offset basins the benchmark draws its offset trials from (m, m, rad; the trial's offset).
# Rule basins (issue #18, thesis §6.2: the basin belongs to the mechanism AND the object) are
# computed per object from the simulated hand and the object's footprint, less the arm's error,
# by grasp_nodes.experiments.basin_rules (its docstring derives each rule); frame grasp = u
# along the closing fingers, v across them. Offsets are drawn in the outer half of one
# half-axis of the basin (basin_rules.EDGE_BAND), the rule fixed before any result was seen, so
# paired skills are compared where their mechanisms' margins decide. A static basin (no rule):
# frame object = dx along the object's length axis, dy along its width, rotated by the object's
# yaw into the world; hand = the trial's own offset frame (SDM: x across the palm, y along the
# approach, §2.4); shape box = uniform in the box, cross = on one axis at a time.
basins:
  ch2_reactive:
    rule: measured
    frame: hand
    shape: box
    x_m: [-0.14, 0.14]
    y_m: [-0.06, 0.07]
    yaw_rad: [0.0, 0.0]
    source: >-
      computed: docs/status.md `grasp reproduce ch2-cylinder / ch2-block` (session 2): the
      reactive grasp held over x +-140 mm (x >= 0 mirrored, §2.4), y -60...+70 mm on both
      objects (the tube grid's edges); feed-forward inside it: x +-100 (tube) / +-60 (block).
      Not bounded by the object's size: the §2.4 start is centred 100 mm in front and the
      straight-line approach sweeps the hand across the object (reactive on the 48 mm tube at
      x = +140 mm: first contact after 34 mm, held; session 3)
  surface_straddle:
    rule: surface_straddle
    frame: grasp
    source: >-
      computed per object (basin_rules): the preshaped tips (free_fingertip at
      surface_grasp.preshape_travel_m, 52 mm) land on the table beside the object,
      |u| <= min(52 mm - a/2, a/2 - reach) - e, reach = innermost point of the far tip's free path within the skill's 80 mm lift budget (basin_rules.far_reach: 69 mm past the palm centre); every finger's strip across the palm meets the object (the skill
      catches only when all three touch), |v| <= b/2 - 13 mm - e; e = 9 mm (Baxter offset +
      backlash, config/sim.yaml)
  open_hand_enclose:
    rule: open_hand_enclose
    frame: grasp
    source: >-
      computed per object (basin_rules): the open tips (free_fingertip at zero travel, 90.5 mm)
      start outside the object, |u| <= min(90.5 mm - a/2, a/2 - reach) - e, reach = innermost point of the far tip's free path while below the object's top at the pre-grasp palm height (basin_rules.far_reach); every finger's strip meets the
      object, |v| <= b/2 - 13 mm - e; e = 9 mm
  pinch_bracket:
    rule: pinch_bracket
    frame: grasp
    source: >-
      computed per object (basin_rules): the two pinching tips (bases at palm z +-25 mm,
      free_fingertip at pinch_grasp.preshape_travel_m) land on both sides of the object,
      |u| <= min(r_pinch - a/2, a/2 - reach) - e (r_pinch 20.6 mm; reach: the far tip's free path below the object's top); the pads (24 mm) stay on the object or over its centre,
      |v| <= max(b, 24 mm)/2 - e; e = 9 mm
  fingerwalk_pinch:
    rule: fingerwalk_pinch
    frame: grasp
    source: >-
      computed per object (basin_rules, session 12; replaces open_hand_enclose, the spherical
      closes' rule, after session 11's results: docs/parameters.md): u geometric, the skill's
      own closing sweep (palm at pregrasp_height "power") brings the near tip down beside the
      bar only if it is still outside it where it first reaches the bar's top,
      |u| <= min(r_top - a/2, a/2 - reach) - e; v torque, the pinch of the thumb (palm z 0) and
      either walker (+-25 mm) carries the bar's weight m g by friction mu N per contact and the
      pads' pitch moments (mu N l/2) with the palm v from the bar's centre of mass, N <= the
      servo-stall tip force (16.9 N), both walkers' strips on the bar; less e = 9 mm
skills:
  surface_grasp: {class: surface, basin: surface_straddle}
  pinch_grasp: {class: pinch, basin: pinch_bracket}
  contact_relative_close: {class: open_hand, basin: open_hand_enclose}
  open_loop_close: {class: open_hand, basin: open_hand_enclose}
  tactile_force_close: {class: open_hand, basin: open_hand_enclose}
  fingerwalk: {class: fingerwalk, basin: fingerwalk_pinch}
  reactive_align_grasp: {class: sdm_grasper, basin: ch2_reactive}
  feed_forward_grasp: {class: sdm_grasper, basin: ch2_reactive}
