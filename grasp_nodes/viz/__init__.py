"""Foxglove view of the graph: a Foxglove WebSocket server (foxglove-sdk) relaying the graph's
ROS 2 topics (live: nodes/viz_bridge_node.py; from a bag: viz/bag_view.py), batches unrolled
into per-sample plot channels (viz/unroll.py)."""
