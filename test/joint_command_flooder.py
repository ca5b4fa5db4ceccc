"""A flooding sender of the largest ``JointState`` an ``eha`` node of one actuator takes.

Run as ``python joint_command_flooder.py SECONDS [COUNT]``: once ``joint_commands`` has
a subscriber, prints ``start NS``, publishes on ``joint_commands`` as fast as it can for
SECONDS (or COUNT messages, whichever ends first) a ``JointState`` of
``input_messages.MIN_JOINT_STATE_NAMES`` names, ``eha`` first at 0.05 rad and the others
names of ``MAX_NAME_BYTES`` no node knows, the frame id that long too
(``max_payload_size`` of the topic, every message accepted for its actuator); prints
``end NS SENT`` (wall time [ns] of its last publish), then stays, sending nothing more,
until it is killed. Its publisher is reliable, KEEP_ALL: what it sent is delivered. A
process of its own, so that the test's listener does not share an interpreter with the
flood.
"""

import sys
import time

from eha_ros.recording.input_messages import MAX_NAME_BYTES, MIN_JOINT_STATE_NAMES
import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState


def main():
    """Flood, then wait."""
    args = remove_ros_args(sys.argv)
    seconds = float(args[1])
    count = int(args[2]) if len(args) > 2 else None
    rclpy.init()
    node = rclpy.create_node('joint_command_flooder')
    publisher = node.create_publisher(JointState, 'joint_commands',
                                      QoSProfile(history=HistoryPolicy.KEEP_ALL))
    while publisher.get_subscription_count() < 1:
        rclpy.spin_once(node, timeout_sec=0.01)
    names = ['eha'] + ['n' * MAX_NAME_BYTES] * (MIN_JOINT_STATE_NAMES - 1)
    message = JointState(name=names, position=[0.05] * len(names))
    message.header.frame_id = 'f' * MAX_NAME_BYTES
    sent = 0
    print(f'start {time.time_ns()}', flush=True)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and sent != count:
        publisher.publish(message)
        sent += 1
    print(f'end {time.time_ns()} {sent}', flush=True)
    rclpy.spin(node)


if __name__ == '__main__':
    main()
