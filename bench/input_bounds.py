"""What an oversized input costs the eha node, and its worst tick under a flood of inputs.

Usage: ``python bench/input_bounds.py [--quick] [--domain-id 79] [--json]``

Two measures, each against a node of one actuator (``config/eha.yaml``, no recording):

- **the cost of refusing an oversized message**: an ``EhaNode`` in this process, on sim
  time with no ``/clock`` (so nothing but the calls below takes its inputs), gets
  ``MESSAGES`` messages from a publisher in another process; then its input take
  (``EhaNode._take_inputs``, the tick's first part) is called until all are taken, and
  the time per message is the total over the count. Once for a ``Float64MultiArray`` of
  ``OVERSIZED_VALUES`` doubles on ``commands`` (refused on its size), once for the
  largest ``JointState`` the node takes on ``joint_commands`` (``max_payload_size``: the
  baseline, decoded and applied), once for a ``Float64`` on ``command``.
- **the worst tick under a flood**: ``eha_node`` in real time, with a publisher in
  another process sending the largest accepted ``JointState`` as fast as it can for
  ``FLOOD_S`` s; the worst tick latency of the node's ``/diagnostics`` windows during the
  flood, against the worst of the windows before it (quiet, the baseline), and the same
  for a flood of the oversized message.
"""

import argparse
import os
import subprocess
import sys
import time

from figures import emit, figure  # bench/figures.py

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

MESSAGES = 200
OVERSIZED_VALUES = 200_000  # 1.6 MB
FLOOD_S = 4.0
QUIET_S = 3.0

PUBLISHER = r"""
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from eha_ros.recording.input_messages import (MAX_NAME_BYTES, MIN_JOINT_STATE_NAMES)
kind, count, duration = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = rclpy.create_node('input_bounds_publisher')
if kind == 'oversized':
    topic, message = 'commands', Float64MultiArray(data=[0.01] * int(sys.argv[4]))
elif kind == 'largest':
    names = ['eha'] + ['n' * MAX_NAME_BYTES] * (MIN_JOINT_STATE_NAMES - 1)
    topic, message = 'joint_commands', JointState(name=names, position=[0.01] * len(names))
    message.header.frame_id = 'f' * MAX_NAME_BYTES
else:
    topic, message = 'command', Float64(data=0.01)
qos = QoSProfile(history=HistoryPolicy.KEEP_ALL) if count else QoSProfile(depth=10)
publisher = node.create_publisher(type(message), topic, qos)
while publisher.get_subscription_count() == 0:
    time.sleep(0.01)
time.sleep(0.5)
if count:
    for _ in range(count):
        publisher.publish(message)
    ok = publisher.wait_for_all_acked(Duration(seconds=60))
    print('acked' if ok else 'not acked', flush=True)
else:
    print('flooding', flush=True)
    end = time.monotonic() + duration
    sent = 0
    while time.monotonic() < end:
        publisher.publish(message)
        sent += 1
    print('sent', sent, flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def _env(domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    return env


def _publisher(kind, count, duration, domain_id):
    return subprocess.Popen([sys.executable, '-c', PUBLISHER, kind, str(count), str(duration),
                             str(OVERSIZED_VALUES)], env=_env(domain_id),
                            stdout=subprocess.PIPE, text=True)


def take_costs(messages, domain_id):
    """Return ``{kind: us per message}`` of the node's input take, for each kind."""
    os.environ.update(_env(domain_id))
    import rclpy
    from rclpy.parameter import Parameter
    from eha_ros.ros.node import EhaNode
    rclpy.init()
    node = EhaNode(autostart=False, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('record', value=False)])
    costs = {}
    try:
        for kind, counter in (('oversized', 'oversized'), ('largest', 'commands'),
                              ('float64', 'commands')):
            before = getattr(node.inputs, counter)
            process = _publisher(kind, messages, 0, domain_id)
            if process.stdout.readline().strip() != 'acked':
                raise RuntimeError(f'{kind}: the node did not acknowledge every message')
            taken_s = 0.0
            while getattr(node.inputs, counter) - before < messages:
                began = time.perf_counter()
                node._take_inputs()
                taken_s += time.perf_counter() - began
            process.wait(30)
            costs[kind] = taken_s / messages * 1e6
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return costs


def flood_ticks(kind, domain_id):
    """Return ``(quiet worst, flood worst)`` tick latency [ms] of a real-time eha_node."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    os.environ.update(_env(domain_id))
    node_process = subprocess.Popen(
        [sys.executable, '-m', 'eha_ros.cli.node', '--ros-args', '--params-file',
         os.path.join(ROOT, 'config', 'eha.yaml'), '-p', 'record:=false'],
        env=_env(domain_id), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context)
    listener = rclpy.create_node('input_bounds_listener', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    windows = []  # (steady time received, recent worst tick [ms])

    def on_diagnostics(array):
        for status in array.status:
            if status.name.endswith(': timing'):
                values = {v.key: v.value for v in status.values}
                windows.append((time.monotonic(),
                                float(values['recent_worst_tick_latency_ms'])))
    listener.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    try:
        while len(windows) < 2:  # the node runs, and a first window has closed
            spin_for(0.1)
        quiet_from = time.monotonic()
        spin_for(QUIET_S)
        publisher = _publisher(kind, 0, FLOOD_S, domain_id)
        publisher.stdout.readline()  # 'flooding'
        flood_from = time.monotonic()
        spin_for(FLOOD_S + 1.5)
        publisher.wait(30)
    finally:
        node_process.terminate()
        node_process.wait(30)
        executor.shutdown()
        listener.destroy_node()
        rclpy.shutdown(context=context)
    quiet = [worst for at, worst in windows if quiet_from <= at < flood_from]
    flood = [worst for at, worst in windows if flood_from + 1.0 <= at]
    return max(quiet), max(flood)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='fewer messages')
    parser.add_argument('--domain-id', type=int, default=79)
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    options = parser.parse_args()
    messages = 20 if options.quick else MESSAGES
    costs = take_costs(messages, options.domain_id)
    size_mb = OVERSIZED_VALUES * 8 / 1e6
    print(f'take, per message: oversized ({size_mb:g} MB) {costs["oversized"]:.1f} us, '
          f'largest accepted JointState {costs["largest"]:.1f} us, '
          f'Float64 {costs["float64"]:.1f} us')
    ticks = {kind: flood_ticks(kind, options.domain_id) for kind in ('largest', 'oversized')}
    for kind, (quiet, flood) in ticks.items():
        print(f'worst tick: quiet {quiet:.2f} ms, during a flood of the {kind} message '
              f'{flood:.2f} ms')
    if options.json:
        subject = 'node timing'
        emit('input_bounds', [
            figure(subject, f'refusing an oversized message ({size_mb:g} MB), per message',
                   costs['oversized'], 'us', baseline='the largest accepted JointState',
                   baseline_value=costs['largest']),
            figure(subject, 'taking a Float64 input, per message', costs['float64'], 'us'),
            *(figure(subject, f'worst tick during a flood of the {kind} message',
                     ticks[kind][1], 'ms', baseline='worst tick, quiet',
                     baseline_value=ticks[kind][0]) for kind in ('largest', 'oversized')),
        ])


if __name__ == '__main__':
    main()
