"""The live view's bridge: a running node's topics, raw, to a Foxglove WebSocket server.

:class:`LiveViewNode` asks the emulator node for its actuators (its parameters), then
advertises the topics ``recording.live_topics`` lists on a
``recording.live_server.LiveServer`` and subscribes to a ROS topic only while a
Foxglove client subscribes to its channel, so an idle live view adds no reader to the
node's writers. Each message is taken raw (the CDR bytes, no decoding) and passed on,
at most ``max_rate_hz`` a second per topic (``live_topics.RateLimit``). The
subscriptions are best effort: they match the node's reliable writers without
acknowledging, so the node never waits for or re-sends to the live view.
"""

import os
import queue
import time
from typing import List, Optional

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from .message_types import message_class
from .node_client import NodeClient
from .private_node import PrivateNode
from ..model.actuators import Actuators
from ..recording.live_server import LiveServer
from ..recording.live_topics import live_topics, LiveTopic, RateLimit

__all__ = ['LiveViewNode', 'node_topics']

_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                  reliability=ReliabilityPolicy.BEST_EFFORT)


def node_topics(node: str, timeout_s: float) -> List[LiveTopic]:
    """Return the topics served for the running node ``node``, as its parameters say.

    :raises NodeNotFound: the node did not answer within ``timeout_s``, or is no eha node.
    """
    client = NodeClient(node, timeout_s)
    try:
        actuators = Actuators(client.actuators())
        per_actuator = client.get_parameters(['per_actuator_topics'])['per_actuator_topics']
    finally:
        client.close()
    return list(live_topics(node, actuators, bool(per_actuator)))


class LiveViewNode:
    """Serve ``topics`` on ``server`` from a private rclpy node until :meth:`close`.

    ``received`` and ``sent`` count each topic's messages taken from ROS and passed on.
    """

    def __init__(self, server: LiveServer, topics: List[LiveTopic], max_rate_hz: float,
                 name: Optional[str] = None) -> None:
        """Create the node; advertise ``topics`` (subscribing follows the clients)."""
        self.server = server
        self._ros = PrivateNode(name or f'eha_live_{os.getpid()}')
        self._first = len(server.topics)
        self.topics = list(topics)
        self.received = [0] * len(self.topics)
        self.sent = [0] * len(self.topics)
        self._limits = [RateLimit(max_rate_hz) for _ in self.topics]
        self._subscriptions = [None] * len(self.topics)
        self._requests = queue.SimpleQueue()
        self._wake = self._ros.node.create_guard_condition(self._follow_clients)
        server.on_watch = self._on_watch
        server.advertise(self.topics)

    def _on_watch(self, index: int, watched: bool) -> None:
        """From the server's thread: queue the change for the executor's thread."""
        self._requests.put((index - self._first, watched))
        self._wake.trigger()

    def _follow_clients(self) -> None:
        """Subscribe to the topics clients now watch; drop those nobody watches."""
        while True:
            try:
                index, watched = self._requests.get_nowait()
            except queue.Empty:
                return
            if not 0 <= index < len(self.topics):
                continue
            subscription = self._subscriptions[index]
            if watched and subscription is None:
                topic = self.topics[index]
                self._subscriptions[index] = self._ros.node.create_subscription(
                    message_class(topic.msg_type), topic.name, self._forward(index), _QOS,
                    raw=True)
            elif not watched and subscription is not None:
                self._ros.node.destroy_subscription(subscription)
                self._subscriptions[index] = None

    def _forward(self, index: int):
        """Return the callback of topic ``index``: count, rate-limit and pass on."""
        limit, server, channel = self._limits[index], self.server, self._first + index
        received, sent = self.received, self.sent

        def forward(data: bytes) -> None:
            now_ns = time.time_ns()
            received[index] += 1
            if limit.passes(now_ns):
                sent[index] += 1
                server.publish(channel, data, now_ns)
        return forward

    def subscribed(self) -> List[str]:
        """Return the names of the ROS topics subscribed now."""
        return [topic.name for topic, subscription in zip(self.topics, self._subscriptions)
                if subscription is not None]

    def spin_once(self, timeout_s: float) -> None:
        """Run the callbacks ready within ``timeout_s``."""
        self._ros.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        """Destroy the node and its context (the server stays the caller's)."""
        self.server.on_watch = None
        self._ros.close()
