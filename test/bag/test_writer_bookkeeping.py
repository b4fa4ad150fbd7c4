"""BagWriter's per-file counts and time ranges are exact for any order of log times, and its
crash-safety flush still runs at least every flush period of a live recorder (issue #17 made
the per-message path lean: file stats synced lazily, the clock read once per log-time period)."""

from __future__ import annotations

import itertools
import time

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from grasp_nodes.bag.recorder import BagWriter, WriterOptions

pytestmark = pytest.mark.unit
TOPICS = ("/a", "/b")
PAYLOAD = b"\x00\x01\x00\x00" + b"\x00" * 8  # a CDR header and an empty JointState-sized body


def _metadata(bag) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def _writer(bag, **options) -> BagWriter:
    writer = BagWriter(bag, WriterOptions(**options), metadata={})
    for topic in TOPICS:
        writer.add_topic(topic, "sensor_msgs/msg/JointState")
    return writer


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(TOPICS), st.integers(1, 10**12)), min_size=1,
                max_size=60))
def test_counts_and_time_range_are_exact_for_any_order(tmp_path_factory, messages):
    bag = tmp_path_factory.mktemp("w") / "bag"
    with _writer(bag) as writer:
        for topic, t in messages:
            writer.write(topic, PAYLOAD, t)
        assert writer.message_count == len(messages)
    meta = _metadata(bag)
    times = [t for _, t in messages]
    (only,) = meta["files"]
    assert only["message_count"] == meta["message_count"] == len(messages)
    assert only["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert only["duration"]["nanoseconds"] == max(times) - min(times)
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts == {topic: sum(1 for m, _ in messages if m == topic) for topic in TOPICS}


def test_split_files_each_keep_their_own_range(tmp_path):
    bag = tmp_path / "bag"
    times = [0, 3, 1, 7, 12, 10, 11, 25, 21]  # seconds; files of 10 s of log time
    with _writer(bag, max_bag_duration_s=10.0) as writer:
        for k, t in enumerate(times):
            writer.write(TOPICS[k % 2], PAYLOAD, int(t * 1e9))
    files = _metadata(bag)["files"]
    got = [(f["starting_time"]["nanoseconds_since_epoch"] / 1e9,
            f["duration"]["nanoseconds"] / 1e9, f["message_count"]) for f in files]
    # 12 s is 10 s after file 0's start: a new file, whose start then moves back to 10 s;
    # 25 s is 15 s after that start: a third file, which 21 s extends backwards
    assert got == [(0, 7, 4), (10, 2, 3), (21, 4, 2)]


def test_a_live_recorder_flushes_every_period(tmp_path):
    """Log time = wall clock (as the recorder node stamps it): metadata.yaml and the MCAP data
    on disk follow within about one flush period, before close."""
    bag = tmp_path / "bag"
    writer = _writer(bag, flush_period_s=0.2)
    try:
        seen = []
        for _ in range(12):
            writer.write(TOPICS[0], PAYLOAD, time.time_ns())
            seen.append(_metadata(bag)["message_count"])
            time.sleep(0.05)
        # 12 messages over ~0.6 s: at least two flushes after the first, none lagging > 0.2 s
        assert seen[-1] >= 12 - 5 and len(set(seen)) >= 3
    finally:
        writer.close()
    assert _metadata(bag)["message_count"] == 12


def test_a_slow_flush_does_not_push_the_next_one_a_period_late(tmp_path):
    """A flush that takes longer than the gap between messages (a loaded machine, a slow
    disk) still leaves the next one due a flush period after it, not two."""
    bag = tmp_path / "bag"
    writer = _writer(bag, flush_period_s=0.2)
    flushes: list[float] = []
    real_flush = writer.flush

    def slow_flush():
        time.sleep(0.02)
        real_flush()
        flushes.append(time.monotonic())

    writer.flush = slow_flush
    try:
        sent = [time.monotonic()]
        while sent[-1] - sent[0] < 1.5:
            writer.write(TOPICS[0], PAYLOAD, time.time_ns())
            time.sleep(0.001)
            sent.append(time.monotonic())
    finally:
        writer.close()
    gap = max(b - a for a, b in itertools.pairwise(sent))
    intervals = [b - a for a, b in itertools.pairwise(flushes)]
    assert intervals and max(intervals) <= 0.2 + 0.02 + 2 * gap + 0.01, (intervals, gap)
    assert len(intervals) >= 4


def test_a_clock_step_back_still_flushes(tmp_path):
    bag = tmp_path / "bag"
    writer = _writer(bag, flush_period_s=0.1)
    try:
        now = time.time_ns()
        writer.write(TOPICS[0], PAYLOAD, now)
        time.sleep(0.15)
        writer.write(TOPICS[0], PAYLOAD, now - 3_600 * 10**9)  # NTP stepped the clock back 1 h
        assert _metadata(bag)["message_count"] == 2
    finally:
        writer.close()


def test_counts_come_from_the_mcap_writers_statistics_and_say_so_when_they_move():
    from grasp_nodes.bag.errors import BagError
    from grasp_nodes.bag.recorder import MCAP_TESTED, writer_statistics

    class NoStatistics:  # an mcap-python whose Writer keeps its statistics elsewhere
        pass

    with pytest.raises(BagError, match=MCAP_TESTED):
        writer_statistics(NoStatistics())


def test_topic_count_is_current_between_flushes(tmp_path):
    with _writer(tmp_path / "bag", flush_period_s=3600.0) as writer:
        for k in range(5):
            writer.write(TOPICS[k % 2], PAYLOAD, 10 + k)
        assert (writer.topic_count("/a"), writer.topic_count("/b")) == (3, 2)
        with pytest.raises(KeyError):
            writer.topic_count("/never_added")
