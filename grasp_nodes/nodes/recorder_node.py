"""rclpy recorder: discovers topics as they appear and writes them raw into a rosbag2 MCAP bag.

Subscriptions are generic (`raw=True`): messages stay CDR bytes and are never deserialized.
QoS adapts to the publishers like rosbag2's recorder: reliable only if every publisher is
reliable, transient_local only if every publisher is; the publishers' offered profiles are
recorded per topic. Topics without a publisher yet are retried at the next discovery pass.

Loss: every reader has a deep queue (SUBSCRIPTION_DEPTH: a stalled callback thread must not
drop what DDS already delivered, which no DDS status would report), messages DDS reports lost
to a reader (its writer moved on first) are counted per topic, and the queue is drained at the
stop. The table printed at the end has received / written / lost per topic and says LOSS if
any was lost; the exit code is then 1.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
from collections import ChainMap
from collections.abc import Sequence
from functools import partial

import rclpy
import yaml
from rclpy.event_handler import QoSMessageLostInfo, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from grasp_nodes.bag.errors import BagError, TopicFilterError
from grasp_nodes.bag.recorder import (
    INT64_MAX,
    BagWriter,
    TopicSelection,
    WriterOptions,
    duration_dict,
    run_metadata,
)
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.ros_names import in_namespace
from grasp_nodes.dds import localhost_dds_env
from grasp_nodes.nodes.bag_node_args import add_record_arguments, bag_node_main
from grasp_nodes.nodes.runtime import SPIN_PERIOD_S, make_executor, matching_qos
from grasp_nodes.nodes.topic_discovery import new_topics

# Reader queue per topic. Messages wait here (taken by DDS, not yet by the callback) whenever
# the recorder's Python thread falls behind; a KEEP_LAST queue that overflows drops its oldest
# message silently (DDS reports no "message lost": the reader did receive it). Measured
# (session 6, /tmp reproducer: a 10 s stall of the callback thread while 2,000 JointStates
# arrived): depth 1000 kept 1,001; KEEP_ALL kept ~5,000 of 8,000 (Fast DDS's default
# resource limit, as silent); depth 10,000 kept all. The simulator's /hand/joint_states carries
# two messages per tick, twice any other topic, so it is the first to overflow: the signature
# of the session-5 lockstep soak, which lost only joint_states. 20,000 absorbs a 100 s stall
# at the 200 Hz encoder rate in real time; memory is taken only by messages that queue (20
# readers at this depth cost the same RSS as at 1000).
SUBSCRIPTION_DEPTH = 20_000
DRAIN_IDLE_S = 0.2  # at stop: queued messages are written until none came for this long
DRAIN_MAX_S = 3.0  # ... or for at most this long (a live graph never goes quiet)
STATS_METADATA_NAME = "grasp_record_stats"
SIM_TICK_TYPE = "grasp_interfaces/msg/SimTick"
TICK_TOPIC = "/sim/tick"  # its stream key; in a namespace: /<ns>/sim/tick
FLUSH_CHECKS = 4  # flush checks per flush period: a flush lags its due moment < 1/4 period


def _policy_name(value) -> str:
    name = getattr(value, "name", str(value)).lower()
    return {"system_default": "system_default", "unknown": "unknown"}.get(name, name)


def _ns(duration) -> int:
    ns = int(getattr(duration, "nanoseconds", 0))
    return INT64_MAX if ns <= 0 or ns >= INT64_MAX else ns


def qos_to_dict(qos: QoSProfile) -> dict:
    """An rclpy QoSProfile as a rosbag2 v9 offered_qos_profiles entry."""
    return {"history": _policy_name(qos.history), "depth": int(qos.depth),
            "reliability": _policy_name(qos.reliability),
            "durability": _policy_name(qos.durability),
            "deadline": duration_dict(_ns(qos.deadline)),
            "lifespan": duration_dict(_ns(qos.lifespan)),
            "liveliness": _policy_name(qos.liveliness),
            "liveliness_lease_duration": duration_dict(_ns(qos.liveliness_lease_duration)),
            "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions)}


def adapted_qos(offered: list[QoSProfile]) -> QoSProfile:
    """Subscription QoS compatible with every publisher (rosbag2's adaptive QoS rule)."""
    return matching_qos(offered, SUBSCRIPTION_DEPTH)


class RecorderNode(Node):
    """Subscribe to every selected topic (as it appears) and write what arrives to `writer`."""

    def __init__(self, writer: BagWriter, selection: TopicSelection,
                 discovery_period_s: float = 0.1, node_name: str = "grasp_recorder",
                 **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self.writer = writer
        self.selection = selection
        self.received: dict[str, int] = {}
        self.dropped: dict[str, int] = {}
        self.lost: dict[str, int] = {}  # DDS "message lost": never delivered to this reader
        self.skipped: dict[str, str] = {}  # topic -> why it is not recorded
        self._subs: dict[str, object] = {}
        self._unmatched: dict[str, str] = {}  # subscribed, no publisher matched yet: its type
        self._tick_classes: dict[str, type] = {}  # SimTick topics not yet in step with
        self.in_step: dict[str, int] = {}  # SimTick topic -> the tick it got in step at
        self._discover()
        self._timer = self.create_timer(discovery_period_s, self._discover)
        # the bag's crash-safety flush runs on this timer, not per message: a quiet topic's
        # last burst is flushed too, and a write reads no clock (BagWriter.flush_if_due)
        self.flush_failures = 0
        self._flush_timer = self.create_timer(writer.options.flush_period_s / FLUSH_CHECKS,
                                              self._flush_if_due)

    def _discover(self) -> None:
        for new in new_topics(self, ChainMap(self._subs, self.skipped), self.selection.matches,
                              self._skip):
            topic = new.name
            try:
                self.writer.add_topic(topic, new.msgtype, [qos_to_dict(q) for q in new.offered])
            except BagError as exc:  # e.g. no .msg definition to embed
                self._skip(topic, str(exc))
                continue
            self.received[topic] = 0
            self.dropped[topic] = 0
            self.lost[topic] = 0
            events = SubscriptionEventCallbacks(message_lost=partial(self._on_lost, topic))
            self._subs[topic] = self.create_subscription(
                new.msg_class, topic, partial(self._on_message, topic), adapted_qos(new.offered),
                event_callbacks=events, raw=True)
            self._unmatched[topic] = new.msgtype
            if new.msgtype == SIM_TICK_TYPE:
                self._tick_classes[topic] = new.msg_class
        self._announce_matched()

    def _announce_matched(self) -> None:
        """Say "recording <topic>" once the subscription has matched a publisher, not when it
        is created: what a publisher sends before the match never reaches this reader, so
        GraphRecorder.wait_recording (which waits for these lines before a trial starts) must
        not return earlier (a trial's tick 0 was missed that way under load)."""
        for topic, msgtype in list(self._unmatched.items()):
            if self._subs[topic].get_publisher_count() > 0:
                del self._unmatched[topic]
                self.get_logger().info(f"recording {topic} [{msgtype}]")

    def _check_in_step(self, topic: str, data: bytes) -> None:
        """Say "in step with <tick topic>" once a tick arrives and every topic it lists has
        delivered a message: only a delivered message proves the *publisher's* side matched
        this reader (a matched reader alone does not: stop 27's CI lost a trial's tick 0 so),
        and a lockstep simulator re-sends its held tick, sensors first, until it is answered."""
        tick = deserialize_message(data, self._tick_classes[topic])
        namespace = topic.removesuffix(TICK_TOPIC) if topic.endswith(TICK_TOPIC) else ""
        listed = [in_namespace(t, namespace) for t in tick.topics]
        if all(self.received.get(t, 0) > 0 for t in listed):
            del self._tick_classes[topic]
            self.in_step[topic] = int(tick.tick)
            self.get_logger().info(f"in step with {topic} at tick {int(tick.tick)}: every "
                                   f"topic it lists received ({len(listed)})")

    def _skip(self, topic: str, why: str) -> None:
        self.skipped[topic] = why
        self.get_logger().warning(f"not recording {topic}: {why}")

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received[topic] += 1
        if self.received[topic] == 1:
            self.get_logger().info(f"receiving {topic} (first message)")
        if topic in self._tick_classes:
            self._check_in_step(topic, data)
        try:
            self.writer.write(topic, data, time.time_ns())
        except Exception as exc:  # a failed write is counted, never fatal
            self.dropped[topic] += 1
            if self.dropped[topic] == 1:
                self.get_logger().error(f"write failed on {topic}: {exc}")

    def _flush_if_due(self) -> None:
        try:
            self.writer.flush_if_due()
        except Exception as exc:  # e.g. a full disk: said once, retried, never fatal
            self.flush_failures += 1
            if self.flush_failures == 1:
                self.get_logger().error(f"flushing the bag failed: {exc}")

    def _on_lost(self, topic: str, info: QoSMessageLostInfo) -> None:
        first = self.lost[topic] == 0
        self.lost[topic] = int(info.total_count)
        if first:
            self.get_logger().error(f"DDS lost messages on {topic} before this recorder got "
                                    f"them ({self.lost[topic]} so far)")

    def stats(self) -> dict[str, dict[str, int]]:
        """Per topic: messages received from DDS, written to the bag, and reported lost by
        DDS (published, never delivered to this reader: e.g. its writer's history moved past
        them before this reader had them)."""
        return {t: {"received": n, "written": self.writer.topic_count(t),
                    "lost": self.lost.get(t, 0)}
                for t, n in self.received.items()}


def drain(executor, node: RecorderNode, idle_s: float = DRAIN_IDLE_S,
          max_s: float = DRAIN_MAX_S) -> None:
    """Write what DDS already delivered: spin until no message came for `idle_s` (or `max_s`
    passed). A recorder that stops at once loses its queue, which is the most recent part
    of the recording, exactly what a stopped soak or trial wants to see."""
    end = time.monotonic() + max_s
    last_total, last_change = -1, time.monotonic()
    while (now := time.monotonic()) < end and now - last_change < idle_s:
        executor.spin_once(timeout_sec=idle_s / 4)
        total = sum(node.received.values())
        if total != last_total:
            last_total, last_change = total, time.monotonic()


def format_stats(stats: dict[str, dict[str, int]], skipped: dict[str, str]) -> str:
    lines = [f"{'topic':40s} {'received':>9s} {'written':>9s} {'lost':>7s}"]
    for t, s in sorted(stats.items()):
        lines.append(f"{t:40s} {s['received']:9d} {s['written']:9d} {s.get('lost', 0):7d}")
    rec = sum(s["received"] for s in stats.values())
    wr = sum(s["written"] for s in stats.values())
    lost = sum(s.get("lost", 0) for s in stats.values())
    lines.append(f"{'total':40s} {rec:9d} {wr:9d} {lost:7d}"
                 + ("" if rec == wr and not lost else "  LOSS"))
    lines += [f"not recorded: {t}: {why}" for t, why in sorted(skipped.items())]
    return "\n".join(lines)


def record(output: str, selection: TopicSelection, options: WriterOptions,
           metadata: dict[str, str] | None = None, duration_s: float = 0.0,
           ros_args: Sequence[str] | None = None, stop: threading.Event | None = None) -> dict:
    """Record until SIGINT/SIGTERM, `stop`, or `duration_s` (>0); returns the final stats."""
    writer = BagWriter(output, options, run_metadata(metadata))
    localhost_dds_env()
    rclpy.init(args=list(ros_args or []), signal_handler_options=SignalHandlerOptions.NO)
    stop = stop or threading.Event()
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    node = RecorderNode(writer, selection)
    executor = make_executor([node])
    executor.add_node(node)
    deadline = time.monotonic() + duration_s if duration_s > 0 else None
    try:
        while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
        drain(executor, node)
    finally:
        stats = node.stats()
        writer.add_metadata(STATS_METADATA_NAME, {
            f"{t}/{k}": str(v) for t, s in stats.items() for k, v in s.items()})
        writer.close()
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        if rclpy.ok():
            rclpy.shutdown()
    print(format_stats(stats, node.skipped), flush=True)
    if not selection.selects_all and not stats:
        raise BagError(f"no topic matching the selection appeared; nothing recorded in {output}")
    return {"topics": stats, "skipped": dict(node.skipped)}


def run_record(args) -> int:
    topics = tuple(args.topics_pos) + tuple(args.topics)
    if args.all and (topics or args.regex):
        raise TopicFilterError("--all cannot be combined with topics or --regex")
    selection = TopicSelection(topics, args.regex, args.exclude_regex,
                               args.include_hidden_topics)
    options = WriterOptions(compression=args.compression, chunk_size=args.chunk_size,
                            flush_period_s=args.flush_period, max_bag_size=args.max_bag_size,
                            max_bag_duration_s=args.max_bag_duration)
    output = args.output or time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    meta = meta_file(args.meta_file) if args.meta_file else {}
    meta.update(dict(args.meta))
    result = record(output, selection, options, meta, args.duration,
                    getattr(args, "ros_args", None))
    lost = sum(s["received"] - s["written"] + s["lost"] for s in result["topics"].values())
    return 1 if lost else 0


def meta_file(path: str) -> dict[str, str]:
    """Top-level keys of a YAML/JSON mapping, values as JSON text (parameters, offsets...)."""
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"--meta-file {path}: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"--meta-file {path}: expected a mapping, got {type(data).__name__}")
    return {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in data.items()}


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: `recorder_node [record options] [--ros-args ...]`."""
    return bag_node_main("recorder_node", __doc__.splitlines()[0], add_record_arguments,
                         run_record, argv)


if __name__ == "__main__":
    sys.exit(main())
