"""What recording other nodes' topics (``record_topics``) costs the node's executor thread.

Usage: ``python bench/record_topics.py [--quick] [--domain-id N] [--json]``

An ``EhaNode`` under sim time (as in a lock-step flight, where the executor thread also
runs the ticks) records the four topics of a flight's law step (``aircraft/imu``,
``aircraft/odometry``, ``aircraft/air_data``, ``autopilot/status``), its recorder
attached; a publisher in another context sends ``ROUNDS`` rounds of one message on each,
and the executor thread's CPU time (``time.thread_time``) to take and record a round is
measured. Baseline, in the same run: the same rounds taken by a bare rclpy node with a raw
subscription per topic whose callback does nothing (rclpy's own cost of four messages).
"""

import argparse
import os
import sys
import tempfile
import time

from figures import emit, figure  # bench/figures.py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
ROUNDS, QUICK_ROUNDS = 2000, 300
_GAP_S = 0.002  # a round arrives whole before the executor looks (as between two ticks)


def _topics():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64MultiArray
    return [('/bench/imu', Imu, 'sensor_msgs/msg/Imu'),
            ('/bench/odometry', Odometry, 'nav_msgs/msg/Odometry'),
            ('/bench/air_data', Float64MultiArray, 'std_msgs/msg/Float64MultiArray'),
            ('/bench/status', Float64MultiArray, 'std_msgs/msg/Float64MultiArray')]


def measure(rounds, node_side):
    """Return the executor thread's CPU [us] per round; ``node_side``: the EhaNode's."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile
    from eha_ros.recording.run_recorder import RunRecorder
    from eha_ros.ros.node import EhaNode
    topics = _topics()
    receiving, sending = Context(), Context()
    rclpy.init(context=receiving)
    rclpy.init(context=sending)
    received = [0]
    with tempfile.TemporaryDirectory() as directory:
        if node_side:
            node = EhaNode(autostart=False, context=receiving, parameter_overrides=[
                Parameter('use_sim_time', value=True),
                Parameter('record_topics', Parameter.Type.STRING_ARRAY,
                          [f'{topic}:{name}' for topic, _, name in topics])])
            recorder = RunRecorder(os.path.join(directory, 'run'))
            node.attach_recorder(recorder)

            def count():
                return recorder.extras_recorded
        else:
            node = rclpy.create_node('bench_bare', context=receiving)
            for topic, kind, _ in topics:
                node.create_subscription(kind, topic, _counting(received),
                                         QoSProfile(depth=1000), raw=True)

            def count():
                return received[0]
        executor = SingleThreadedExecutor(context=receiving)
        executor.add_node(node)
        sender = rclpy.create_node('bench_sender', context=sending)
        publishers = [(sender.create_publisher(kind, topic, QoSProfile(depth=1000)), kind())
                      for topic, kind, _ in topics]
        while any(p.get_subscription_count() == 0 for p, _ in publishers):
            executor.spin_once(timeout_sec=0.01)
        cpu = 0.0
        for k in range(rounds):
            for publisher, message in publishers:
                publisher.publish(message)
            time.sleep(_GAP_S)
            began = time.thread_time()
            while count() < len(topics) * (k + 1):
                executor.spin_once(timeout_sec=0.1)
            cpu += time.thread_time() - began
        if node_side:
            node.close_recorder()
        node.destroy_node()
        sender.destroy_node()
    rclpy.try_shutdown(context=receiving)
    rclpy.try_shutdown(context=sending)
    return cpu / rounds * 1e6


def _counting(received):
    """Return a raw callback that only counts its messages in ``received[0]``."""
    def callback(data):
        received[0] += 1
    return callback


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='fewer rounds')
    parser.add_argument('--domain-id', type=int, default=None)
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    options = parser.parse_args()
    if options.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(options.domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rounds = QUICK_ROUNDS if options.quick else ROUNDS
    bare = measure(rounds, node_side=False)
    ours = measure(rounds, node_side=True)
    name = ("recording a flight's law step of recorded extras (4 messages), executor-thread "
            'CPU')
    print(f'{name}: {ours:.0f} us per round; a bare rclpy raw subscriber per topic '
          f'{bare:.0f} us ({ours / bare:.2f}x)')
    if options.json:
        emit('record_topics', [figure('recording', name, ours, 'us',
                                      baseline='bare rclpy raw subscriptions, callbacks empty',
                                      baseline_value=bare)])


if __name__ == '__main__':
    main()
