"""Which inputs a real-time tick polls: real rclpy nodes in-process over real DDS.

A tick takes only from the input topics noted (every ``INPUT_REFRESH_S``) as having a
publisher or a message waiting; these tests call the node's refresh themselves, after
the condition they set up, so that what it sees is known.
"""

from eha_ros.ros.input_subscription import messages_waiting
from eha_ros.ros.node import EhaNode, INPUT_QOS
import rclpy
from rclpy.duration import Duration
from ros_helpers import wait_until
from std_msgs.msg import Float64


def live_roles(node):
    return {topic.role for topic, _ in node._live_takers}


def test_a_message_whose_publisher_left_before_the_refresh_is_still_taken(context):
    node = EhaNode(context=context, autostart=False)
    sender = rclpy.create_node('sender', context=context)
    try:
        takers = {topic.role: taker for topic, taker in node._takers}
        node._refresh_live_takers()
        assert live_roles(node) == set()  # no publisher, nothing waiting: nothing polled
        publisher = sender.create_publisher(Float64, 'command', INPUT_QOS)
        wait_until(lambda: takers['command'].publisher_count() == 1, 10, what='matching')
        node._refresh_live_takers()
        assert live_roles(node) == {'command'}  # a publisher: polled before it sends
        node._live_takers = []  # as if the publisher came and went between two refreshes
        publisher.publish(Float64(data=0.125))
        assert publisher.wait_for_all_acked(Duration(seconds=10))
        sender.destroy_publisher(publisher)
        wait_until(lambda: takers['command'].publisher_count() == 0, 10, what='unmatching')
        assert messages_waiting(list(takers.values()), context) == [
            role == 'command' for role in takers]
        node._refresh_live_takers()
        assert live_roles(node) == {'command'}  # no publisher, but a message waiting
        node.stepper.start(0, 0)
        node._tick(1_000_000)
        assert node.inputs.commands == 1 and node._commands.tolist() == [0.125]
        assert messages_waiting(list(takers.values()), context) == [False] * len(takers)
        node._refresh_live_takers()
        assert live_roles(node) == set()
    finally:
        sender.destroy_node()
        node.destroy_node()
