"""What an rclpy upgrade must keep of the private API eha_ros/ros/rclpy_private.py names.

Each test uses one private name as the package does, on the installed rclpy.
"""

import sys
import time

from eha_ros.ros import rclpy_private
import rclpy
from rclpy.clock_type import ClockType
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.time import Time
from rclpy.type_support import check_is_valid_msg_type
from std_msgs.msg import Float64


def test_a_subscription_on_a_node_handle_takes_counts_and_is_destroyed(context):
    node = rclpy.create_node('private_probe', context=context)
    check_is_valid_msg_type(Float64)  # imports the type support, as TakenSubscription does
    try:
        with node.handle:
            subscription = rclpy_private.Subscription(
                node.handle, Float64, node.resolve_topic_name('probe_topic'),
                QoSProfile(depth=1).get_c_qos_profile())
        assert subscription.get_topic_name() == '/probe_topic'
        assert subscription.get_publisher_count() == 0
        assert subscription.take_message(Float64, True) is None  # nothing sent: nothing
        assert isinstance(subscription.pointer, int)
        wait_set = rclpy_private.WaitSet(1, 0, 0, 0, 0, 0, context.handle)
        wait_set.clear_entities()
        wait_set.add_subscription(subscription)
        wait_set.wait(0)
        assert list(wait_set.get_ready_entities('subscription')) == []
        subscription.destroy_when_not_in_use()
    finally:
        node.destroy_node()


def test_the_overrides_are_the_nodes_own_dict_read_by_its_declarations(context):
    node = rclpy.create_node('private_probe', context=context, parameter_overrides=[
        Parameter('gain', value=2)])
    try:
        overrides = rclpy_private.parameter_overrides(node)
        assert overrides['gain'].value == 2
        overrides['gain'] = Parameter('gain', value=2.0)
        assert node.declare_parameter('gain', 1.0).value == 2.0
    finally:
        node.destroy_node()


def test_rcl_start_up_errors_are_exception_types():
    assert issubclass(rclpy_private.RCLError, Exception)
    assert issubclass(rclpy_private.UnknownROSArgsError, Exception)


def test_a_subscription_message_lost_event_counts_from_zero_and_is_destroyed(context):
    node = rclpy.create_node('private_probe', context=context)
    check_is_valid_msg_type(Float64)
    try:
        with node.handle:
            subscription = rclpy_private.Subscription(
                node.handle, Float64, node.resolve_topic_name('probe_topic'),
                QoSProfile(depth=1).get_c_qos_profile())
        event = rclpy_private.message_lost_event(subscription)
        status = event.take_event()
        assert status.total_count == 0 and status.total_count_change == 0
        event.destroy_when_not_in_use()
        subscription.destroy_when_not_in_use()
    finally:
        node.destroy_node()


def test_an_empty_string_array_is_declared_and_an_override_replaces_it(context):
    from rcl_interfaces.msg import ParameterDescriptor, ParameterType
    node = rclpy.create_node('private_probe', context=context, parameter_overrides=[
        Parameter('given', Parameter.Type.STRING_ARRAY, ['/a:b/msg/C'])])
    try:
        for name in ('empty', 'given'):
            rclpy_private.declare_empty_string_array(node, name, ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True))
        empty, given = node.get_parameter('empty'), node.get_parameter('given')
        assert (empty.type_, empty.value) == (Parameter.Type.STRING_ARRAY, [])
        assert (given.type_, given.value) == (Parameter.Type.STRING_ARRAY, ['/a:b/msg/C'])
        assert empty.to_parameter_msg().value.type == ParameterType.PARAMETER_STRING_ARRAY
        assert not node.set_parameters([Parameter('empty', Parameter.Type.STRING_ARRAY,
                                                  ['x'])])[0].successful  # read-only
    finally:
        node.destroy_node()


def test_the_step_logger_logs_through_rcutils_with_its_callers_place_and_level(context):
    """What it logs reaches /rosout as rclpy's logger would send it; below level, nothing."""
    from rcl_interfaces.msg import Log
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.logging import LoggingSeverity
    node = rclpy.create_node('step_logger_probe', context=context)
    received = []
    node.create_subscription(Log, '/rosout', received.append, 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        logger = rclpy_private.StepLogger(node.get_logger().name)
        node.get_logger().set_level(LoggingSeverity.WARN)
        logger.info('below the level')
        line = sys._getframe().f_lineno + 1
        logger.warning('from the stepping thread')
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not any(
                m.msg == 'from the stepping thread' for m in received):
            executor.spin_once(timeout_sec=0.1)
        mine = [m for m in received if m.name == node.get_logger().name]
        assert [m.msg for m in mine] == ['from the stepping thread']
        assert mine[0].level == Log.WARN and mine[0].line == line
        assert mine[0].function == sys._getframe().f_code.co_name
        assert mine[0].file == __file__
    finally:
        executor.shutdown()
        node.destroy_node()


def test_a_detached_time_source_leaves_the_clock_to_its_overrides(context):
    node = rclpy.create_node('private_probe', context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True)])
    try:
        assert node.count_subscribers('/clock') == 1  # the time source's, in this graph
        rclpy_private.detach_time_source(node)
        assert node.count_subscribers('/clock') == 0
        clock = node.get_clock()
        assert clock.ros_time_is_active and clock.now().nanoseconds == 0
        clock.set_ros_time_override(Time(nanoseconds=42, clock_type=ClockType.ROS_TIME))
        assert clock.now().nanoseconds == 42
    finally:
        node.destroy_node()
