"""A flooding sender: ``command`` and ``load_torque`` back to back, as fast as it can.

Run as ``python input_flooder.py SECONDS``: once both topics have a subscriber, prints
``start NS``, publishes ``Float64`` messages on ``command`` (+-0.05 rad, alternating) and
``load_torque`` (0 to 4 N*m, every 7th a NaN) as fast as it can for SECONDS, prints
``end NS SENT``, then publishes the last word, ``command`` 0.15 and ``load_torque`` 0,
and stays (its reliable publishers deliver) until it is killed. A process of its own, so
that the test's listener does not share an interpreter with the flood.
"""

import math
import sys
import time

import rclpy
from std_msgs.msg import Float64


def main():
    """Flood, then send the last command and wait."""
    seconds = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node('input_flooder')
    command = node.create_publisher(Float64, 'command', 10)
    load = node.create_publisher(Float64, 'load_torque', 10)
    while command.get_subscription_count() < 1 or load.get_subscription_count() < 1:
        rclpy.spin_once(node, timeout_sec=0.01)
    message = Float64()
    sent = 0
    print(f'start {time.time_ns()}', flush=True)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        message.data = 0.05 if sent % 2 else -0.05
        command.publish(message)
        message.data = math.nan if sent % 7 == 0 else float(sent % 5)
        load.publish(message)
        sent += 1
    print(f'end {time.time_ns()} {sent}', flush=True)
    command.publish(Float64(data=0.15))
    load.publish(Float64(data=0.0))
    rclpy.spin(node)


if __name__ == '__main__':
    main()
