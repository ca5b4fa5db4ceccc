"""A subscription whose messages the stepping loop takes itself, outside any executor.

The node's inputs are taken at the start of each tick, by the thread that then runs the
tick's steps, so an input takes effect at a well-defined step (the next one) and the
executor never wakes for it. rclpy's ``Node.create_subscription`` would hand the
subscription to the executor, which takes its messages and calls back at its own time:
the cost the stepping loop is rid of (building and scanning the wait set each message).
So :class:`TakenSubscription` creates the rcl subscription as ``create_subscription``
does (on the node's handle, ``rclpy_private.Subscription``, which puts it in the ROS graph
as the node's own) without registering it with the node, and takes raw messages from it.
"""

from typing import Iterator, List, Sequence, Tuple

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type

from .rclpy_private import message_lost_event, Subscription, WaitSet

__all__ = ['InputWaitSet', 'messages_waiting', 'TakenSubscription']


class TakenSubscription:
    """A subscription of ``node`` to ``topic`` whose raw messages ``take_all`` returns."""

    def __init__(self, node: Node, msg_type, topic: str, qos: QoSProfile) -> None:
        """Create the subscription (``topic`` relative to the node's namespace)."""
        check_is_valid_msg_type(msg_type)  # imports the type support
        self._msg_type = msg_type
        with node.handle:
            self._handle = Subscription(node.handle, msg_type, node.resolve_topic_name(topic),
                                        qos.get_c_qos_profile())
        self.topic_name = self._handle.get_topic_name()
        self._lost = message_lost_event(self._handle)

    def take_all(self, limit: int) -> Iterator[Tuple[bytes, int]]:
        """Yield ``(raw CDR, arrival time)`` of the messages received, oldest first.

        At most ``limit``: the bound keeps a tick finite under a flood faster than the
        taking, and what is left stays queued for the next tick. The arrival time [ns] is
        the middleware's reception time, on the system clock (``time.time_ns``).
        """
        take = self._handle.take_message
        for _ in range(limit):
            taken = take(self._msg_type, True)
            if taken is None:
                return
            yield taken[0], taken[1]['received_timestamp']

    def lost(self) -> int:
        """Return the messages the middleware reports lost on the way here since creation.

        A reliable sender's messages its own history could no longer keep while this
        subscription's queue was full, and a best-effort sender's messages missing
        between two that arrived.
        """
        return self._lost.take_event().total_count

    def publisher_count(self) -> int:
        """Return the number of publishers matched with the subscription."""
        return self._handle.get_publisher_count()

    @property
    def handle(self):
        """The rcl subscription (``rclpy_private.Subscription``)."""
        return self._handle

    def destroy(self) -> None:
        """Destroy the subscription."""
        self._lost.destroy_when_not_in_use()
        self._handle.destroy_when_not_in_use()


class InputWaitSet:
    """One wait set of ``subscriptions`` (and ``guard_conditions``) in ``context``, made once.

    A guard condition (``rclpy.guard_condition.GuardCondition``, not a node's: no executor
    waits on it) wakes a ``wait`` when triggered, so another thread can end one at once.
    """

    def __init__(self, subscriptions: Sequence[TakenSubscription], context,
                 guard_conditions: Sequence = ()) -> None:
        """Create the wait set."""
        self.subscriptions = list(subscriptions)
        self._guards = [guard.handle for guard in guard_conditions]
        self._wait_set = WaitSet(len(self.subscriptions), len(self._guards), 0, 0, 0, 0,
                                 context.handle)

    def wait(self, timeout_ns: int) -> List[bool]:
        """Wait up to ``timeout_ns`` [ns] for a message; return which have one waiting.

        It takes nothing: what an executor asks before it takes. A triggered guard
        condition ends the wait too.
        """
        wait_set = self._wait_set
        wait_set.clear_entities()
        for subscription in self.subscriptions:
            wait_set.add_subscription(subscription.handle)
        for guard in self._guards:
            wait_set.add_guard_condition(guard)
        wait_set.wait(timeout_ns)
        ready = set(wait_set.get_ready_entities('subscription'))
        return [subscription.handle.pointer in ready for subscription in self.subscriptions]


def messages_waiting(subscriptions: Sequence[TakenSubscription], context) -> List[bool]:
    """Return, for each of ``subscriptions``, whether a message waits to be taken now.

    An ``InputWaitSet`` with a zero timeout: it does not block.
    """
    return InputWaitSet(subscriptions, context).wait(0)
