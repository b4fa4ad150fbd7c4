"""The recorder keeps every message of a burst that arrives while its callback thread is held
(issue 16: the session-5 lockstep soak lost 7,012 /hand/joint_states, the simulator's only
two-per-tick topic, and DDS reported none of it lost)."""

from __future__ import annotations

import time
from contextlib import contextmanager

import launch_fixtures
import pytest

from grasp_nodes.bag.reader import BagReader
from grasp_nodes.bag.recorder import BagWriter, TopicSelection

ros_domain = launch_fixtures.ros_domain

TOPIC = "/test_intake/joint_states"
# More than the 1000-deep reader queue the recorder had: with it the recorder got 1,000 of
# these (the oldest 1,500 dropped silently in its reader), and printed no LOSS.
BURST = 2500
WRITER_DEPTH = 5000  # the publisher keeps the whole burst: only the reader's queue can drop


def _spin_until(executor, done, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


@contextmanager
def in_process_recorder(ros_domain: int, bag, topics: tuple[str, ...], source_name: str):
    """(source node, RecorderNode of `topics` writing `bag`, its EventsExecutor) on a fresh
    context of the test's domain; everything destroyed and the bag closed on the way out."""
    import rclpy
    from rclpy.experimental import EventsExecutor  # runtime.make_executor's, on our context
    from rclpy.signals import SignalHandlerOptions

    from grasp_nodes.nodes.recorder_node import RecorderNode

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=ros_domain,
               signal_handler_options=SignalHandlerOptions.NO)
    source = rclpy.create_node(source_name, context=context)
    writer = BagWriter(bag)
    recorder = RecorderNode(writer, TopicSelection(topics), context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(recorder)
    try:
        yield source, recorder, executor
    finally:
        executor.remove_node(recorder)
        recorder.destroy_node()
        source.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        writer.close()
        context.shutdown()


@pytest.mark.integration
def test_a_burst_that_arrives_while_the_callbacks_wait_is_recorded_whole(ros_domain, tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from grasp_nodes.nodes.recorder_node import drain

    with in_process_recorder(ros_domain, tmp_path / "bag", (TOPIC,), "burst_source") as (
            source, recorder, executor):
        pub = source.create_publisher(JointState, TOPIC, QoSProfile(
            depth=WRITER_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        assert _spin_until(executor, lambda: TOPIC in recorder.received
                           and pub.get_subscription_count() == 1, 20.0), "no match"
        time.sleep(0.5)  # the reader's side of the match as well
        # the recorder's executor does not spin now: its callbacks wait, as when the process
        # is starved or its thread blocked, while DDS goes on receiving into the reader queue
        for k in range(BURST):
            msg = JointState(name=["j"], position=[float(k)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1, k
            pub.publish(msg)
        time.sleep(2.0)
        _spin_until(executor, lambda: recorder.received[TOPIC] >= BURST, 30.0)
        drain(executor, recorder)
        stats = recorder.stats()[TOPIC]
        assert stats == {"received": BURST, "written": BURST, "lost": 0}
    stamps = []
    for m in BagReader(tmp_path / "bag").messages():
        stamps.append(int.from_bytes(m.data[8:12], "little"))  # header.stamp.nanosec
    assert stamps == list(range(BURST))  # every message, in order


@pytest.mark.integration
def test_a_stopped_recorder_process_gets_the_simulators_stream_repaired_whole(ros_domain,
                                                                               tmp_path):
    """A recorder process stopped for 5 s (all its threads, DDS's too: a descheduled or
    SIGSTOPped process) while joint states stream at the encoders' 200 Hz: the simulator's
    sensor writer history (sim_bridge.node.SENSOR_QOS) still holds them, so reliable repair
    delivers every one. With the depth of 200 it had, 804 of these 1,600 were lost (DDS
    reported them; a 3 s stop lost only 2, when DDS still had its shared-memory transport)."""
    import os
    import signal
    import subprocess
    import sys

    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from grasp_nodes.dds import localhost_dds_env
    from sim_bridge.node import SENSOR_QOS

    env = localhost_dds_env(dict(os.environ, ROS_DOMAIN_ID=str(ros_domain),
                                 PYTHONUNBUFFERED="1"))
    rec = subprocess.Popen([sys.executable, "-m", "grasp_nodes.nodes.recorder_node", "-o",
                            str(tmp_path / "bag"), TOPIC], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=ros_domain,
               signal_handler_options=SignalHandlerOptions.NO)
    source = rclpy.create_node("stream_source", context=context)
    pub = source.create_publisher(JointState, TOPIC, SENSOR_QOS)
    n, rate_hz, stop_from, stop_s = 1600, 200.0, 200, 5.0
    try:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert pub.get_subscription_count() == 1, "the recorder never subscribed"
        time.sleep(0.5)
        t0 = time.monotonic()
        for k in range(n):
            if k == stop_from:
                rec.send_signal(signal.SIGSTOP)
                stopped_at = time.monotonic()
            if k > stop_from and time.monotonic() - stopped_at > stop_s and rec.poll() is None:
                rec.send_signal(signal.SIGCONT)
                stopped_at = float("inf")
            while time.monotonic() < t0 + k / rate_hz:
                time.sleep(0.001)
            msg = JointState(name=["j"], position=[float(k)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1, k
            pub.publish(msg)
        rec.send_signal(signal.SIGCONT)
        time.sleep(3.0)  # repairs
        rec.send_signal(signal.SIGINT)
        out, _ = rec.communicate(timeout=30)
    finally:
        if rec.poll() is None:
            rec.send_signal(signal.SIGCONT)
            rec.kill()
            rec.wait()
        source.destroy_node()
        context.shutdown()
    row = next(line.split() for line in out.splitlines() if line.startswith(TOPIC))
    assert row[1:] == [str(n), str(n), "0"], out[-1500:]  # received, written, lost
    assert "LOSS" not in out


@pytest.mark.integration
def test_in_step_only_once_every_topic_a_tick_lists_was_delivered(ros_domain, tmp_path):
    """GraphRecorder.wait_recording waits for "in step with": a matched reader alone let a
    trial start before the simulator's writers had matched the recorder (stop 27's CI: the bag
    began at tick 1). A tick whose listed sensor topic has delivered nothing is not enough."""
    from grasp_interfaces.msg import SimTick
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    tick_topic, sensor = "/step_ns/sim/tick", "/step_ns/hand/joint_states"
    tick = SimTick(tick=0, topics=["/hand/joint_states"], message_counts=[1])
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    with in_process_recorder(ros_domain, tmp_path / "bag", (tick_topic, sensor),
                             "step_source") as (source, recorder, executor):
        ticks = source.create_publisher(SimTick, tick_topic, qos)
        sensors = source.create_publisher(JointState, sensor, qos)
        assert _spin_until(executor, lambda: ticks.get_subscription_count() == 1
                           and sensors.get_subscription_count() == 1, 20.0), "no match"
        time.sleep(0.5)
        for _ in range(3):  # the held tick, re-sent, with its sensor topic still silent
            ticks.publish(tick)
            _spin_until(executor, lambda: False, 0.3)
        assert recorder.received[tick_topic] >= 1
        assert recorder.in_step == {}
        sensors.publish(JointState(name=["j"], position=[0.0]))
        ticks.publish(tick)
        assert _spin_until(executor, lambda: tick_topic in recorder.in_step, 10.0)
        assert recorder.in_step == {tick_topic: 0}


@pytest.mark.integration
def test_a_quiet_topics_last_burst_is_flushed_before_close(ros_domain, tmp_path):
    """The node flushes on a timer, not when the next message comes: a burst and then silence
    is on disk (metadata.yaml and MCAP data) within about a flush period, with the bag still
    open, as a SIGKILLed recorder would leave it. A flush checked per message left it unwritten
    until a next message or the close."""
    import yaml
    from sensor_msgs.msg import JointState

    bag = tmp_path / "bag"
    with in_process_recorder(ros_domain, bag, (TOPIC,), "quiet_source") as (
            source, recorder, executor):
        pub = source.create_publisher(JointState, TOPIC, 100)
        assert _spin_until(executor, lambda: TOPIC in recorder.received
                           and pub.get_subscription_count() == 1, 20.0), "no match"
        time.sleep(0.5)
        for k in range(50):
            pub.publish(JointState(name=["j"], position=[float(k)]))
        assert _spin_until(executor, lambda: recorder.received[TOPIC] == 50, 20.0)
        period = recorder.writer.options.flush_period_s

        def on_disk() -> int:
            meta = yaml.safe_load((bag / "metadata.yaml").read_text())
            return meta["rosbag2_bagfile_information"]["message_count"]

        assert _spin_until(executor, lambda: on_disk() == 50, 3 * period + 2.0)
        assert len(list(BagReader(bag).messages())) == 50


@pytest.mark.integration
def test_a_failing_flush_is_counted_and_retried_never_fatal(ros_domain, tmp_path):
    with in_process_recorder(ros_domain, tmp_path / "bag", (TOPIC,), "flush_source") as (
            _source, recorder, executor):
        def disk_full():
            raise OSError(28, "No space left on device")

        recorder.writer.flush_if_due = disk_full
        period = recorder.writer.options.flush_period_s
        end = time.monotonic() + period  # about FLUSH_CHECKS timer calls
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)  # raises if a callback's error escaped
        assert recorder.flush_failures >= 2
