"""The recorder keeps every message of a burst that arrives while its callback thread is held
(issue 16: the session-5 lockstep soak lost 7,012 /hand/joint_states, the simulator's only
two-per-tick topic, and DDS reported none of it lost)."""

from __future__ import annotations

import time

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


@pytest.mark.integration
def test_a_burst_that_arrives_while_the_callbacks_wait_is_recorded_whole(ros_domain, tmp_path):
    import rclpy
    from rclpy.experimental import EventsExecutor  # runtime.make_executor's, on our context
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from grasp_nodes.nodes.recorder_node import RecorderNode, drain

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=ros_domain,
               signal_handler_options=SignalHandlerOptions.NO)
    source = rclpy.create_node("burst_source", context=context)
    pub = source.create_publisher(JointState, TOPIC, QoSProfile(
        depth=WRITER_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
    writer = BagWriter(tmp_path / "bag")
    recorder = RecorderNode(writer, TopicSelection((TOPIC,)), context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(recorder)
    try:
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
    finally:
        executor.remove_node(recorder)
        recorder.destroy_node()
        source.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        writer.close()
        context.shutdown()
    stamps = []
    for m in BagReader(tmp_path / "bag").messages():
        stamps.append(int.from_bytes(m.data[8:12], "little"))  # header.stamp.nanosec
    assert stamps == list(range(BURST))  # every message, in order
