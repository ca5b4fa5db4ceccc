"""An eha node in real time whose middleware threads run at a lowered priority.

Run as ``python niced_node.py NICE [--ros-args ...]``: an ``EhaNode`` of
``config/eha.yaml`` with ``other_threads_nice=NICE``, stepping in real time; once it has
stepped 200 steps, prints ``stepping TID`` (its stepping thread's id) and spins until
SIGINT or SIGTERM.
"""

import os
import signal
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    """Step, report the stepping thread, spin."""
    from eha_ros.ros.node import EhaNode
    nice = int(remove_ros_args(sys.argv)[1])
    rclpy.init(args=sys.argv)
    node = EhaNode(autostart=False, other_threads_nice=nice,
                   parameter_overrides=[Parameter('record', value=False)])
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    node.start()
    while node.fleet.steps < 200:
        executor.spin_once(timeout_sec=0.05)
    print('stepping', node._thread.native_id, flush=True)
    while not stop:
        executor.spin_once(timeout_sec=0.05)
    node.stop()
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    sys.path.insert(0, REPO)
    main()
