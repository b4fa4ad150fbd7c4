# contact_markers node parameters (grasp_nodes/nodes/contact_markers_node.py): the hand's
# contacts and taxel loads as visualization_msgs/MarkerArray on the URDF links (RViz, Foxglove).
/**/contact_markers:  # in any namespace (docs/design.md "Names")
  ros__parameters:
    hand: ihy                # at start; then the scene's hand (SimTick.hand)
    frame_prefix: ""         # before every link frame ('left/'): the simulator's
    publish_every: 5         # draw every 5th /contacts, /hand/taxels message (20 Hz of 100 Hz)
    min_size_m: 0.008        # contact sphere at unknown / no force
    max_size_m: 0.04
    metres_per_newton: 0.01  # contact sphere growth per N
    taxel_size_m: 0.008
    taxel_full_scale_n: 1.0  # drawn fully red; the simulated MPL115A2 taxel saturates near 0.9 N
