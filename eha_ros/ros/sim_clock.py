"""``/clock`` taken by the stepping thread itself: the sim-time node's clock source.

Under ``use_sim_time`` rclpy's ``TimeSource`` subscribes to ``/clock`` through the
executor and sets the node's ROS clock in its callback; a tick then needs a second
executor wake-up (a jump callback and a guard condition) before it runs. :class:`SimClock`
replaces that subscription: it detaches the node's ``TimeSource`` (its ``/clock``
subscription destroyed) and takes ``/clock`` as a :class:`TakenSubscription` with the
same QoS (best effort, depth 1), so the thread that waits on it runs the tick as soon as
a sample is taken. Each sample taken sets the node's ROS clock (``get_clock()``) before
anything reads it, so every stamp taken from that clock is what the ``TimeSource`` gave.
"""

from typing import List

from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from .input_subscription import TakenSubscription
from .rclpy_private import detach_time_source
from ..recording.cdr import decode_clock

__all__ = ['CLOCK_QOS', 'SimClock']

# What rclpy's TimeSource subscribes to /clock with.
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
TAKE_LIMIT = 100  # the most /clock samples one take hands out (depth 1: at most a few)


class SimClock:
    """``/clock`` for ``node``: each sample taken sets its ROS clock; the changes returned.

    ``now_ns``: the last time set (0 before the first sample, as rclpy's time source
    starts). ``take()`` returns the times that changed the clock, oldest first: a sample
    of the time already set is no change (as a jump callback sees it).
    """

    def __init__(self, node: Node) -> None:
        """Detach the node's time source and subscribe to ``/clock`` in its place."""
        detach_time_source(node)
        self._clock = node.get_clock()
        self.subscription = TakenSubscription(node, Clock, '/clock', CLOCK_QOS)
        self.now_ns = self._clock.now().nanoseconds
        self.malformed = 0

    def take(self) -> List[int]:
        """Take the samples received; set the node's clock to each; return the changes."""
        changes = []
        for data, _ in self.subscription.take_all(TAKE_LIMIT):
            try:
                now_ns = decode_clock(data)
            except ValueError:
                self.malformed += 1
                continue
            if now_ns < 0:  # no ROS time (rclpy's Time refuses it too)
                self.malformed += 1
                continue
            if now_ns == self.now_ns:
                continue
            self._clock.set_ros_time_override(
                Time(nanoseconds=now_ns, clock_type=ClockType.ROS_TIME))
            self.now_ns = now_ns
            changes.append(now_ns)
        return changes

    def destroy(self) -> None:
        """Destroy the subscription."""
        self.subscription.destroy()
