"""The parts of rclpy's private API the package uses, in one place.

rclpy has no public way to create a subscription that no executor serves, to ask a
subscription whether a message waits without taking it, to read its message-lost count
without an executor, to read a node's parameter overrides before declaring them, to take
``/clock`` from a node's time source, to catch rcl's own start-up errors by type, or to
log without its search for the caller's source file. These
names stand for the private ones that do; test/ros/test_rclpy_private.py checks each of
them against the installed rclpy, so an rclpy upgrade that moves one fails there, by
name, rather than inside the node.
"""

import sys
from typing import Dict

from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ['declare_empty_string_array', 'detach_time_source', 'message_lost_event',
           'parameter_overrides', 'RCLError', 'StepLogger', 'Subscription',
           'UnknownROSArgsError', 'WaitSet']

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


def declare_empty_string_array(node: Node, name: str, descriptor) -> None:
    """Declare the string-array parameter ``name`` with the value ``[]`` unless overridden.

    rclpy takes an empty list for a byte array, so a string array cannot be declared with
    the default ``[]``: it is declared by its type (uninitialized without an override), and
    then given the empty string array.
    """
    parameter = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor)
    if parameter.type_ == Parameter.Type.NOT_SET:
        node._parameters[name] = Parameter(name, Parameter.Type.STRING_ARRAY, [])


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


class StepLogger:
    """A logger of ``name`` (a node's ``get_logger().name``) for the node's stepping thread.

    rclpy's logger finds the caller's frame and source file at every call
    (``inspect.getframeinfo`` and ``os.path.realpath``): a few tenths of a millisecond,
    the cost of a tick's input take under a flood. This one hands the message straight to
    rcutils' log call, which checks the logger's level and writes to the same outputs
    (console, ``/rosout``, the log file), with the caller's function, file and line read
    from its frame.
    """

    def __init__(self, name: str) -> None:
        """Log as the logger ``name``."""
        self.name = name

    def _log(self, severity, message):
        caller = sys._getframe(2)
        _rclpy.rclpy_logging_rcutils_log(severity, self.name, message, caller.f_code.co_name,
                                         caller.f_code.co_filename, caller.f_lineno)

    def info(self, message: str) -> None:
        """Log ``message`` at INFO."""
        self._log(LoggingSeverity.INFO, message)

    def warning(self, message: str) -> None:
        """Log ``message`` at WARN."""
        self._log(LoggingSeverity.WARN, message)

    def error(self, message: str) -> None:
        """Log ``message`` at ERROR."""
        self._log(LoggingSeverity.ERROR, message)
