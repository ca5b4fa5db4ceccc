"""A node that subscribes to ``command`` and ``load_torque``, then hangs at its first sample.

Run as ``python stalling_subscriber.py NAME``: node ``NAME`` subscribes with the
emulator's input QoS and, when its first ``command`` arrives, stops its own process
(SIGSTOP): it stays matched but never acknowledges another sample, as a hung emulator
would. The test that started it continues or kills it.
"""

import os
import signal
import sys

from eha_ros.ros.node import INPUT_QOS
import rclpy
from std_msgs.msg import Float64


def main():
    """Subscribe, then stop at the first command."""
    rclpy.init()
    node = rclpy.create_node(sys.argv[1])
    node.create_subscription(Float64, 'command', lambda _: os.kill(os.getpid(), signal.SIGSTOP),
                             INPUT_QOS)
    node.create_subscription(Float64, 'load_torque', lambda _: None, INPUT_QOS)
    rclpy.spin(node)


if __name__ == '__main__':
    main()
