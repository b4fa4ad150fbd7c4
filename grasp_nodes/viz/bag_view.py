"""`grasp viz --bag DIR`: a recorded bag in Foxglove, with play / pause / speed / seek.

The bag's messages go out through the same server and channels as the live graph's (the
channel schemas are the ones embedded in the bag, so a bag of an older build shows as it was
recorded; batches unrolled as live), timed by the bag player's clock (bag/player.py: the
recorded log times, the rate). The server announces the bag's time range, so Foxglove shows
its playback bar (Capability.PlaybackControl); a request from the bar is applied to the
player: play / pause / speed at once, a seek restarts the player at that time. At the end the
view stays up, paused ("ended"), until a seek or play or Ctrl-C.

No ROS here: messages are relayed as the bag holds them (CDR), batch topics are decoded for
unrolling with the bag's own schemas (bag.reader's decoder, rosbags).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable

from foxglove.websocket import PlaybackCommand, PlaybackState, PlaybackStatus

from grasp_nodes.bag.player import Player, PlayOptions
from grasp_nodes.bag.reader import BagMessage, BagReader
from grasp_nodes.viz.server import ServerOptions, VizServer
from grasp_nodes.viz.unroll import BATCH_TYPES, plot_prefix, unroll

TIME_EVERY_S = 0.1  # how often the viewer's clock is told the bag time


class BagView:
    """Serve one bag to Foxglove viewers until `stop()`."""

    def __init__(self, bag: str, server: ServerOptions, options: PlayOptions | None = None,
                 log: Callable[[str], None] = print) -> None:
        self.reader = BagReader(bag)
        scan = self.reader.scan()
        self.start_ns, self.end_ns = int(scan["start_ns"]), int(scan["end_ns"])
        self.options = options or PlayOptions()
        self._log = log
        self._lock = threading.Lock()
        self._seek: int | None = None
        self._paused = self.options.start_paused
        self._rate = self.options.rate
        self._player: Player | None = None
        self._current: BagMessage | None = None
        self._decode = self.reader.decoder()
        self._stop = threading.Event()
        self._next_time = 0.0
        self.published = 0
        self.server = VizServer(server, playback=self._on_request,
                                playback_time_range=(self.start_ns, max(self.end_ns,
                                                                        self.start_ns + 1)))
        self._channels = {
            topic: self.server.ros_channel(topic, info.msgtype, scan["schemas"].get(info.msgtype))
            for topic, info in scan["topics"].items() if info.msgtype}
        # recorded as latched (/robot_description, /tf_static): a viewer connecting later still
        # gets the last one played, as a live transient-local subscriber would
        self._latched = {topic for topic, info in scan["topics"].items()
                         if info.qos and all(str(q.get("durability", "")).lower()
                                             == "transient_local" for q in info.qos)}

    # ---- viewer requests (server thread) ---------------------------------------------------
    def _on_request(self, request) -> PlaybackState:
        return self.request(request.playback_command, float(request.playback_speed),
                            request.seek_time, request.request_id)

    def request(self, command, speed: float, seek_ns: int | None, request_id: str
                ) -> PlaybackState:
        with self._lock:
            if speed > 0:
                self._rate = speed
            self._paused = command == PlaybackCommand.Pause
            player = self._player
            if seek_ns is not None:
                self._seek = min(max(int(seek_ns), self.start_ns), self.end_ns)
                if player is not None:
                    player.stop()  # restarted at the seek time by run()
            elif player is not None:
                player.set_rate(self._rate)
                (player.pause if self._paused else player.resume)()
            now = self._seek if self._seek is not None else self.bag_now()
        return PlaybackState(status=PlaybackStatus.Paused if self._paused
                             else PlaybackStatus.Playing, current_time=now,
                             playback_speed=self._rate, did_seek=seek_ns is not None,
                             request_id=request_id)

    def bag_now(self) -> int:
        player = self._player
        return player.clock.bag_now() if player is not None else self.start_ns

    # ---- playback (caller's thread) ---------------------------------------------------------
    def _capture(self, msg: BagMessage) -> None:
        self._current = msg  # the Player validates each message right before publishing it

    def _publish(self, topic: str, data: bytes) -> None:
        msg = self._current
        channel = self._channels.get(topic)
        if channel is None or msg is None:
            return
        if topic in self._latched:
            self.server.log_latched(topic, data, msg.log_time)
        else:
            channel.log(data, log_time=msg.log_time)
        self.published += 1
        if msg.msgtype in BATCH_TYPES and self.server.plot_wanted(plot_prefix(topic)):
            for plot_topic, log_time, body in unroll(msg.msgtype, topic, self._decode(msg),
                                                     msg.log_time):
                self.server.plot_channel(plot_topic).log(body, log_time=log_time)
        self._tell_time()

    def _tell_time(self) -> None:
        now = time.monotonic()
        if now >= self._next_time:
            self._next_time = now + TIME_EVERY_S
            self.server.broadcast_time(self.bag_now())

    def _idle(self, timeout_s: float) -> None:
        if self._stop.is_set() and self._player is not None:
            self._player.stop()
        self._tell_time()
        time.sleep(timeout_s)

    def _state(self, status) -> None:
        self.server.broadcast_playback_state(PlaybackState(
            status=status, current_time=self.bag_now(), playback_speed=self._rate,
            did_seek=False, request_id=None))

    def run(self) -> None:
        """Play (and replay on request) until stop()."""
        offset_ns = 0
        while not self._stop.is_set():
            with self._lock:
                opts = dataclasses.replace(self.options, start_offset_s=offset_ns / 1e9,
                                           rate=self._rate, start_paused=self._paused,
                                           validate=True, loop=self.options.loop)
                self._player = Player(self.reader, opts, self._publish, idle=self._idle,
                                      validate=self._capture)
            self._player.run()
            with self._lock:
                seek, self._seek = self._seek, None
            if seek is not None:
                offset_ns = seek - self.start_ns
                continue
            if self._stop.is_set():
                break
            self._state(PlaybackStatus.Ended)
            self._log(f"end of bag ({self.published} messages sent); waiting for a seek or "
                      "play from the viewer, Ctrl-C to stop")
            with self._lock:
                self._paused = True
            while not self._stop.is_set():
                with self._lock:
                    seek, self._seek = self._seek, None
                    replay = seek is not None or not self._paused
                if replay:
                    offset_ns = (seek if seek is not None else self.start_ns) - self.start_ns
                    break
                time.sleep(0.05)

    def stop(self) -> None:
        self._stop.set()
        if self._player is not None:
            self._player.stop()

    def close(self) -> None:
        self.stop()
        self.server.close()
