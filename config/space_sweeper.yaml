# space_sweeper node (grasp_nodes/nodes/space_sweeper_node.py), thesis §4.3.
/**/space_sweeper:  # in any namespace (docs/design.md "Names")
  ros__parameters:
    hand: test_finger              # §4.3.4 two-link compliant finger; other hands: first finger
    dims: 2                        # 2 = quadtree (§4.3.4), 3 = octree
    volume_min: [-0.1, -0.1, 0.0]  # m, target volume (Alg. 1 l.1); z used in 3D only
    volume_max: [0.1, 0.1, 0.15]
    min_node_size: 0.002           # m; §4.3.4 used 1 mm (the tracker resolution)
    contact_extent_threshold: 0.040  # m; §4.3.4: contact sets thresholded at a span of 40 mm
    link_radius: 0.0075            # m; half the 15 mm test-finger link (config/hands/test_finger.yaml)
    publish_rate_hz: 2.0           # /map/* rate (low: RViz/Foxglove)
    contact_wait_ticks: 5          # ticks a tick waits for its /contacts before mapped without
    frame_id: world
    frame_prefix: ""               # before frame_id ('left/'); graph.yaml: the namespace
    maps_dir: runs/maps            # save_map/load_map name files relative to this (read-only;
                                   # relative to the working directory, created at start)
