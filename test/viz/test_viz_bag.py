"""Bags in Foxglove (issue #15 part 2).

One bag of the default graph (config/graph.yaml, lockstep), recorded the way `grasp demo
--record`, `grasp launch --record` and `grasp trial --ros --record` record
(launch.recording.GraphRecorder: every topic, the recorder started once the graph is up): the
demo's, run once per test session (test/demo_cache.py; test_ros_path.py asserts what the demo
did and recorded). Checked with third-party readers only
(mcap + mcap-ros2-support, from the file's embedded schemas): the bag carries the robot model
and both TF topics, so Foxglove opened on the .mcap alone has the hand; /tf_static (transient
local) is in it once, at its start, although it was published before the recorder started.
Then `grasp viz --bag` (viz.bag_view.BagView) serves it to a `websockets` viewer with the same
channels as live, the playback bar's capability, and play/pause/seek applied to the player.
"""

from __future__ import annotations

import threading
import time

import pytest
from demo_cache import recorded_demo
from foxglove.websocket import PlaybackCommand, PlaybackStatus
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from grasp_nodes.bag.player import PlayOptions
from grasp_nodes.nodes.recorder_node import STATS_METADATA_NAME
from grasp_nodes.viz.bag_view import BagView
from grasp_nodes.viz.server import ServerOptions
from viz.foxglove_ws import watch

EARLY_TF_SHARE = 0.1  # the model is there by the first 10 % of the recorded /tf messages


@pytest.fixture(scope="module")
def graph_bag(tmp_path_factory):
    """The demo's bag (test/demo_cache.py): the demo's own checks are test_ros_path.py's."""
    _out, bag = recorded_demo(tmp_path_factory.mktemp("viz_bag"))
    return bag


def read_decoded(bag):
    mcaps = sorted(bag.glob("*.mcap"))
    assert len(mcaps) == 1
    with mcaps[0].open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(ch.topic, msg.log_time, dec)
                for _schema, ch, msg, dec in reader.iter_decoded_messages()]


def metadata_names(bag) -> set[str]:
    (mcap,) = sorted(bag.glob("*.mcap"))
    with mcap.open("rb") as f:
        return {m.name for m in make_reader(f).iter_metadata()}


@pytest.mark.integration
@pytest.mark.timeout(420)
def test_recorded_bag_alone_has_the_hand_model_and_frames(graph_bag):
    # the recorder closed the bag itself on the SIGINT (its stats record is written at close):
    # it was not killed at the end of its stop grace
    assert STATS_METADATA_NAME in metadata_names(graph_bag)
    decoded = read_decoded(graph_bag)
    by_topic: dict[str, list] = {}
    for topic, t, msg in decoded:
        by_topic.setdefault(topic, []).append((t, msg))
    # the model and the fixed frames are in the bag for (nearly) all of the hand's motion: a
    # viewer opened on the file alone shows the hand moving. Not "before the first /tf": the
    # recorder subscribes topic by topic as it discovers them, and a latched message came
    # after the tenth /tf once (by 0.4 ms) on a clean-clone CI run
    tfs = by_topic["/tf"]
    first_tf = tfs[int(EARLY_TF_SHARE * (len(tfs) - 1))][0]
    (t_desc, desc), = by_topic["/robot_description"]  # one latched message, at the start
    assert "<robot" in desc.data and "palm" in desc.data
    assert t_desc <= first_tf, "robot_description after the first 10 % of /tf"
    (t_static, static), = by_topic["/tf_static"]  # once, at the start (no scene change)
    assert t_static <= first_tf, "/tf_static after the first 10 % of /tf"
    frames = {t.child_frame_id for t in static.transforms}
    assert {"arm_base", "table", "overhead_camera"} <= frames
    assert len(by_topic["/tf"]) > 10
    moving = {t.child_frame_id for _, m in by_topic["/tf"][:1] for t in m.transforms}
    assert "palm" in moving | frames


@pytest.mark.integration
@pytest.mark.timeout(300)
def test_grasp_viz_bag_serves_the_bag_with_playback_control(graph_bag):
    view = BagView(str(graph_bag), ServerOptions(port=0), PlayOptions(rate=2.0),
                   log=lambda _line: None)
    player = threading.Thread(target=view.run, daemon=True)
    player.start()
    try:
        got = watch(view.server.url, 3.0)
        assert "playbackControl" in got.server_info["capabilities"], got.server_info
        for topic in ("/tf", "/tf_static", "/robot_description", "/hand/taxels"):
            ch = got.channels[topic]
            assert (ch["encoding"], ch["schemaEncoding"]) == ("cdr", "ros2msg")
        assert got.counts.get("/tf", 0) > 0, got.counts
        assert any(t.startswith("/viz/hand/taxels/") and n > 0 for t, n in got.counts.items())
        late = watch(view.server.url, 1.0, "^/(tf_static|robot_description)$")
        assert late.counts == {"/tf_static": 1, "/robot_description": 1}  # latched, as live

        paused = view.request(PlaybackCommand.Pause, 1.0, None, "p")
        assert paused.status == PlaybackStatus.Paused
        sent = view.published
        time.sleep(0.5)
        assert view.published == sent  # paused: nothing goes out
        target = view.start_ns + int(1e9)
        seek = view.request(PlaybackCommand.Play, 1.0, target, "s")
        assert seek.did_seek and seek.current_time == target
        deadline = time.monotonic() + 10
        while view.published == sent and time.monotonic() < deadline:
            time.sleep(0.05)
        assert view.published > sent  # playing again, from the seek
        assert abs(view.bag_now() - target) < 5e9
    finally:
        view.close()
        player.join(timeout=10)
    assert not player.is_alive()
