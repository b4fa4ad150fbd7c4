"""A Foxglove WebSocket viewer for tests and the bench, on the `websockets` client library
(the protocol spoken by hand from its spec, none of this package's code): connect with the
Foxglove WebSocket protocol (offered as `foxglove.sdk.v1`, the name foxglove-sdk 0.30 accepts -
it refuses a handshake offering only the older `foxglove.websocket.v1` with HTTP 400 - and
`foxglove.websocket.v1`), read `serverInfo` and `advertise`, subscribe, count the
binary MessageData frames (opcode 1, uint32 subscription id, uint64 log time, payload).
"""

from __future__ import annotations

import asyncio
import json
import re
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import websockets

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01
_HEAD = struct.Struct("<BIQ")


@dataclass
class Watch:
    server_info: dict = field(default_factory=dict)
    channels: dict[str, dict] = field(default_factory=dict)  # topic -> advertised channel
    counts: dict[str, int] = field(default_factory=dict)  # topic -> messages received
    first: dict[str, bytes] = field(default_factory=dict)  # topic -> first payload
    log_times: dict[str, list[int]] = field(default_factory=dict)
    services: dict[str, dict] = field(default_factory=dict)  # name -> advertised service
    subprotocol: str | None = None


async def _watch(url: str, seconds: float, subscribe: str | None, slow_s: float,
                 until: Callable[[Watch], bool] | None) -> Watch:
    out = Watch()
    pattern = re.compile(subscribe) if subscribe is not None else None
    subscribed: dict[int, str] = {}  # subscription id -> topic
    next_id = 1
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None,
                                  open_timeout=10) as ws:
        out.subprotocol = ws.subprotocol
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=max(0.01, end - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(raw, bytes):
                if raw[0] != MESSAGE_DATA:  # time, playback state: not counted
                    continue
                _op, sub_id, log_time = _HEAD.unpack_from(raw)
                if sub_id in subscribed:
                    topic = subscribed[sub_id]
                    out.counts[topic] = out.counts.get(topic, 0) + 1
                    out.first.setdefault(topic, raw[_HEAD.size:])
                    out.log_times.setdefault(topic, []).append(log_time)
                    if slow_s:
                        await asyncio.sleep(slow_s)  # a slow viewer
                    if until is not None and until(out):
                        break
                continue
            msg = json.loads(raw)
            if msg.get("op") == "serverInfo":
                out.server_info = msg
            elif msg.get("op") == "advertiseServices":
                out.services.update({sv["name"]: sv for sv in msg["services"]})
            elif msg.get("op") == "advertise":
                subs = []
                for ch in msg["channels"]:
                    out.channels[ch["topic"]] = ch
                    if pattern is not None and pattern.search(ch["topic"]):
                        subscribed[next_id] = ch["topic"]
                        subs.append({"id": next_id, "channelId": ch["id"]})
                        next_id += 1
                if subs:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    return out


def watch(url: str, seconds: float, subscribe: str | None = ".*", *,
          slow_s: float = 0.0, until: Callable[[Watch], bool] | None = None) -> Watch:
    """Listen to a Foxglove server for `seconds`, subscribing to every advertised channel whose
    topic matches `subscribe` (None: none); `slow_s` sleeps after each message received;
    `until(watch)`, asked after each message received, ends the watch early once true."""
    return asyncio.run(_watch(url, seconds, subscribe, slow_s, until))


CALL_SERVICE = 0x02  # client binary opcode: uint32 service id, uint32 call id, encoding, payload
SERVICE_RESPONSE = 0x03


async def _call(url: str, name: str, payload: bytes, timeout_s: float) -> tuple[str, object]:
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None,
                                  open_timeout=10) as ws:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            raw = await asyncio.wait_for(ws.recv(), timeout=max(0.01, end - time.monotonic()))
            if isinstance(raw, bytes):
                if raw[0] == SERVICE_RESPONSE:
                    _op, _sid, _call_id, n = struct.unpack_from("<BIII", raw)
                    return "response", raw[13 + n:]
                continue
            msg = json.loads(raw)
            if msg.get("op") == "advertiseServices":
                for sv in msg["services"]:
                    if sv["name"] == name:
                        enc = b"cdr"
                        await ws.send(struct.pack("<BIII", CALL_SERVICE, sv["id"], 1, len(enc))
                                      + enc + payload)
            elif msg.get("op") == "serviceCallFailure":
                return "failure", msg.get("message", "")
    raise TimeoutError(f"no answer from {name} within {timeout_s} s")


def call_service(url: str, name: str, payload: bytes, timeout_s: float = 30.0
                 ) -> tuple[str, object]:
    """Call a Foxglove service with a CDR payload: ("response", CDR bytes) or ("failure", why)."""
    return asyncio.run(_call(url, name, payload, timeout_s))
