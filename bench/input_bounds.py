"""What an oversized input costs the eha node, and its worst tick under a flood of inputs.

Usage: ``python bench/input_bounds.py [--quick] [--domain-id 79] [--json]``

Two measures, each against a node of one actuator (``config/eha.yaml``, no recording):

- **the cost of refusing an oversized message**: an ``EhaNode`` in this process, on sim
  time with no ``/clock`` (so nothing but the calls below takes its inputs), set up as
  ``eha_node`` sets its process up (``input_process.keep_freed_heap``), gets ``MESSAGES``
  messages from a publisher in another process; then its input take
  (``EhaNode._take_inputs``, the tick's first part) is called until all are taken, and
  the time per message is the total over the count. For a ``Float64MultiArray`` of
  ``OVERSIZED_VALUES`` doubles on ``commands`` (refused on its size) the baseline is the
  transport's own cost for the same bytes: a bare rclpy subscription on ``commands`` in
  the same process, matched to the same publisher, its messages taken raw
  (``take_message(msg_type, raw=True)``, what rclpy's executor calls) and dropped, in
  ``ROUNDS`` rounds taken in turn with the node's (which one goes first alternates).
  Beside it, the largest ``JointState`` the node takes on ``joint_commands``
  (``max_payload_size``: decoded and applied) and a ``Float64`` on ``command``.
- **the worst input take under a flood**: the ``EhaNode`` again, in real time, its take
  timed with the stepping thread's CPU clock (a preemption does not count), quiet and
  while the largest accepted ``JointState`` floods it (as below): against the take's
  bound, ``INPUT_BUDGET_OF_STEP`` of a step period and the one message it finishes.
  The same run gives the stepping thread's worst and 99th-percentile tick and the
  messages applied per second during the flood, with every thread at nice 0 (as
  ``eha_node`` runs) and with the middleware's threads at ``NICE_TRIED``
  (``EhaNode(other_threads_nice=...)``).
- **the worst tick under a flood**: ``eha_node`` in real time, with a publisher in
  another process sending the largest accepted ``JointState`` as fast as it can for
  ``FLOOD_S`` s; the worst tick latency of the node's ``/diagnostics`` windows during the
  flood, against the worst of the windows before it (quiet, the baseline), and the same
  for a flood of the oversized message (no recording: the input path alone).
- **SIGINT during a flood**: the same flood of the largest message, the node recording
  its run; ``STOP_BEFORE_END_S`` before the flood ends, SIGINT, and the time until the
  node has exited, its run file closed (target ``STOP_TARGET_S``).
"""

import argparse
import gc
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from figures import emit, figure  # bench/figures.py

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

MESSAGES = 200
ROUNDS = 3
OVERSIZED_VALUES = 200_000  # 1.6 MB
FLOOD_S = 4.0
STOP_BEFORE_END_S = 0.5  # the SIGINT, this long before the flood ends
STOP_TARGET_S = 2.0
QUIET_S = 3.0
NICE_TRIED = 10  # the middleware threads' nice of the A/B (EhaNode(other_threads_nice=...))

PUBLISHER = r"""
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from eha_ros.recording.input_messages import (MAX_NAME_BYTES, MIN_JOINT_STATE_NAMES)
kind, count, duration = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
readers = int(sys.argv[5])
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
while publisher.get_subscription_count() < readers:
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


def _publisher(kind, count, duration, domain_id, readers=1):
    return subprocess.Popen([sys.executable, '-c', PUBLISHER, kind, str(count), str(duration),
                             str(OVERSIZED_VALUES), str(readers)], env=_env(domain_id),
                            stdout=subprocess.PIPE, text=True)


def _sent(kind, messages, domain_id, readers=1):
    """Have ``messages`` of ``kind`` sent to ``readers`` subscriptions and acknowledged."""
    process = _publisher(kind, messages, 0, domain_id, readers)
    if process.stdout.readline().strip() != 'acked':
        raise RuntimeError(f'{kind}: the subscriptions did not acknowledge every message')
    process.wait(30)


def take_costs(messages, rounds, domain_id):
    """Return ``{kind: us per message}`` of the node's input take, and the transport's.

    ``transport``: the bare rclpy subscription's raw take of the oversized message.
    """
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.qos import HistoryPolicy, QoSProfile
    from std_msgs.msg import Float64MultiArray
    from eha_ros.ros.node import EhaNode
    rclpy.init()
    node = EhaNode(autostart=False, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('record', value=False)])
    bare = rclpy.create_node('input_bounds_bare')
    raw = bare.create_subscription(Float64MultiArray, 'commands', lambda _: None,
                                   QoSProfile(history=HistoryPolicy.KEEP_ALL), raw=True)

    def node_take(counter):
        before, taken_s = getattr(node.inputs, counter), 0.0
        while getattr(node.inputs, counter) - before < messages:
            began = time.perf_counter()
            node._take_inputs()
            taken_s += time.perf_counter() - began
        return taken_s

    def transport_take():
        taken, taken_s = 0, 0.0
        while taken < messages:
            began = time.perf_counter()
            taken += raw.handle.take_message(Float64MultiArray, True) is not None
            taken_s += time.perf_counter() - began
        return taken_s

    totals = {'oversized': 0.0, 'transport': 0.0}
    costs = {}
    try:
        for round_ in range(rounds):
            _sent('oversized', messages, domain_id, readers=2)
            takes = [('oversized', lambda: node_take('oversized')),
                     ('transport', transport_take)]
            for kind, take in takes[::1 if round_ % 2 == 0 else -1]:
                totals[kind] += take()
        costs = {kind: total / (rounds * messages) * 1e6 for kind, total in totals.items()}
        for kind in ('largest', 'float64'):
            _sent(kind, messages, domain_id)
            costs[kind] = node_take('commands') / messages * 1e6
    finally:
        bare.destroy_node()
        node.destroy_node()
        rclpy.shutdown()
    return costs


def take_cpu(domain_id, nice):
    """Return the stepping thread's figures, quiet and under a flood, the others at ``nice``.

    An ``EhaNode`` in this process in real time (no recording), the process's threads
    but its stepping thread at ``nice`` (``EhaNode(other_threads_nice=...)``; 0: all at
    the same priority). Its take (``EhaNode._take_inputs``, called by the stepping
    thread) timed with the thread's CPU clock, which a preemption does not advance: what
    the take itself does in a tick; each tick (``EhaNode._tick``) on the steady clock.
    ``{'take_quiet', 'take_flood', 'tick_quiet', 'tick_flood', 'tick_p99_flood'}`` [ms]
    and ``applied_per_s``, the messages applied per second during the flood.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from eha_ros.ros.node import EhaNode
    rclpy.init()
    node = EhaNode(autostart=False, other_threads_nice=nice,
                   parameter_overrides=[Parameter('record', value=False)])
    takes, ticks = [], []  # (steady time, thread CPU [ns]), (steady time, tick [ns])
    take, tick = node._take_inputs, node._tick

    def timed_take():
        began = time.thread_time_ns()
        take()
        takes.append((time.monotonic(), time.thread_time_ns() - began))

    def timed_tick(now):
        began = time.perf_counter_ns()
        tick(now)
        ticks.append((time.monotonic(), time.perf_counter_ns() - began))
    node._take_inputs, node._tick = timed_take, timed_tick
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    try:
        node.start()
        gc.freeze()  # as eha_node does once started
        spin_for(1.0)
        quiet_from = time.monotonic()
        spin_for(QUIET_S)
        publisher = _publisher('largest', 0, FLOOD_S, domain_id)
        publisher.stdout.readline()  # 'flooding'
        flood_from = time.monotonic()
        spin_for(1.0)
        applied_from, applied = time.monotonic(), node.inputs.commands
        spin_for(FLOOD_S - 1.0)
        flood_to = time.monotonic()
        applied_per_s = (node.inputs.commands - applied) / (flood_to - applied_from)
        publisher.wait(30)
    finally:
        node.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()

    def within(values, begin, end):
        return sorted(value * 1e-6 for at, value in values if begin <= at < end)
    quiet_ticks, flood_ticks = within(ticks, quiet_from, flood_from), \
        within(ticks, flood_from + 1.0, flood_to)
    return {'take_quiet': within(takes, quiet_from, flood_from)[-1],
            'take_flood': within(takes, flood_from + 1.0, flood_to)[-1],
            'tick_quiet': quiet_ticks[-1], 'tick_flood': flood_ticks[-1],
            'tick_p99_flood': flood_ticks[int(0.99 * len(flood_ticks))],
            'applied_per_s': applied_per_s}


def flood_run(kind, domain_id, record=False):
    """Return the worst tick latency [ms] quiet and under a flood, and the stop time [s].

    A real-time ``eha_node``, ``record``: recording its run (into a temporary
    directory); the stop time: from a SIGINT during the flood to the node's exit.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    os.environ.update(_env(domain_id))
    record_dir = tempfile.mkdtemp(prefix='input_bounds_')
    node_process = subprocess.Popen(
        [sys.executable, '-m', 'eha_ros.cli.node', '--ros-args', '--params-file',
         os.path.join(ROOT, 'config', 'eha.yaml'), '-p', f'record:={str(record).lower()}',
         '-p', f'record_dir:={record_dir}'],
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
        spin_for(FLOOD_S - STOP_BEFORE_END_S)
        signalled = time.monotonic()  # the flood still on
        node_process.send_signal(signal.SIGINT)
        node_process.wait(30)
        stop_s = time.monotonic() - signalled
        publisher.wait(30)
    finally:
        if node_process.poll() is None:
            node_process.kill()
            node_process.wait(30)
        executor.shutdown()
        listener.destroy_node()
        rclpy.shutdown(context=context)
        shutil.rmtree(record_dir, ignore_errors=True)
    quiet = [worst for at, worst in windows if quiet_from <= at < flood_from]
    flood = [worst for at, worst in windows if flood_from + 1.0 <= at < signalled]
    return max(quiet), max(flood), stop_s


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='fewer messages')
    parser.add_argument('--domain-id', type=int, default=79)
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    options = parser.parse_args()
    messages = 20 if options.quick else MESSAGES
    os.environ.update(_env(options.domain_id))
    from eha_ros.ros.input_process import keep_freed_heap
    from eha_ros.ros.node import INPUT_BUDGET_OF_STEP
    keep_freed_heap()  # as eha_node sets its process up
    costs = take_costs(messages, 1 if options.quick else ROUNDS, options.domain_id)
    # The stepping thread as eha_node runs it (every thread at nice 0), and with the
    # middleware's threads at NICE_TRIED.
    stepping = {nice: take_cpu(options.domain_id, nice) for nice in (0, NICE_TRIED)}
    take_quiet_ms, take_flood_ms = stepping[0]['take_quiet'], stepping[0]['take_flood']
    size_mb = OVERSIZED_VALUES * 8 / 1e6
    print(f'take, per message: oversized ({size_mb:g} MB) {costs["oversized"]:.1f} us, '
          f'its raw take by a bare rclpy subscription {costs["transport"]:.1f} us, '
          f'largest accepted JointState {costs["largest"]:.1f} us, '
          f'Float64 {costs["float64"]:.1f} us')
    # The take's bound: its budget (config/eha.yaml: 1 kHz) and the message it finishes.
    take_bound_ms = INPUT_BUDGET_OF_STEP * 1.0 + costs['largest'] * 1e-3
    print(f'worst input take, thread CPU: quiet {take_quiet_ms:.3f} ms, during a flood of the '
          f'largest message {take_flood_ms:.3f} ms (bound {take_bound_ms:.3f} ms)')
    for nice, figures in stepping.items():
        print(f'middleware threads at nice {nice}: worst input take '
              f'{figures["take_flood"]:.3f} ms CPU, worst tick quiet '
              f'{figures["tick_quiet"]:.2f} ms, during the flood '
              f'{figures["tick_flood"]:.2f} ms (99th percentile '
              f'{figures["tick_p99_flood"]:.2f} ms), {figures["applied_per_s"]:.0f} '
              'messages applied per second')
    ticks = {kind: flood_run(kind, options.domain_id) for kind in ('largest', 'oversized')}
    for kind, (quiet, flood, _) in ticks.items():
        print(f'worst tick: quiet {quiet:.2f} ms, during a flood of the {kind} message '
              f'{flood:.2f} ms')
    stop_s = flood_run('largest', options.domain_id, record=True)[2]
    print(f'SIGINT during a flood of the largest message, recording: exited in {stop_s:.2f} s')
    if options.json:
        subject = 'node timing'
        emit('input_bounds', [
            figure(subject, f'refusing an oversized message ({size_mb:g} MB), per message',
                   costs['oversized'], 'us',
                   baseline='the same bytes taken raw by a bare rclpy subscription',
                   baseline_value=costs['transport']),
            figure(subject, 'taking the largest accepted JointState, per message',
                   costs['largest'], 'us'),
            figure(subject, 'taking a Float64 input, per message', costs['float64'], 'us'),
            figure(subject, 'worst input take of a tick during a flood of the largest '
                   'message, thread CPU', take_flood_ms, 'ms',
                   baseline='worst input take, quiet', baseline_value=take_quiet_ms,
                   target=f'<= {take_bound_ms:.3g} ms (half a step period and one message)',
                   met=take_flood_ms <= take_bound_ms),
            *(figure(subject, f'{name} of the stepping thread during a flood of the largest '
                     f"message, the middleware's threads at nice {NICE_TRIED}",
                     stepping[NICE_TRIED][key], unit,
                     baseline='every thread at nice 0 (eha_node)',
                     baseline_value=stepping[0][key])
              for name, key, unit in (('worst tick', 'tick_flood', 'ms'),
                                      ('99th percentile tick', 'tick_p99_flood', 'ms'),
                                      ('messages applied per second', 'applied_per_s',
                                       '1/s'))),
            *(figure(subject, f'worst tick during a flood of the {kind} message',
                     ticks[kind][1], 'ms', baseline='worst tick, quiet',
                     baseline_value=ticks[kind][0]) for kind in ('largest', 'oversized')),
            figure(subject, 'SIGINT during a flood of the largest message, recording: until '
                   'the node exits, its run file closed', stop_s, 's',
                   target=f'<= {STOP_TARGET_S:g} s', met=stop_s <= STOP_TARGET_S),
        ])


if __name__ == '__main__':
    main()
