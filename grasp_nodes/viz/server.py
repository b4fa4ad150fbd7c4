"""The Foxglove WebSocket server and its channels, shared by the live bridge and the bag view.

One `VizServer` = one foxglove-sdk `Context` (its own channels, never the SDK's global ones)
and one server bound to a loopback address unless the caller explicitly allows another.

Channels:
- ROS channels: the topic's name, `ros2msg` schema (the complete definition text the recorder
  embeds in MCAP: `bag.typestore.full_schema`), `cdr` messages = the raw bytes off DDS.
- Plot channels: JSON, one message per sample of a batch topic (viz/unroll.py).

Backpressure: `Channel.log` never blocks. foxglove-sdk queues at most `backlog` data
messages per client and drops the oldest when a viewer is slow, so a slow viewer costs the
viewer samples, never the graph (the relay's own DDS readers are separate from the graph's).
"""

from __future__ import annotations

import ipaddress
import socket
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import foxglove
from foxglove import Channel, Context, Schema
from foxglove.websocket import Capability, ServerListener

from grasp_nodes.bag import typestore
from grasp_nodes.core.errors import ConfigError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765  # Foxglove's default for its WebSocket data source
DEFAULT_BACKLOG = 1024  # foxglove-sdk's default per-client queue (data messages)
SERVER_NAME = "grasp_nodes"


@dataclass(frozen=True)
class ServerOptions:
    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT  # 0 = any free port (tests)
    allow_non_loopback: bool = False  # binding another interface must be asked for
    backlog: int = DEFAULT_BACKLOG

    def __post_init__(self) -> None:
        check_bind(self.host, self.port, self.allow_non_loopback)
        if isinstance(self.backlog, bool) or not isinstance(self.backlog, int) \
                or not 1 <= self.backlog <= 1_000_000:
            raise ConfigError(f"viz backlog must be an integer 1..1000000, got {self.backlog!r}")


def check_bind(host: str, port: int, allow_non_loopback: bool = False) -> None:
    """ConfigError unless (host, port) is a bindable address this server may use."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError(f"viz port must be an integer 0..65535 (0 = any free), got {port!r}")
    if not isinstance(host, str) or not host.strip():
        raise ConfigError(f"viz host must be an address or host name, got {host!r}")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise ConfigError(f"viz host {host!r} does not resolve: {exc}") from None
    addresses = {info[4][0] for info in infos}
    remote = sorted(a for a in addresses if not ipaddress.ip_address(a.split("%")[0]).is_loopback)
    if remote and not allow_non_loopback:
        raise ConfigError(
            f"viz host {host!r} is not a loopback address ({', '.join(remote)}): the viewer "
            "server binds 127.0.0.1 unless told otherwise (allow_non_loopback)")


PlaybackHandler = Callable[[Any], Any]  # PlaybackControlRequest -> PlaybackState


class _Listener(ServerListener):
    """Server events: a new subscriber of a latched topic gets its last message (DDS gave it
    to the relay once, long before); playback requests go to the bag view."""

    def __init__(self, server: VizServer, playback: PlaybackHandler | None) -> None:
        self._server = server
        self._playback = playback

    def on_subscribe(self, client, channel) -> None:
        self._server.resend_latched(channel.topic)

    def on_playback_control_request(self, request):
        return self._playback(request) if self._playback is not None else None


class VizServer:
    """A running Foxglove WebSocket server with ROS and JSON plot channels."""

    def __init__(self, options: ServerOptions, *, playback: PlaybackHandler | None = None,
                 services: Iterable[foxglove.Service] = (), serve_services: bool = False,
                 playback_time_range: tuple[int, int] | None = None) -> None:
        self.options = options
        self.context = Context()
        self._ros: dict[str, Channel] = {}
        self._plots: dict[str, Channel] = {}
        self._latched: dict[str, tuple[bytes, int]] = {}  # topic -> last (message, log time)
        self._lock = threading.Lock()
        listener = _Listener(self, playback)
        capabilities = [Capability.Time]
        services = list(services)
        if services or serve_services:  # services can only be added later if announced now
            capabilities.append(Capability.Services)
        try:
            self._server = foxglove.start_server(
                name=SERVER_NAME, host=options.host, port=options.port, context=self.context,
                capabilities=capabilities, server_listener=listener,
                supported_encodings=["cdr", "json"] if Capability.Services in capabilities
                else None,
                services=services or None, playback_time_range=playback_time_range,
                message_backlog_size=options.backlog)
        except RuntimeError as exc:  # FoxgloveError: address in use, cannot bind
            raise ConfigError(f"viz server cannot listen on {options.host}:{options.port}: "
                              f"{exc}") from None

    @property
    def port(self) -> int:
        return int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://{self.options.host}:{self.port}"

    def ros_channel(self, topic: str, msgtype: str, schema_text: str | None = None) -> Channel:
        """The channel relaying `topic` as CDR with its ros2msg schema: `schema_text` (a bag's
        embedded one) or the installed definition (UnknownTypeError if there is none)."""
        channel = self._ros.get(topic)
        if channel is None:
            text = schema_text if schema_text else typestore.full_schema(msgtype)
            schema = Schema(name=typestore.normalize(msgtype), encoding="ros2msg",
                            data=text.encode())
            channel = Channel(topic, schema=schema, message_encoding="cdr",
                              context=self.context)
            self._ros[topic] = channel
        return channel

    def log_latched(self, topic: str, data: bytes, log_time: int) -> None:
        """Relay a message of a latched topic and keep it for later subscribers."""
        with self._lock:
            self._latched[topic] = (data, log_time)
        self._ros[topic].log(data, log_time=log_time)

    def resend_latched(self, topic: str) -> None:
        with self._lock:
            last = self._latched.get(topic)
        if last is not None:  # every subscriber gets it again: harmless for latched state
            self._ros[topic].log(last[0], log_time=last[1])

    def plot_channel(self, topic: str) -> Channel:
        """A schemaless JSON channel for per-sample plot messages."""
        channel = self._plots.get(topic)
        if channel is None:
            channel = Channel(topic, message_encoding="json", context=self.context)
            self._plots[topic] = channel
        return channel

    def plot_wanted(self, prefix: str) -> bool:
        """True if a viewer subscribes to a plot channel under `prefix`, or to none exists yet
        (so the first batch creates and advertises them)."""
        chans = [c for t, c in self._plots.items() if t.startswith(prefix)]
        return not chans or any(c.has_sinks() for c in chans)

    def add_service(self, name: str, srvtype: str, request_schema: str,
                    response_schema: str, handler: Callable[[Any], bytes]) -> None:
        """Offer a ROS service (CDR both ways, ros2msg schemas) as a Foxglove service; the
        SDK calls `handler(request)` on a thread of its own, and a raised exception goes back to
        the viewer as the call's failure."""
        def half(suffix: str, text: str) -> foxglove.MessageSchema:
            return foxglove.MessageSchema(encoding="cdr", schema=Schema(
                name=f"{srvtype}_{suffix}", encoding="ros2msg", data=text.encode()))

        self._server.add_services([foxglove.Service(name, schema=foxglove.ServiceSchema(
            srvtype, request=half("Request", request_schema),
            response=half("Response", response_schema)), handler=handler)])

    def broadcast_time(self, ns: int) -> None:
        self._server.broadcast_time(ns)

    def broadcast_playback_state(self, state) -> None:
        self._server.broadcast_playback_state(state)

    def topics(self) -> list[str]:
        return sorted([*self._ros, *self._plots])

    def close(self) -> None:
        for channel in [*self._ros.values(), *self._plots.values()]:
            channel.close()
        self._server.stop()


