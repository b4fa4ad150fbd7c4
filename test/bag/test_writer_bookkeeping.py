"""BagWriter's per-file counts and time ranges are exact for any order of log times, and its
crash-safety flush runs when its owner asks a flush period after the last one (issue #17 made
the per-message path lean: file stats synced lazily, no clock read per message)."""

from __future__ import annotations

import time

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from grasp_nodes.bag.errors import BagError
from grasp_nodes.bag.reader import BagReader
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


def test_flush_if_due_flushes_a_period_after_the_last_flush_and_not_before(tmp_path):
    """metadata.yaml and the MCAP data on disk follow the writes once a flush period has
    passed since the last flush, whatever the log times (a clock stepped back an hour too)."""
    bag = tmp_path / "bag"
    writer = _writer(bag, flush_period_s=0.2)
    try:
        now = time.time_ns()
        for k in range(5):
            writer.write(TOPICS[k % 2], PAYLOAD, now - k * 3_600 * 10**9)
        assert writer.flush_if_due() is False  # the open's flush was < 0.2 s ago
        assert _metadata(bag)["message_count"] == 0
        time.sleep(0.25)
        assert writer.flush_if_due() is True
        assert _metadata(bag)["message_count"] == 5
        assert len(list(BagReader(bag).messages())) == 5  # readable before close
        writer.write(TOPICS[0], PAYLOAD, now)
        assert writer.flush_if_due() is False  # due again a period after that flush
    finally:
        writer.close()
    assert _metadata(bag)["message_count"] == 6


def test_an_idle_bag_is_not_rewritten(tmp_path):
    bag = tmp_path / "bag"
    with _writer(bag, flush_period_s=0.05) as writer:
        writer.write(TOPICS[0], PAYLOAD, 1)
        time.sleep(0.06)
        assert writer.flush_if_due() is True
        before = (bag / "metadata.yaml").stat().st_mtime_ns
        time.sleep(0.06)
        assert writer.flush_if_due() is False  # nothing written since the last flush
        assert (bag / "metadata.yaml").stat().st_mtime_ns == before


def test_write_reads_no_clock(tmp_path, monkeypatch):
    """The per-message path is the lookup and the mcap add (issue #17's recorder ratio):
    a clock read per message cost ~3 % of the bare writer's time."""
    import grasp_nodes.bag.recorder as recorder

    writer = _writer(tmp_path / "bag", flush_period_s=3600.0)

    class NoClock:
        def __getattr__(self, name):
            raise AssertionError(f"write() read time.{name}")

    monkeypatch.setattr(recorder, "time", NoClock())
    for k in range(10):
        writer.write(TOPICS[k % 2], PAYLOAD, k)
    monkeypatch.undo()
    writer.close()
    assert _metadata(tmp_path / "bag")["message_count"] == 10


@pytest.mark.parametrize("options", [{}, {"max_bag_duration_s": 1.0}], ids=["one", "split"])
def test_writing_to_a_closed_bag_is_an_error_not_a_silent_loss(tmp_path, options):
    writer = _writer(tmp_path / "bag", **options)
    writer.write(TOPICS[0], PAYLOAD, 1)
    writer.close()
    with pytest.raises(BagError, match="closed"):
        writer.write(TOPICS[0], PAYLOAD, 5 * 10**9)  # past a split's duration too
    assert _metadata(tmp_path / "bag")["message_count"] == 1


def test_counts_come_from_the_mcap_writers_statistics_and_say_so_when_they_move():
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
