"""`viz_bridge` node: the live graph in Foxglove, over foxglove-sdk's WebSocket server.

Every topic of the graph (as it appears; `exclude_regex` leaves some out) is relayed to the
viewer as it came off DDS: a `raw=True` subscription hands over the CDR bytes, the channel
carries the type's `ros2msg` definition (the text the recorder embeds in MCAP), so Foxglove
decodes /robot_description, /tf, /tf_static, markers, the camera image and every sensor topic
with its ROS schema. Batch topics (PiezoArray, TaxelArray, WrenchBatch) are also unrolled
into one JSON plot message per sample (grasp_nodes/viz/unroll.py), while a viewer subscribes
to them.

Why the graph never waits for a viewer: the relay's readers are best effort (transient local
+ reliable only where the publisher latches: /robot_description, /tf_static), so no graph
writer keeps history or resends for them; `Channel.log` never blocks (foxglove-sdk keeps at
most `backlog` messages per viewer and drops the oldest); and the node is its own process.
A slow viewer therefore loses viewer frames, and the relay at worst loses its own DDS
samples: the graph's other readers and the lockstep simulation do not see it. What remains is
CPU: on a machine with few cores the relay's work (and the viewer's) competes with the
simulation, so the node lowers its own priority (`nice`, default +10) and, being best effort,
drops rather than falls behind (bench/bench_viz.py measures the tick rate with and without a
subscribed viewer).

Services: the skills' ROS services (/skills/<name>, /skills/cancel; `services_regex`) are
offered as Foxglove services (the app's "Service Call" panel): request and response schemas
are the .srv halves as ros2msg (viz/services.py), the viewer's CDR request is passed to the
ROS service and its CDR answer back. foxglove-sdk runs each call on a thread of its own, so a
skill call that lasts minutes holds neither the relay nor other viewers. Actions are not
offered: the Foxglove protocol has no actions (a viewer runs a skill through its service and
watches /skills/state).

The server binds `host` (127.0.0.1) : `port` (8765); a non-loopback host is refused unless
`allow_non_loopback` is true. A bad host/port stops the node at start with ConfigError.
"""

from __future__ import annotations

import importlib
import os
import re
import threading
import time
from collections import ChainMap
from functools import partial

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message, serialize_message

from grasp_nodes.bag.errors import UnknownTypeError
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.param_schema import ParamSchema, ParamSpec
from grasp_nodes.nodes.param_declare import declare_schema
from grasp_nodes.nodes.runtime import matching_qos, node_main
from grasp_nodes.nodes.topic_discovery import new_topics
from grasp_nodes.viz.server import (
    DEFAULT_BACKLOG,
    DEFAULT_HOST,
    DEFAULT_PORT,
    ServerOptions,
    VizServer,
)
from grasp_nodes.viz.services import srv_schemas
from grasp_nodes.viz.unroll import BATCH_TYPES, plot_prefix, unroll

RELAY_DEPTH = 50  # per topic; a full queue drops the relay's oldest sample, nobody else's


def _check_regex(value: str) -> None:
    try:
        re.compile(value)
    except re.error as exc:
        raise ConfigError(f"not a regular expression: {exc}") from None


PARAMS = ParamSchema("viz_bridge", (
    ParamSpec("host", DEFAULT_HOST, "address the Foxglove WebSocket server binds",
              read_only=True, source="loopback only unless allow_non_loopback"),
    ParamSpec("port", DEFAULT_PORT, "its TCP port (0 = any free port)", lo=0, hi=65535,
              read_only=True, source="Foxglove's default WebSocket port"),
    ParamSpec("allow_non_loopback", False, "allow a host that is not a loopback address",
              read_only=True),
    ParamSpec("backlog", DEFAULT_BACKLOG, "messages queued per viewer before the oldest drop",
              lo=1, hi=1_000_000, read_only=True, source="foxglove-sdk's default"),
    ParamSpec("exclude_regex", "^/(rosout|parameter_events)$",
              "topics matching this are not relayed", read_only=True, rule=_check_regex,
              rule_text="a Python regular expression"),
    ParamSpec("services_regex", r"^/skills/(?!scene_change$)[a-z_]+$",
              "ROS services offered to viewers as Foxglove services, matched against the name "
              "inside this node's namespace (default: the skills and /skills/cancel of its "
              "graph; never the simulator's /skills/scene_change handshake)",
              read_only=True, rule=_check_regex, rule_text="a Python regular expression"),
    ParamSpec("service_timeout_s", 900.0, "longest wait for a relayed service's answer, s "
              "(a skill call answers when the skill has ended)", lo=1.0, hi=86_400.0,
              read_only=True),
    ParamSpec("unroll", True, "per-sample plot channels for batch topics"),
    ParamSpec("nice", 10, "niceness added to this process at start (0 = none): the relay "
              "yields the CPU to the graph and drops for the viewer when short of it; set 0 "
              "when composing it into one process with other nodes", lo=0, hi=19,
              read_only=True, source="bench/bench_viz.py (2 shared cores)"),
    ParamSpec("discovery_period_s", 0.5, "how often new topics are looked for, s",
              lo=0.05, hi=60.0, read_only=True),
))


def _service_class(srvtype: str) -> type:
    pkg, sub, name = srvtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{sub}"), name)
    except (ImportError, AttributeError) as exc:
        raise UnknownTypeError(f"no Python class for service type {srvtype}: {exc}") from None


def relay_qos(offered: list[QoSProfile]) -> QoSProfile:
    """Best effort, except latched topics (reliable + transient local: their last message)."""
    return matching_qos(offered, RELAY_DEPTH, best_effort_unless_latched=True)


class VizBridgeNode(Node):
    """Relay the graph's topics to Foxglove (ros2msg/CDR) with per-sample plot channels."""

    def __init__(self, **kwargs) -> None:
        super().__init__("viz_bridge", **kwargs)
        declare_schema(self, PARAMS)
        p = {name: self.get_parameter(name).value for name in PARAMS.names()}
        if int(p["nice"]):
            os.nice(int(p["nice"]))  # before any work: the server threads inherit it
        self._exclude = re.compile(p["exclude_regex"]) if p["exclude_regex"] else None
        self._services_re = re.compile(p["services_regex"]) if p["services_regex"] else None
        self._service_timeout_s = float(p["service_timeout_s"])
        self.server = VizServer(ServerOptions(
            host=str(p["host"]), port=int(p["port"]),
            allow_non_loopback=bool(p["allow_non_loopback"]), backlog=int(p["backlog"])),
            serve_services=self._services_re is not None)
        self.offered: dict[str, str] = {}  # services offered to viewers: name -> type
        self.relayed: dict[str, int] = {}
        self.skipped: dict[str, str] = {}
        self.unroll_errors = 0
        self._subs: dict[str, object] = {}
        self._classes: dict[str, type] = {}
        self.get_logger().info(f"Foxglove WebSocket server on {self.server.url}")
        self._discover()
        self.create_timer(float(p["discovery_period_s"]), self._discover)

    def _discover(self) -> None:
        self._discover_services()
        for new in new_topics(self, ChainMap(self._subs, self.skipped), self._relayed_topic,
                              self._skip):
            topic, msgtype = new.name, new.msgtype
            try:
                channel = self.server.ros_channel(topic, msgtype)
            except UnknownTypeError as exc:
                self._skip(topic, str(exc))
                continue
            batch = msgtype in BATCH_TYPES
            if batch:
                self._classes[topic] = new.msg_class
            self.relayed[topic] = 0
            qos = relay_qos(new.offered)
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                callback = partial(self._on_latched, topic)
            else:
                callback = partial(self._on_message, topic, msgtype, channel, batch)
            self._subs[topic] = self.create_subscription(new.msg_class, topic, callback, qos,
                                                         raw=True)

    def _relayed_topic(self, topic: str) -> bool:
        return self._exclude is None or not self._exclude.search(topic)

    def _own_name(self, name: str) -> str | None:
        """`name` inside this node's namespace ('/left/skills/x' -> '/skills/x' in /left),
        None if it is another graph's (two hands on one domain: each viewer its own)."""
        ns = self.get_namespace().rstrip("/")
        if not ns:
            return name
        return name[len(ns):] if name.startswith(ns + "/") else None

    def _discover_services(self) -> None:
        if self._services_re is None:
            return
        for name, types in self.get_service_names_and_types():
            local = self._own_name(name)
            if name in self.offered or name in self.skipped or len(types) != 1 \
                    or local is None or not self._services_re.search(local):
                continue
            try:
                srv_class = _service_class(types[0])
                request_schema, response_schema = srv_schemas(types[0])
                client = self.create_client(srv_class, name)
                self.server.add_service(name, types[0],
                                        request_schema, response_schema,
                                        partial(self._call, name, client, srv_class))
            except (UnknownTypeError, RuntimeError) as exc:
                self._skip(name, str(exc))
                continue
            self.offered[name] = types[0]

    def _call(self, name: str, client, srv_class, request) -> bytes:
        """A viewer's call (on a foxglove-sdk thread): CDR in, the ROS call, CDR out."""
        msg = deserialize_message(request.payload, srv_class.Request)
        if not client.service_is_ready():
            raise RuntimeError(f"{name} is not being served")
        future = client.call_async(msg)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self._service_timeout_s):
            client.remove_pending_request(future)
            raise TimeoutError(f"{name} gave no answer within {self._service_timeout_s:.0f} s")
        self.get_logger().info(f"viewer called {name}")
        return serialize_message(future.result())

    def _skip(self, topic: str, why: str) -> None:
        self.skipped[topic] = why  # e.g. action feedback: typestore knows messages only
        self.get_logger().info(f"not relaying {topic}: {why}")

    def _on_latched(self, topic: str, data: bytes) -> None:
        self.relayed[topic] += 1
        self.server.log_latched(topic, data, time.time_ns())

    def _on_message(self, topic: str, msgtype: str, channel, batch: bool, data: bytes) -> None:
        now = time.time_ns()
        self.relayed[topic] += 1
        channel.log(data, log_time=now)
        if not batch or not self.get_parameter("unroll").value \
                or not self.server.plot_wanted(plot_prefix(topic)):
            return
        try:
            msg = deserialize_message(data, self._classes[topic])
            for plot_topic, log_time, body in unroll(msgtype, topic, msg, now):
                self.server.plot_channel(plot_topic).log(body, log_time=log_time)
        except Exception as exc:  # one bad batch never stops the relay
            self.unroll_errors += 1
            self.get_logger().warning(f"cannot unroll {topic}: {exc}",
                                      throttle_duration_sec=5.0)

    def destroy_node(self) -> None:
        self.server.close()
        super().destroy_node()


main = node_main(VizBridgeNode)


if __name__ == "__main__":
    import sys

    sys.exit(main())
