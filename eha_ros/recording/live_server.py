"""A Foxglove WebSocket server of ROS topics, raw CDR passed through (foxglove-sdk).

:class:`LiveServer` serves a set of ``live_topics.LiveTopic`` to the Foxglove app over
Foxglove's WebSocket protocol (foxglove-sdk's server, subprotocol ``foxglove.sdk.v1``):
one channel per topic (:meth:`LiveServer.advertise`), message encoding ``cdr`` and
schema encoding ``ros2msg`` (the topic type's full definition), as foxglove_bridge
serves a ROS graph, so each message goes out as the bytes it arrived in. It reports
when a topic gets its first subscribed client and loses its last one (``on_watch``), so
the caller subscribes to a ROS topic only while someone watches it. foxglove-sdk is the
``live`` extra (``pip install eha_ros[live]``); it is imported when a server is made, so
nothing else loads it. No rclpy.
"""

import threading
from typing import Callable, Dict, Optional, Sequence, Tuple

from .live_topics import LiveTopic

__all__ = ['LiveServer', 'LiveServerError', 'SUBPROTOCOL']

# The WebSocket subprotocol foxglove-sdk's server speaks (and the Foxglove app asks for).
SUBPROTOCOL = 'foxglove.sdk.v1'


class LiveServerError(RuntimeError):
    """The server cannot start: foxglove-sdk missing, or the address not available."""


class LiveServer:
    """Serve on ``host``:``port`` (0: a free port) until :meth:`close`; :meth:`advertise` topics.

    ``on_watch`` (the parameter, or set later): ``on_watch(index, watched)``, called from
    the server's thread when topic ``topics[index]`` gets its first subscribed client
    (True) and when its last one unsubscribes or leaves (False).
    :raises LiveServerError: foxglove-sdk is not installed, or the server cannot bind.
    """

    def __init__(self, host: str = '127.0.0.1', port: int = 8765, name: str = 'eha_live',
                 on_watch: Optional[Callable[[int, bool], None]] = None) -> None:
        """Start the server, with no channel yet."""
        try:
            import foxglove
        except ImportError:
            raise LiveServerError('foxglove-sdk is not installed: pip install eha_ros[live] '
                                  '(or pip install foxglove-sdk)') from None
        self._foxglove = foxglove
        self.topics: Tuple[LiveTopic, ...] = ()
        self.on_watch = on_watch
        self._lock = threading.Lock()
        self._clients: Dict[int, set] = {}  # channel id: the ids of its subscribed clients
        self._channels = []
        self._index: Dict[int, int] = {}  # channel id: topic index
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port,
                                                 context=self._context,
                                                 server_listener=_Listener(self))
        except RuntimeError as error:
            reason = str(error).removeprefix('FoxgloveError: ')
            raise LiveServerError(f'cannot serve on {host}:{port}: {reason}') from None
        self.host = host
        self.port = self._server.port

    def advertise(self, topics: Sequence[LiveTopic]) -> None:
        """Add one channel per topic (``topics[i]`` is index ``len(self.topics) + i``)."""
        foxglove = self._foxglove
        for topic in topics:
            channel = foxglove.Channel(
                topic.name, message_encoding='cdr', context=self._context,
                schema=foxglove.Schema(name=topic.msg_type, encoding='ros2msg',
                                       data=topic.schema.encode()))
            with self._lock:
                self._index[channel.id()] = len(self._channels)
                self._channels.append(channel)
        self.topics += tuple(topics)

    @property
    def url(self) -> str:
        """Return the ``ws://`` address to open in the Foxglove app."""
        host = f'[{self.host}]' if ':' in self.host else self.host
        return f'ws://{host}:{self.port}'

    def publish(self, index: int, data: bytes, log_time_ns: int) -> None:
        """Send ``data`` (a CDR payload of ``topics[index]``) to its subscribed clients."""
        self._channels[index].log(data, log_time=log_time_ns)

    def watched(self, index: int) -> bool:
        """Return whether a client subscribes to ``topics[index]``."""
        with self._lock:
            return bool(self._clients.get(self._channels[index].id()))

    def close(self) -> None:
        """Stop the server (its clients are disconnected) and close the channels; once."""
        if self._server is None:
            return
        self._server.stop()
        self._server = None
        for channel in self._channels:
            channel.close()

    def _subscribed(self, client_id: int, channel_id: int, subscribed: bool) -> None:
        with self._lock:
            index = self._index.get(channel_id)
            if index is None:
                return
            clients = self._clients.setdefault(channel_id, set())
            before = bool(clients)
            (clients.add if subscribed else clients.discard)(client_id)
            changed = bool(clients) != before
        if changed and self.on_watch is not None:
            self.on_watch(index, subscribed)


class _Listener:
    """foxglove-sdk's ``ServerListener``: subscriptions go to the server's bookkeeping."""

    def __init__(self, server: LiveServer) -> None:
        self._server = server

    def on_subscribe(self, client, channel) -> None:
        """Count ``client`` as a subscriber of ``channel``."""
        self._server._subscribed(client.id, channel.id, True)

    def on_unsubscribe(self, client, channel) -> None:
        """Count ``client`` out of ``channel`` (also when it disconnects)."""
        self._server._subscribed(client.id, channel.id, False)
