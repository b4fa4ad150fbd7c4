"""Unit tests of the ROS-free playback core on a simulated clock (no ROS, no processes)."""

from __future__ import annotations

import pytest

from bag.bagdata import T0, write_bag
from grasp_nodes.bag.errors import BagError, TopicFilterError
from grasp_nodes.bag.player import Player, PlayOptions
from grasp_nodes.bag.reader import BagReader
from grasp_nodes.bag.recorder import TopicSelection

pytestmark = pytest.mark.unit


class FakeTime:
    """A monotonic clock that only moves when the player idles; hooks fire at given times."""

    def __init__(self):
        self.t = 100.0
        self.hooks: list[tuple[float, object]] = []

    def now(self) -> float:
        return self.t

    def idle(self, timeout: float) -> None:
        self.t += max(timeout, 1e-4)
        while self.hooks and self.hooks[0][0] <= self.t:
            self.hooks.pop(0)[1]()


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("play") / "b"
    counts = write_bag(path, 1.0)
    return path, counts


def run(bag_path, options, fake=None, validate=None):
    fake = fake or FakeTime()
    sent: list[tuple[float, str, int]] = []
    reader = BagReader(bag_path)
    player = Player(reader, options, publish=lambda topic, data: sent.append(
        (fake.now(), topic, len(data))), idle=fake.idle, validate=validate, now=fake.now)
    return player, sent, fake


def test_timing_follows_log_times_at_rate(bag):
    path, counts = bag
    for rate in (1.0, 2.0):
        player, sent, fake = run(path, PlayOptions(rate=rate))
        t_start = fake.now()
        stats = player.run()
        assert stats.published == counts
        assert len(sent) == sum(counts.values())
        msgs = list(BagReader(path).messages())
        for (t_pub, topic, _), m in zip(sent, msgs, strict=True):
            assert topic == m.topic
            due = t_start + (m.log_time - T0) / 1e9 / rate
            assert due - 1e-9 <= t_pub <= due + 1e-3  # never early, at most one idle step late


def test_filters_offset_delay_loop(bag):
    path, counts = bag
    player, sent, fake = run(path, PlayOptions(
        selection=TopicSelection(topics=("/clock",)), start_offset_s=0.5, delay_s=0.25, loop=False))
    t0 = fake.now()
    player.run()
    assert {s[1] for s in sent} == {"/clock"}
    assert len(sent) == counts["/clock"] // 2
    assert sent[0][0] >= t0 + 0.25
    player, sent, fake = run(path, PlayOptions(selection=TopicSelection(regex="clock"), loop=True))
    fake.hooks.append((fake.now() + 2.5, player.stop))
    stats = player.run()
    assert stats.loops == 3 and len(sent) > 2 * counts["/clock"]
    with pytest.raises(TopicFilterError):
        run(path, PlayOptions(selection=TopicSelection(exclude_regex=".*")))
    with pytest.raises(BagError):
        PlayOptions(rate=0)


def test_pause_step_resume_and_rate_change(bag):
    path, counts = bag
    player, sent, fake = run(path, PlayOptions(start_paused=True))
    t0 = fake.now()
    fake.hooks += [(t0 + 1.0, player.play_next), (t0 + 1.2, player.play_next),
                   (t0 + 2.0, lambda: player.set_rate(4.0)), (t0 + 2.0, player.resume)]
    player.run()
    assert len(sent) == sum(counts.values())
    assert t0 + 1.0 <= sent[0][0] < t0 + 1.1  # first message only when stepped
    assert t0 + 1.2 <= sent[1][0] < t0 + 1.3
    assert sent[2][0] >= t0 + 2.0
    # after resume at 4x the remaining ~1 s of bag plays in ~0.25 s
    assert sent[-1][0] - sent[2][0] == pytest.approx(0.25, abs=0.02)
    assert player.play_next() is False  # not paused any more


def test_bad_message_is_reported_and_skipped(bag):
    path, counts = bag
    calls = {"n": 0}

    def validate(msg):
        calls["n"] += 1
        if calls["n"] == 10:
            raise ValueError("garbled CDR")

    player, sent, _ = run(path, PlayOptions(), validate=validate)
    stats = player.run()
    assert len(stats.skipped) == 1 and "garbled" in stats.skipped[0]
    assert len(sent) == sum(counts.values()) - 1


def test_reprocess_feeds_processors_in_time_order(bag):
    from grasp_nodes.experiments.reprocess import bag_messages, reprocess

    path, counts = bag

    class CountJoints:
        def __init__(self):
            self.n = 0
            self.last_t = 0

        def process(self, topic, msg, t_ns):
            assert t_ns >= self.last_t
            self.last_t = t_ns
            if topic == "/hand/joint_states":
                self.n += 1
                if self.n % 100 == 0:
                    return [("/count", (self.n, msg.position[0]))]
            return None

        def finish(self):
            return [("/total", self.n)]

    out = list(reprocess(bag_messages(path, decode="rosbags"), [CountJoints()]))
    assert [o[1] for o in out if o[0] == "/total"] == [counts["/hand/joint_states"]]
    assert [o[1][0] for o in out if o[0] == "/count"] == [100, 200]
    assert out[0][1][1] == pytest.approx(0.99)  # 100th message: position 0.01 * 99


def test_bag_messages_rclpy_decoding(bag):
    from sensor_msgs.msg import JointState

    from grasp_nodes.experiments.reprocess import bag_messages

    path, _ = bag
    _topic, msg, t = next(bag_messages(path, TopicSelection(topics=("/hand/joint_states",))))
    assert isinstance(msg, JointState) and t == T0 and list(msg.name) == ["f0_proximal",
                                                                         "f1_proximal"]


def test_clock_published_at_rate_and_monotonic(bag):
    path, _ = bag
    fake = FakeTime()
    clocks: list[tuple[float, int]] = []
    player = Player(BagReader(path), PlayOptions(clock_hz=20.0, rate=0.5),
                    publish=lambda t, d: None,
                    idle=fake.idle, publish_clock=lambda ns: clocks.append((fake.now(), ns)),
                    now=fake.now)
    t0 = fake.now()
    player.run()
    wall = fake.now() - t0
    assert len(clocks) == pytest.approx(20.0 * wall, rel=0.1)  # ~2 s of bag at 0.5x: ~40
    stamps = [ns for _, ns in clocks]
    assert stamps == sorted(stamps)
    # /clock is bag time: it advances at the playback rate
    (w0, c0), (w1, c1) = clocks[1], clocks[-1]
    assert (c1 - c0) / 1e9 / (w1 - w0) == pytest.approx(0.5, rel=0.05)
