"""A commanding node: publishes ``command`` = VALUE [rad] at RATE [Hz] until it is killed.

Run as ``python command_sender.py VALUE RATE``: the flight computer whose loss the
emulator's command watchdog must notice (the test stops it with SIGSTOP).
"""

import sys

from eha_ros.ros.node import INPUT_QOS
import rclpy
from std_msgs.msg import Float64


def main():
    """Publish the command at the rate, forever."""
    value, rate = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('flight_computer')
    publisher = node.create_publisher(Float64, 'command', INPUT_QOS)
    node.create_timer(1.0 / rate, lambda: publisher.publish(Float64(data=value)))
    rclpy.spin(node)


if __name__ == '__main__':
    main()
