"""The live view's bridge: a running node's topics, raw, to a Foxglove WebSocket server.

:class:`LiveViewNode` advertises the topics ``recording.live_topics`` lists for the
node (:func:`node_topics` asks the node for its actuators) on a
``recording.live_server.LiveServer`` and subscribes to a ROS topic only while a
Foxglove client subscribes to its channel, so an idle live view adds no reader to the
node's writers. The subscriptions are best effort (they match the node's reliable
writers without acknowledging: the node never waits for, or re-sends to, the live view)
and no executor serves them: :meth:`LiveViewNode.poll`, called by the program's loop
every :attr:`LiveViewNode.period_s`, takes their raw CDR messages itself
(``input_subscription.TakenSubscription``, as the node takes its inputs) and passes them
on undecoded, stamped with the middleware's reception time. With ``max_rate_hz`` > 0 a
topic keeps a history of one, so a poll takes at most its newest message, and at most
``max_rate_hz`` of them a second go on (``live_topics.RateLimit``): what reaches Python
is the rate shown, not the node's 1 kHz. With 0, every message goes on.
"""

import os
import queue
import time
from typing import List, Optional

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from .input_subscription import TakenSubscription
from .message_types import message_class
from .node_client import NodeClient
from .private_node import PrivateNode
from ..model.actuators import Actuators
from ..recording.live_server import LiveServer
from ..recording.live_topics import live_topics, LiveTopic, RateLimit

__all__ = ['LiveViewNode', 'node_topics']

# The polls' period bounds [s]: at most this late to a watch change or a stop request,
# and no busier than a poll a millisecond.
MAX_PERIOD_S = 0.1
MIN_PERIOD_S = 0.001
# Without a rate limit: a poll each 10 ms, and room for that many messages of 1 kHz.
EVERY_MESSAGE_PERIOD_S = 0.01
EVERY_MESSAGE_DEPTH = 1000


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
        if max_rate_hz:
            self.period_s = min(MAX_PERIOD_S, max(MIN_PERIOD_S, 1.0 / max_rate_hz))
            depth = 1
        else:
            self.period_s, depth = EVERY_MESSAGE_PERIOD_S, EVERY_MESSAGE_DEPTH
        self._qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                               reliability=ReliabilityPolicy.BEST_EFFORT)
        self._subscriptions: List[Optional[TakenSubscription]] = [None] * len(self.topics)
        self._requests = queue.SimpleQueue()
        server.on_watch = self._on_watch
        server.advertise(self.topics)

    def _on_watch(self, index: int, watched: bool) -> None:
        """From the server's thread: queue the change for the next poll."""
        self._requests.put((index - self._first, watched))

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
                self._subscriptions[index] = TakenSubscription(
                    self._ros.node, message_class(topic.msg_type), topic.name, self._qos)
            elif not watched and subscription is not None:
                subscription.destroy()
                self._subscriptions[index] = None

    def poll(self) -> None:
        """Follow the clients' subscriptions; pass on what the watched topics received."""
        self._follow_clients()
        depth = self._qos.depth
        for index, subscription in enumerate(self._subscriptions):
            if subscription is None:
                continue
            limit, channel = self._limits[index], self._first + index
            for data, received_ns in subscription.take_all(depth):
                self.received[index] += 1
                if limit.passes(received_ns):
                    self.sent[index] += 1
                    self.server.publish(channel, data, received_ns)

    def serve(self, stop) -> None:
        """Poll every ``period_s`` until ``stop()`` is true."""
        due = time.monotonic()
        while not stop():
            self.poll()
            due = max(due + self.period_s, time.monotonic())
            time.sleep(max(0.0, due - time.monotonic()))

    def close(self) -> None:
        """Destroy the subscriptions, the node and its context (the server is the caller's)."""
        self.server.on_watch = None
        for subscription in self._subscriptions:
            if subscription is not None:
                subscription.destroy()
        self._ros.close()
