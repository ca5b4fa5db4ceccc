"""Which inputs a real-time tick polls: real rclpy nodes in-process over real DDS.

In a node of several actuators a tick takes from the topics of all actuators and from
each actuator's own topics while they have a publisher or a message waiting, as noted
every ``INPUT_REFRESH_S``. The test calls the node's refresh itself, after the
condition it sets up, so that what the refresh sees is known.
"""

from eha_ros.ros.input_subscription import messages_waiting
from eha_ros.ros.node import EhaNode, INPUT_QOS
import rclpy
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from ros_helpers import wait_until
from std_msgs.msg import Float64

ALL = {'joint_commands', 'commands', 'joint_loads', 'load_torques'}


def two_actuator_node(context):
    return EhaNode(context=context, autostart=False, parameter_overrides=[
        Parameter('actuators', value=['left', 'right'])])


def live_roles(node):
    return {topic.role for topic, _ in node._live_takers}


def test_a_message_whose_publisher_left_before_the_refresh_is_still_taken(context):
    node = two_actuator_node(context)
    sender = rclpy.create_node('sender', context=context)
    try:
        takers = {topic.role: taker for topic, taker in node._takers}
        node._refresh_live_takers()
        assert live_roles(node) == ALL  # an actuator's own: none without a publisher
        publisher = sender.create_publisher(Float64, 'right/command', INPUT_QOS)
        wait_until(lambda: takers['right/command'].publisher_count() == 1, 10,
                   what='matching')
        node._refresh_live_takers()
        assert live_roles(node) == ALL | {'right/command'}
        node._live_takers = [(topic, taker) for topic, taker in node._takers
                             if topic.actuator < 0]  # the publisher came between refreshes
        publisher.publish(Float64(data=0.125))
        assert publisher.wait_for_all_acked(Duration(seconds=10))
        sender.destroy_publisher(publisher)
        wait_until(lambda: takers['right/command'].publisher_count() == 0, 10,
                   what='unmatching')
        assert messages_waiting(list(takers.values()), context) == [
            role == 'right/command' for role in takers]
        node._refresh_live_takers()
        assert live_roles(node) == ALL | {'right/command'}  # no publisher, a message
        node.stepper.start(0, 0)
        node._tick(1_000_000)
        assert node.inputs.commands == 1 and node._commands.tolist() == [0.0, 0.125]
        assert messages_waiting(list(takers.values()), context) == [False] * len(takers)
        node._refresh_live_takers()
        assert live_roles(node) == ALL
    finally:
        sender.destroy_node()
        node.destroy_node()


def test_a_one_actuator_node_polls_every_input_topic(context):
    node = EhaNode(context=context, autostart=False)
    try:
        assert live_roles(node) == ALL | {'command', 'load_torque'}
        # no refresh, and none of the sim-time set-up (its own /clock subscription): the
        # stepping thread ticks and reports alone; the one timer is the graph look's
        assert node._sim_clock is None and len(node._own_timers) == 1
    finally:
        node.destroy_node()
