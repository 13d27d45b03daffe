"""The live view: Foxglove channels served over WebSocket by the ``foxglove-sdk`` server.

Every channel is advertised from the start: a channel added while a client connects can be lost to it
(foxglove-sdk 0.30 answers its subscription with "unknown channel"). A client that subscribes is sent
what the channel last carried (the explored set: every batch since the last whole one), as a latched
ROS topic would, and a quiet channel repeats its last message: the taboo list may not change for minutes.
"""

from __future__ import annotations

import queue
import time

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener

SETTLE_S = 0.5  # a message logged as the SDK takes a subscription can miss it: resend a little later
REPEAT_S = 2.0  # and a channel quiet this long repeats its last message (the taboo list may not change)


class _Subscriptions(ServerListener):
    """The server's listener: runs on the SDK's threads, so it only notes the channel for ``resend``."""

    def __init__(self):
        self.pending: queue.SimpleQueue[tuple[float, str]] = queue.SimpleQueue()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.pending.put((time.monotonic(), channel.topic))


class LiveServer:
    def __init__(self, host: str, port: int, name: str, channels: dict[str, type]):
        self._context = foxglove.Context()
        self._channels = {
            topic: foxglove.Channel(topic, schema=kind.get_schema(), message_encoding="protobuf", context=self._context)
            for topic, kind in channels.items()
        }
        self._latched: dict[str, list[tuple[bytes, int]]] = {}
        self._logged: dict[str, float] = {}  # channel: when it last carried a message (monotonic)
        self._adds: set[str] = set()  # channels whose messages add up (explored batches): never repeated
        self._subscriptions = _Subscriptions()
        self._server = foxglove.start_server(name=name, host=host, port=port, context=self._context,
                                             server_listener=self._subscriptions)
        self.port = self._server.port

    def log(self, channel: str, data: bytes, log_time_ns: int, adds: bool = False) -> None:
        """``adds``: the message adds to the channel's last ones (a batch of explored voxels) rather than
        replacing them."""
        self._channels[channel].log(data, log_time=log_time_ns)
        self._logged[channel] = time.monotonic()
        if adds:
            self._adds.add(channel)
            self._latched.setdefault(channel, []).append((data, log_time_ns))
        else:
            self._latched[channel] = [(data, log_time_ns)]

    def resend(self) -> None:
        """What each channel subscribed to ``SETTLE_S`` ago last carried, and the last message of each
        channel quiet for ``REPEAT_S`` (to all its subscribers: a repeat is harmless)."""
        now = time.monotonic()
        for channel, latched in self._latched.items():
            if channel not in self._adds and now - self._logged[channel] > REPEAT_S:
                self._channels[channel].log(latched[-1][0], log_time=latched[-1][1])
                self._logged[channel] = now
        waiting = []
        while not self._subscriptions.pending.empty():
            waiting.append(self._subscriptions.pending.get())
        for since, channel in waiting:
            if time.monotonic() - since < SETTLE_S:
                self._subscriptions.pending.put((since, channel))
                continue
            for data, log_time_ns in self._latched.get(channel, []):
                self._channels[channel].log(data, log_time=log_time_ns)

    def close(self) -> None:
        self._server.stop()
