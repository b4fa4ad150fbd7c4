"""Integration tests: record a live graph, read it with other tools, play it back, SIGKILL."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader

from grasp_nodes.bag.errors import CorruptBagError
from grasp_nodes.bag.reader import BagReader
from grasp_nodes.bag.repair import repair

pytestmark = pytest.mark.integration

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PY = sys.executable
TOPICS = ("/hand/piezo", "/hand/joint_states")


class Procs:
    """Started processes; every one is killed at teardown whatever happened."""

    def __init__(self, env):
        self.env = env
        self.procs: list[subprocess.Popen] = []

    def start(self, *args) -> subprocess.Popen:
        p = subprocess.Popen([PY, *args], cwd=ROOT, env=self.env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        self.procs.append(p)
        return p

    def kill_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
            for stream in (p.stdout, p.stderr):
                stream.close()


@pytest.fixture
def procs(env):
    ps = Procs(env)
    try:
        yield ps
    finally:
        ps.kill_all()


def wait_line(proc, word: str, timeout: float = 30.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if word in line:
            return line
        if not line and proc.poll() is not None:
            raise AssertionError(f"process ended before {word!r}: {proc.stderr.read()[-2000:]}")
    raise AssertionError(f"no {word!r} within {timeout} s")


def published_counts(publisher) -> dict[str, int]:
    out, err = publisher.communicate(timeout=60)
    counts = {}
    for line in out.splitlines():
        if line.startswith("published "):
            _, topic, n = line.split()
            counts[topic] = int(n)
    assert set(counts) == set(TOPICS), err[-2000:]
    return counts


def anyreader_counts(bag: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def mcap_ros2_decode(env, bag: Path) -> dict:
    files = sorted(str(p) for p in bag.glob("*.mcap"))
    clean = {k: v for k, v in env.items() if k != "PYTHONPATH"}  # no grasp_nodes on the path
    out = subprocess.run([PY, str(HERE / "mcap_decode_all.py"), *files], cwd="/", env=clean,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def recorded(env, tmp_path_factory):
    """One 3 s recording of the live graph: (bag, published counts, recorder stdout)."""
    bag = tmp_path_factory.mktemp("live") / "run"
    ps = Procs(env)
    try:
        rec = ps.start("-m", "grasp_nodes.nodes.recorder_node", "-o", str(bag),
                       "-e", "^/hand/", "-x", "servo", "--meta", "skill=test_grasp",
                       "--meta", "seed=3", "--compression", "lz4")
        pub = ps.start(str(HERE / "graph_publisher.py"), "3.0", "--wait-subs", "1")
        counts = published_counts(pub)
        time.sleep(0.5)
        rec.send_signal(signal.SIGINT)
        out, err = rec.communicate(timeout=30)
        assert rec.returncode == 0, err[-2000:]
    finally:
        ps.kill_all()
    return bag, counts, out


def test_published_equals_recorded_and_decodes_everywhere(env, recorded):
    bag, counts, out = recorded
    assert counts["/hand/joint_states"] >= 500 and counts["/hand/piezo"] >= 250  # 200/100 Hz
    assert "LOSS" not in out
    assert anyreader_counts(bag) == counts  # rosbags, schemas from the bag
    result = mcap_ros2_decode(env, bag)  # mcap_ros2, another process, no grasp_nodes
    assert result["error"] is None
    assert result["counts"] == counts
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == sum(counts.values())
    assert meta["custom_data"]["skill"] == "test_grasp"
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    assert set(qos) == set(TOPICS)  # regex kept /hand/*, nothing else
    assert all(q[0]["reliability"] == "reliable" for q in qos.values())
    run = BagReader(bag, strict=True).run_metadata()
    assert run["seed"] == "3" and run["package_version"]


def test_play_back_into_subscriber(env, recorded, procs):
    bag, counts, _ = recorded
    n = sum(counts.values())
    sub = procs.start(str(HERE / "graph_subscriber.py"), str(n), "40",
                      "/replay/piezo:grasp_interfaces/msg/PiezoArray",
                      "/hand/joint_states:sensor_msgs/msg/JointState")
    wait_line(sub, "ready")
    player = procs.start("-m", "grasp_nodes.nodes.player_node", str(bag), "--rate", "2",
                         "--remap", "/hand/piezo:=/replay/piezo", "--wait-for-subscribers", "30",
                         "--delay", "0.5")
    got = json.loads(wait_line(sub, "{", timeout=60))
    player.communicate(timeout=30)
    assert player.returncode == 0
    recorded_msgs = list(BagReader(bag).messages())
    decode = BagReader(bag).decoder()
    for topic, out_topic in (("/hand/piezo", "/replay/piezo"),
                             ("/hand/joint_states", "/hand/joint_states")):
        want = [decode(m).header.stamp for m in recorded_msgs if m.topic == topic]
        want = [s.sec * 10**9 + s.nanosec for s in want]
        arrivals = got[out_topic]
        assert [a[1] for a in arrivals] == want, topic  # every message, in recorded order
    # timing: at rate 2 the playback spans half the recorded span
    log_times = [m.log_time for m in recorded_msgs]
    rec_span = (log_times[-1] - log_times[0]) / 1e9
    all_arrivals = sorted(a[0] for v in got.values() for a in v)
    assert all_arrivals[-1] - all_arrivals[0] == pytest.approx(rec_span / 2, rel=0.15)


def test_player_waits_for_acks_at_the_end_and_says_when_a_reader_never_gives_them(
        env, recorded, procs):
    """At the bag's end the player waits (DRAIN_TIMEOUT_S at most) for its reliable readers to
    acknowledge the last messages before its node goes (ci13b: the last /replay/piezo message
    was lost when the node was destroyed with it in flight). A reader stopped with SIGSTOP
    never acknowledges: the player waits the timeout, warns, and still exits cleanly."""
    from grasp_nodes.nodes.player_node import DRAIN_TIMEOUT_S

    bag, counts, _ = recorded
    sub = procs.start(str(HERE / "graph_subscriber.py"), str(sum(counts.values())), "60",
                      "/replay/piezo:grasp_interfaces/msg/PiezoArray")
    wait_line(sub, "ready")
    player = procs.start("-m", "grasp_nodes.nodes.player_node", str(bag), "--rate", "0.5",
                         "--topics", "/hand/piezo", "--remap", "/hand/piezo:=/replay/piezo",
                         "--wait-for-subscribers", "30")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:  # the player's log (stderr): matched, now playing
        line = player.stderr.readline()
        assert line or player.poll() is None, "the player ended before playing"
        if "playing" in line:
            break
    time.sleep(0.5)  # some messages delivered and acknowledged; ~5.5 s of the bag to come
    sub.send_signal(signal.SIGSTOP)
    try:
        t0 = time.monotonic()
        _, err = player.communicate(timeout=60)
        waited = time.monotonic() - t0
    finally:
        sub.send_signal(signal.SIGCONT)
    assert player.returncode == 0, err[-2000:]
    assert "not every reader acknowledged the last messages" in err
    assert waited >= DRAIN_TIMEOUT_S * 0.9


def test_sigkilled_recorder_leaves_readable_bag_and_repair_restores(env, procs, tmp_path):
    bag = tmp_path / "killed"
    rec = procs.start("-m", "grasp_nodes.nodes.recorder_node", "-o", str(bag),
                      "--topics", *TOPICS, "--flush-period", "0.5")
    pub = procs.start(str(HERE / "graph_publisher.py"), "6.0", "--wait-subs", "1")
    wait_line(pub, "ready")
    time.sleep(3.0)
    rec.send_signal(signal.SIGKILL)
    rec.wait(timeout=10)
    with pytest.raises(CorruptBagError):
        BagReader(bag, strict=True).scan()
    reader = BagReader(bag)
    msgs = list(reader.messages())
    decode = reader.decoder()
    for m in msgs:
        decode(m)
    # 3 s at 300 msg/s, less at most ~1 flush period (0.5 s) and discovery slack
    assert len(msgs) >= 600
    other = mcap_ros2_decode(env, bag)  # a foreign streaming reader gets the same prefix
    assert sum(other["counts"].values()) == len(msgs), other
    result = repair(bag)
    assert result["messages"] == len(msgs)
    assert sum(anyreader_counts(bag).values()) == len(msgs)
    assert mcap_ros2_decode(env, bag)["error"] is None
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(msgs)


def test_player_services_and_clock(env, recorded, procs):
    import rclpy
    from grasp_interfaces.srv import SetRate
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    bag, counts, _ = recorded
    n = counts["/hand/joint_states"]
    player = procs.start("-m", "grasp_nodes.nodes.player_node", str(bag), "--start-paused",
                         "--topics", "/hand/joint_states", "--clock", "50",
                         "--wait-for-subscribers", "30")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("bag_test_client", context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    got: list[float] = []
    clocks: list[int] = []
    try:
        node.create_subscription(JointState, "/hand/joint_states",
                                 lambda m: got.append(time.monotonic()), 1000)
        node.create_subscription(Clock, "/clock", lambda m: clocks.append(
            m.clock.sec * 10**9 + m.clock.nanosec), 100)
        cli = {name: node.create_client(Trigger, f"/grasp_player/{name}")
               for name in ("pause", "resume", "play_next")}
        set_rate = node.create_client(SetRate, "/grasp_player/set_rate")

        def spin_for(seconds, until=lambda: False):
            end = time.monotonic() + seconds
            while time.monotonic() < end and not until():
                ex.spin_once(timeout_sec=0.02)

        def call(client, request):
            fut = client.call_async(request)
            spin_for(10.0, fut.done)
            assert fut.done(), "service did not answer"
            return fut.result()

        spin_for(30.0, lambda: all(c.service_is_ready() for c in cli.values()))
        assert set_rate.wait_for_service(timeout_sec=10.0)
        spin_for(1.0)
        assert got == []  # started paused: nothing plays
        assert clocks and len(set(clocks[-10:])) == 1  # paused clock stands still
        for k in range(3):
            assert call(cli["play_next"], Trigger.Request()).success
            spin_for(5.0, lambda k=k: len(got) >= k + 1)
        spin_for(0.5)
        assert len(got) == 3  # exactly one message per step
        assert not call(set_rate, SetRate.Request(rate=0.0)).success
        assert call(set_rate, SetRate.Request(rate=4.0)).success
        t_resume = time.monotonic()
        assert call(cli["resume"], Trigger.Request()).success
        spin_for(20.0, lambda: len(got) >= n)
        assert len(got) == n
        # The remaining ~3 s of bag at 4x take ~0.75 s. The player paces by sleeping, so it is
        # never ahead of 4x; a loaded machine (xdist on 2 cores) only makes it late, so the upper
        # bound is what 1x would take: the rate did change, without a tight wall-clock bound.
        elapsed = got[-1] - t_resume
        assert 3.0 / 4 - 0.15 <= elapsed < 3.0, elapsed
        assert clocks == sorted(clocks)  # /clock never runs backwards
        player.communicate(timeout=20)
        assert player.returncode == 0
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_player_skips_a_garbled_message_and_goes_on(env, procs, tmp_path):
    from bag.bagdata import joint_state
    from grasp_nodes.bag.recorder import BagWriter

    bag = tmp_path / "garbled"
    t0 = time.time_ns()
    with BagWriter(bag, metadata={}) as w:
        w.add_topic("/hand/joint_states", "sensor_msgs/msg/JointState")
        for k in range(50):
            t = t0 + k * 5_000_000
            data = joint_state(t, k) if k != 20 else b"\x00\x01\x00\x00" + b"\xff" * 40
            w.write("/hand/joint_states", data, t)
    sub = procs.start(str(HERE / "graph_subscriber.py"), "49", "30",
                      "/hand/joint_states:sensor_msgs/msg/JointState")
    wait_line(sub, "ready")
    player = procs.start("-m", "grasp_nodes.nodes.player_node", str(bag),
                         "--wait-for-subscribers", "30")
    got = json.loads(wait_line(sub, "{", timeout=60))
    _, err = player.communicate(timeout=30)
    assert len(got["/hand/joint_states"]) == 49  # all but the garbled one, none lost after it
    assert player.returncode == 1  # non-zero: something was skipped
    assert sum("skipped /hand/joint_states" in line for line in err.splitlines()) == 1


def test_recorder_reports_selection_that_never_appears(procs, tmp_path):
    rec = procs.start("-m", "grasp_nodes.nodes.recorder_node", "-o", str(tmp_path / "none"),
                      "--topics", "/no/such/topic", "--duration", "1.5")
    _, err = rec.communicate(timeout=60)
    assert rec.returncode == 2
    assert err.strip().splitlines()[-1].startswith("recorder_node: error: no topic matching")
