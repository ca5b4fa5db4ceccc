"""The parts of rclpy's private API the package uses, in one place.

rclpy has no public way to create a subscription that no executor serves, to ask a
subscription whether a message waits without taking it, to read its message-lost count
without an executor, to read a node's parameter overrides before declaring them, to take
``/clock`` from a node's time source, or to catch rcl's own start-up errors by type. These
names stand for the private ones that do; test/ros/test_rclpy_private.py checks each of
them against the installed rclpy, so an rclpy upgrade that moves one fails there, by
name, rather than inside the node.
"""

from typing import Dict

from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ['detach_time_source', 'message_lost_event', 'parameter_overrides', 'RCLError',
           'Subscription', 'UnknownROSArgsError', 'WaitSet']

# rcl's subscription on a node's handle: take_message, get_publisher_count,
# get_topic_name, destroy_when_not_in_use, pointer.
Subscription = _rclpy.Subscription
# rcl's wait set: clear_entities, add_subscription, wait, get_ready_entities.
WaitSet = _rclpy.WaitSet
# What rclpy.init raises for ROS arguments and params files rcl cannot parse.
RCLError = _rclpy.RCLError
UnknownROSArgsError = _rclpy.UnknownROSArgsError


def parameter_overrides(node: Node) -> Dict[str, Parameter]:
    """Return the node's parameter overrides (``-p``, params files), by name (live dict).

    A declaration takes its value from there; an entry written before the declaration
    is the value declared.
    """
    return node._parameter_overrides


def detach_time_source(node: Node) -> None:
    """Detach the node's ``TimeSource``: its ``/clock`` subscription destroyed.

    The node's clock stays as it was (under ``use_sim_time``: ROS time active, at the last
    time set); from then on only ``clock.set_ros_time_override`` moves it.
    """
    node._time_source.detach_node()


def message_lost_event(subscription):
    """Return rcl's message-lost event of ``subscription`` (a ``Subscription``).

    ``take_event().total_count``: the messages the middleware reports lost on the way to
    the subscription since it was created; ``destroy_when_not_in_use()`` ends it.
    """
    with subscription:
        return _rclpy.EventHandle(subscription,
                                  QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST)
