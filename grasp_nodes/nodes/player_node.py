"""rclpy player: publishes a bag's raw messages with their recorded QoS and timing.

Services (std_srvs/Trigger unless noted): ~/pause, ~/resume, ~/play_next,
~/set_rate (grasp_interfaces/srv/SetRate). With --clock HZ, /clock (rosgraph_msgs/Clock)
carries the playback time. Services are served between messages (the executor spins while the
player waits), so a paused player still answers.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Sequence

import rclpy
from grasp_interfaces.srv import SetRate
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from grasp_nodes.bag import typestore
from grasp_nodes.bag.errors import BagError, UnknownTypeError
from grasp_nodes.bag.player import Player, PlayOptions, selected_topics
from grasp_nodes.bag.reader import BagMessage, BagReader
from grasp_nodes.bag.recorder import TopicSelection
from grasp_nodes.dds import localhost_dds_env
from grasp_nodes.nodes.bag_node_args import add_play_arguments, bag_node_main
from grasp_nodes.nodes.runtime import SPIN_PERIOD_S, make_executor

PUBLISHER_DEPTH = 100
MATCH_SETTLE_S = 0.3  # after every publisher sees a subscriber (wait_for_subscribers)
# at the end of the bag: how long a reliable publisher may wait for its readers' acks before
# the node is destroyed (destroying it first drops what is still in flight: the last message)
DRAIN_TIMEOUT_S = 2.0


def qos_from_recorded(profiles: list[dict]) -> QoSProfile:
    """Publisher QoS from the recorded offered profiles (rosbag2 player's rule)."""
    reliable = bool(profiles) and all(p.get("reliability") == "reliable" for p in profiles)
    latched = bool(profiles) and all(p.get("durability") == "transient_local" for p in profiles)
    depth = max([int(p.get("depth", 0) or 0) for p in profiles] + [PUBLISHER_DEPTH])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable or not profiles
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


class PlayerNode(Node):
    """Owns the publishers and services; `Player` (ROS-free) decides what to send when."""

    def __init__(self, reader: BagReader, options: PlayOptions, executor,
                 node_name: str = "grasp_player"):
        super().__init__(node_name)
        self._executor = executor
        self._classes: dict[str, type] = {}
        self._pubs: dict[str, object] = {}
        self.player = Player(reader, options, self._publish, self._idle, self._validate,
                             self._publish_clock)
        self.unplayable: dict[str, str] = {}
        for topic, info in self.player.topics.items():
            try:
                cls = typestore.message_class(info.msgtype)
            except UnknownTypeError as exc:
                self.unplayable[topic] = str(exc)
                self.get_logger().error(f"cannot play {topic}: {exc}")
                continue
            self._classes[topic] = cls
            self._pubs[topic] = self.create_publisher(
                cls, self.player.out_topic(topic), qos_from_recorded(info.qos))
        if not self._pubs:
            raise UnknownTypeError(f"nothing playable in {reader.path}: {self.unplayable}")
        self._clock_msg = Clock
        self._clock_pub = (self.create_publisher(Clock, "/clock", 10)
                           if options.clock_hz > 0 else None)
        self.create_service(Trigger, "~/pause", self._srv(self.player.pause, "paused"))
        self.create_service(Trigger, "~/resume", self._srv(self.player.resume, "resumed"))
        self.create_service(Trigger, "~/play_next", self._on_play_next)
        self.create_service(SetRate, "~/set_rate", self._on_set_rate)

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Spin until every publisher has a matched subscriber (or timeout); True if all do."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in self._pubs.values()):
                # the count rises when this side discovers the reader; the reader may match
                # this writer a moment later, and a volatile reader misses what was sent
                # before that (a lost first message under load): let discovery settle
                settle = time.monotonic() + MATCH_SETTLE_S
                while time.monotonic() < settle:
                    self._executor.spin_once(timeout_sec=0.02)
                return True
            self._executor.spin_once(timeout_sec=SPIN_PERIOD_S)
        return timeout_s <= 0

    def drain(self, timeout_s: float = DRAIN_TIMEOUT_S) -> bool:
        """Wait until every reliable publisher's messages are acknowledged by its readers (at
        most `timeout_s` in all); True if they all were. Best-effort ones return at once."""
        deadline = time.monotonic() + timeout_s
        acked = True
        for topic, pub in self._pubs.items():
            left = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                acked = False
                self.get_logger().warning(
                    f"{topic}: not every reader acknowledged the last messages within "
                    f"{timeout_s:.1f} s of the end; they may have missed some")
        return acked

    # -- Player callbacks

    def _publish(self, topic: str, data: bytes) -> None:
        pub = self._pubs.get(topic)  # created on the remapped name
        if pub is None:
            raise UnknownTypeError(f"{topic}: {self.unplayable.get(topic, 'no publisher')}")
        pub.publish(data)

    def _validate(self, msg: BagMessage) -> None:
        cls = self._classes.get(msg.topic)
        if cls is not None:
            deserialize_message(msg.data, cls)

    def _publish_clock(self, bag_ns: int) -> None:
        if self._clock_pub is not None:
            m = self._clock_msg()
            m.clock.sec, m.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
            self._clock_pub.publish(m)

    def _idle(self, timeout: float) -> None:
        self._executor.spin_once(timeout_sec=timeout)

    # -- services

    def _srv(self, action, word: str):
        def handle(_request, response):
            action()
            response.success, response.message = True, word
            return response

        return handle

    def _on_play_next(self, _request, response):
        response.success = self.player.play_next()
        response.message = "stepping" if response.success else "not paused"
        return response

    def _on_set_rate(self, request, response):
        try:
            self.player.set_rate(float(request.rate))
        except BagError as exc:
            response.success, response.message = False, str(exc)
        else:
            response.success, response.message = True, f"rate {request.rate}"
        return response


def play(bag: str, options: PlayOptions, ros_args: Sequence[str] | None = None,
         stop: threading.Event | None = None) -> dict:
    """Play `bag` until its end (or forever with loop) or SIGINT/SIGTERM; returns stats."""
    reader = BagReader(bag, strict=not options.allow_damaged)
    topics = selected_topics(reader, options.selection)  # bag/filter errors before ROS setup
    unknown = {}
    for topic, info in topics.items():
        try:
            typestore.message_class(info.msgtype)
        except UnknownTypeError as exc:
            unknown[topic] = str(exc)
    if len(unknown) == len(topics):
        raise UnknownTypeError(f"nothing playable in {bag}: {'; '.join(unknown.values())}")
    localhost_dds_env()
    rclpy.init(args=list(ros_args or []), signal_handler_options=SignalHandlerOptions.NO)
    executor = make_executor()
    node = None
    try:
        node = PlayerNode(reader, options, executor)
        executor.add_node(node)
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, lambda *_: node.player.stop())
        if stop is not None:
            threading.Thread(target=lambda: (stop.wait(), node.player.stop()), daemon=True).start()
        matched = node.wait_for_subscribers(options.wait_for_subscribers_s)
        node.get_logger().info(
            f"playing {bag} at rate {options.rate:g}: {len(node.player.topics)} topic(s)"
            + ("" if matched else " (not every topic has a subscriber yet)"))
        stats = node.player.run().as_dict()
        stats["unplayable"] = dict(node.unplayable)
        node.drain()
    finally:
        if node is not None:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        if rclpy.ok():
            rclpy.shutdown()
    for line in stats["skipped"] + stats["issues"]:
        print(line, file=sys.stderr)
    print("published " + ", ".join(f"{t}: {n}" for t, n in stats["published"].items()),
          flush=True)
    return stats


def run_play(args) -> int:
    if args.rate <= 0:
        raise BagError(f"--rate must be > 0, got {args.rate}")
    options = PlayOptions(
        rate=args.rate, loop=args.loop,
        selection=TopicSelection(tuple(args.topics), args.regex, args.exclude_regex, True),
        remap=dict(args.remap), clock_hz=args.clock, start_offset_s=args.start_offset,
        start_paused=args.start_paused, delay_s=args.delay, validate=not args.no_validate,
        allow_damaged=args.allow_damaged, wait_for_subscribers_s=args.wait_for_subscribers)
    stats = play(args.bag, options, getattr(args, "ros_args", None))
    return 1 if stats.get("skipped") else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: `player_node BAG [play options] [--ros-args ...]`."""
    return bag_node_main("player_node", __doc__.splitlines()[0], add_play_arguments, run_play,
                         argv)


if __name__ == "__main__":
    sys.exit(main())
