"""A client of Foxglove's WebSocket protocol, written from the protocol's specification.

What the Foxglove app does when it opens a ``ws://`` connection: ask for the
``foxglove.sdk.v1`` subprotocol, read the server's ``serverInfo`` and ``advertise``
(JSON text frames), send ``subscribe`` with its own subscription ids, then read the
binary ``messageData`` frames: opcode 0x01, the subscription id (uint32 LE), the log time
[ns] (uint64 LE), the message payload. Uses the ``websockets`` package's synchronous
client; every read has a deadline. No eha_ros import.
"""

import contextlib
import json
import struct
import time

from websockets.sync.client import connect

__all__ = ['FoxgloveClient', 'MESSAGE_DATA', 'SUBPROTOCOL']

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')


class FoxgloveClient:
    """One connection to ``url``; ``channels`` holds the advertised ones by topic."""

    def __init__(self, url, timeout_s=10.0):
        """Connect with Foxglove's subprotocol and read the server's ``serverInfo``."""
        self._stack = contextlib.ExitStack()
        self.socket = self._stack.enter_context(connect(
            url, subprotocols=[SUBPROTOCOL], open_timeout=timeout_s, max_size=None))
        self.subprotocol = self.socket.subprotocol
        self.channels = {}
        self.server_info = None
        self._topics = {}  # subscription id: topic
        self._next_id = 1
        deadline = time.monotonic() + timeout_s
        while self.server_info is None:
            self._read(deadline)

    def close(self):
        """Close the connection."""
        self._stack.close()

    def __enter__(self):
        """Use as a context manager: the connection is closed after the block."""
        return self

    def __exit__(self, *exc):
        """Close the connection."""
        self.close()

    def _read(self, deadline):
        """Read one frame; keep what a text frame says; return a binary frame's fields."""
        frame = self.socket.recv(timeout=max(0.0, deadline - time.monotonic()))
        if isinstance(frame, str):
            message = json.loads(frame)
            if message['op'] == 'serverInfo':
                self.server_info = message
            elif message['op'] == 'advertise':
                self.channels.update({c['topic']: c for c in message['channels']})
            elif message['op'] == 'unadvertise':
                gone = set(message['channelIds'])
                self.channels = {t: c for t, c in self.channels.items() if c['id'] not in gone}
            return None
        opcode, subscription, log_time_ns = _HEADER.unpack_from(frame)
        if opcode != MESSAGE_DATA:
            return None
        return self._topics.get(subscription), log_time_ns, bytes(frame[_HEADER.size:])

    def wait_for_channels(self, topics, timeout_s=10.0):
        """Read until every topic of ``topics`` is advertised; return ``channels``."""
        deadline = time.monotonic() + timeout_s
        while not set(topics) <= set(self.channels):
            self._read(deadline)
        return self.channels

    def subscribe(self, topics):
        """Subscribe to the advertised channels of ``topics``."""
        subscriptions = []
        for topic in topics:
            self._topics[self._next_id] = topic
            subscriptions.append({'id': self._next_id, 'channelId': self.channels[topic]['id']})
            self._next_id += 1
        self.socket.send(json.dumps({'op': 'subscribe', 'subscriptions': subscriptions}))

    def unsubscribe(self, topics):
        """Unsubscribe from ``topics``."""
        ids = [i for i, topic in self._topics.items() if topic in set(topics)]
        for i in ids:
            del self._topics[i]
        self.socket.send(json.dumps({'op': 'unsubscribe', 'subscriptionIds': ids}))

    def messages(self, timeout_s):
        """Yield ``(topic, log time [ns], payload)`` of each message until ``timeout_s``.

        The caller stops iterating when it has what it needs; at the deadline a
        ``TimeoutError`` says so.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                message = self._read(deadline)
            except TimeoutError:
                raise TimeoutError(f'no message within {timeout_s} s') from None
            if message is not None and message[0] is not None:
                yield message
