"""The eha node's per-tick cost beside a bare rclpy timer node and a bare sleep loop.

Usage: ``python bench/node_timing.py [--duration 20 | --quick] [--variants] [--floor-parts]
[--json [FILE]]``

Every worker runs in its own process, one after the other, in ROS domain ``--domain-id``
with discovery on localhost only, and is measured over ``--duration`` seconds after a
``WARMUP_S`` warm-up. CPU is the process's CPU time over the window's wall time (every
thread: DDS's too), in % of one core.

- ``sleep``: a bare ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` loop at 1 kHz;
- ``rclpy``: a bare rclpy node whose 1 kHz steady-clock timer publishes, per tick, the
  messages a one-actuator eha node publishes per step (``joint_states``,
  ``actuator_states`` and the 6 per-actuator scalar topics: the same CDR bytes, encoded
  each tick by the node's own encoder, with the same QoS), spun by a
  ``SingleThreadedExecutor``. Its publishers keep rclpy's default QoS event handlers, as a
  user's node has them (the eha node turns them off);
- ``floor``: the rclpy I/O of a one-actuator node alone (its publishes and 6 input
  topics' takes per tick from a sleeping thread, one fleet step and its encoding; no
  decoding, watchdog, recorder or /diagnostics), idle and with inputs: what any Python
  node of this design over rclpy costs at least; with ``--floor-parts`` also idle with
  only some of its tick's parts (``FLOOR_PART_CASES``), the sleep loop alone first;
- ``node``: the real ``EhaNode`` (first-order model, default parameters, no recorder,
  /diagnostics at 1 Hz) with its executor spun as ``eha_node`` spins it, for each of
  ``NODE_CASES`` (actuators x rate), once idle and once with inputs: a separate process
  publishes ``commands`` and ``load_torques`` (``Float64MultiArray``, one value per
  actuator) at ``INPUT_RATE_HZ`` each from default (reliable, KEEP_LAST 10) rclpy
  publishers, from ``INPUT_SETTLE_S`` after both matched the node until the node's window
  has closed (so its traffic covers the warm-up and the window); with ``--variants``
  also one actuator at 1 kHz with ``per_actuator_topics`` false (2 topics published).

No subscriber is attached to any output.

A node worker subclasses ``EhaNode`` and wraps ``_tick`` (node.py itself runs as shipped) to record
each tick's clock reading (the ``now`` it is given), its wall duration and its thread CPU
time (the wrapper adds about 1 us a tick); the tick period is the difference of successive
readings. The window opens and closes at a tick, in the
stepping thread, where the node's counters are read: late ticks (more than one step due)
over ticks, catch-up and skipped steps (``stepper.counters``), the worst steps behind the
clock after a tick (the node's figure, reset as the window opens), steps executed against
those the clock had made due by the window's last tick, and inputs taken in the window
(``node.inputs``, values / actuators = messages). Inputs taken over the whole run are
compared with those the publisher sent. The CPU is also split by thread (``/proc``, read
by the main thread at the window's ends): the stepping thread (and its CPU and wall time
inside ``_tick``; the rest is its sleeping and /diagnostics), the executor thread, and
the others (DDS, logging).

Targets, each idle and with inputs: one actuator at 1 kHz costs <= 0.25x the rclpy
node's CPU; 16 actuators <= 1.3x one actuator; 64 actuators at 1 kHz have late ticks
< 1 % and every step executed; one actuator at 4 kHz has every step executed. The exit
status is 1 when one is missed. ``--json FILE`` saves every result to FILE; ``--json``
alone prints the figures as one JSON object on the last line (``bench/figures.py``).
"""

import argparse
import ctypes
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

from figures import emit, figure  # bench/figures.py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WARMUP_S = 1.0
QUICK_S = 2.0
BASE_RATE_HZ = 1000.0
NODE_CASES = ((1, 1000.0), (16, 1000.0), (64, 1000.0), (1, 4000.0))  # (actuators, Hz)
INPUT_RATE_HZ = 500.0
FLOOR_PARTS = ('take', 'step', 'encode', 'publish')
# --floor-parts: the idle floor with only these parts of its tick (the sleep loop alone first)
FLOOR_PART_CASES = ((), ('take',), ('step',), ('encode',), ('step', 'encode'),
                    ('step', 'encode', 'publish'))
INPUT_SETTLE_S = 0.5  # after matching, before the first input: the node matches too
MATCH_TIMEOUT_S = 15.0
_NS = 10 ** 9


def _percentile(values, fraction):
    ordered = sorted(values)
    if not ordered:
        return float('nan')
    return ordered[min(len(ordered) - 1, int(fraction * len(ordered)))]


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


class _AbsoluteSleep:
    """``until(ns)``: ``clock_nanosleep`` to an absolute ``CLOCK_MONOTONIC`` time [ns]."""

    _CLOCK_MONOTONIC = _TIMER_ABSTIME = 1

    def __init__(self):
        self._sleep = ctypes.CDLL(None, use_errno=True).clock_nanosleep
        self._wake = _Timespec()
        self._wake_ref = ctypes.byref(self._wake)

    def until(self, deadline_ns):
        self._wake.tv_sec, self._wake.tv_nsec = divmod(deadline_ns, _NS)
        self._sleep(self._CLOCK_MONOTONIC, self._TIMER_ABSTIME, self._wake_ref, None)


def _thread_cpu_s():
    """Return ``{thread id: CPU time [s]}`` of every thread of this process (``/proc``)."""
    tick_s = 1.0 / os.sysconf('SC_CLK_TCK')
    cpu = {}
    for tid in os.listdir('/proc/self/task'):
        try:
            with open(f'/proc/self/task/{tid}/stat') as stat:
                fields = stat.read().rsplit(')', 1)[1].split()
        except OSError:
            continue  # the thread ended
        cpu[int(tid)] = (int(fields[11]) + int(fields[12])) * tick_s  # utime + stime
    return cpu


class _Window:
    """The measurement window on the steady clock, opened and closed by the ticking thread.

    ``tick(now_ns)``, called as each tick begins, says whether that tick is in the window.
    The first tick at or after ``start_ns`` opens it (``first = snapshot()``), the first
    at or after ``end_ns`` closes it (``last = snapshot()``, not in the window); ``cpu``
    is the process's CPU time over the wall time between the two.
    """

    def __init__(self, snapshot=lambda: None):
        self.snapshot = snapshot
        self.start_ns = self.end_ns = None
        self.starts, self.durations = [], []
        self.tick_cpu_ns = 0
        self.first = self.last = None
        self.cpu = float('nan')
        self.closed = threading.Event()
        self._cpu0_ns = self._wall0_ns = None

    def schedule(self, duration_s):
        """Open after the warm-up from now, for ``duration_s``."""
        self.start_ns = time.monotonic_ns() + int(WARMUP_S * _NS)
        self.end_ns = self.start_ns + int(duration_s * _NS)

    def tick(self, now_ns):
        if self.start_ns is None or now_ns < self.start_ns or self.closed.is_set():
            return False
        if now_ns >= self.end_ns:
            self.last = self.snapshot()
            self.cpu = (time.process_time_ns() - self._cpu0_ns) / (now_ns - self._wall0_ns)
            self.closed.set()
            return False
        if self._wall0_ns is None:
            self.first = self.snapshot()
            self._cpu0_ns, self._wall0_ns = time.process_time_ns(), now_ns
        return True

    def add(self, start_ns, duration_ns=None, cpu_ns=0):
        """Count a tick of the window: its start, wall duration and thread CPU time [ns]."""
        self.starts.append(start_ns)
        if duration_ns is not None:
            self.durations.append(duration_ns)
        self.tick_cpu_ns += cpu_ns

    def stats(self):
        """Return the CPU, the tick period and the tick duration percentiles."""
        periods = [b - a for a, b in zip(self.starts, self.starts[1:])]
        return {'cpu': self.cpu, 'ticks': len(self.starts),
                'period_p50_ms': _percentile(periods, 0.50) * 1e-6,
                'period_p99_ms': _percentile(periods, 0.99) * 1e-6,
                'period_max_ms': max(periods, default=float('nan')) * 1e-6,
                'tick_p50_us': _percentile(self.durations, 0.50) * 1e-3,
                'tick_p99_us': _percentile(self.durations, 0.99) * 1e-3}


def _spin_until(executor, deadline_ns):
    """Spin ``executor`` as ``eha_node`` does until the steady clock reaches ``deadline_ns``."""
    from eha_ros.ros.node import SPIN_TIMEOUT_S

    while True:
        remaining_s = (deadline_ns - time.monotonic_ns()) * 1e-9
        if remaining_s <= 0:
            return
        executor.spin_once(timeout_sec=min(SPIN_TIMEOUT_S, remaining_s))


def worker_sleep(spec):
    """Run a bare absolute clock_nanosleep loop."""
    sleep = _AbsoluteSleep()
    period_ns = round(_NS / spec['rate_hz'])
    window = _Window()
    window.schedule(spec['duration_s'])
    deadline_ns = time.monotonic_ns() + period_ns
    while not window.closed.is_set():
        sleep.until(deadline_ns)
        now = time.monotonic_ns()
        if window.tick(now):
            window.add(now)
        deadline_ns += period_ns
    return window.stats()


def worker_rclpy(spec):
    """Run a bare rclpy timer node publishing a one-actuator node's messages per tick."""
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64

    from eha_ros.model.actuators import Actuators
    from eha_ros.model.fleet import ActuatorFleet
    from eha_ros.recording.output_messages import FleetEncoder, node_output_topics
    from eha_ros.ros.node import OUTPUT_QOS, SPIN_TIMEOUT_S

    classes = {'sensor_msgs/msg/JointState': JointState, 'std_msgs/msg/Float64': Float64,
               'std_msgs/msg/Bool': Bool}
    rclpy.init()
    node = rclpy.create_node('eha_baseline')
    actuators = Actuators(['eha'])
    topics = node_output_topics(actuators, per_actuator=True)
    publishers = [node.create_publisher(classes[t.msg_type], t.topic, OUTPUT_QOS).publish
                  for t in topics]
    encode = FleetEncoder(actuators, topics)
    fleet = ActuatorFleet('first_order', n=1, dt=1.0 / spec['rate_hz'])
    window = _Window()

    def on_tick():
        now = time.monotonic_ns()
        timed = window.tick(now)
        for publish, data in zip(publishers, encode(fleet.state_arrays, time.time_ns()).values()):
            publish(data)
        if timed:
            window.add(now, time.monotonic_ns() - now)

    node.create_timer(1.0 / spec['rate_hz'], on_tick,
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    window.schedule(spec['duration_s'])
    while not window.closed.is_set():
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    node.destroy_node()
    rclpy.try_shutdown()
    result = window.stats()
    result['publishers'] = len(publishers)
    return result


def worker_floor(spec):
    """Run the rclpy I/O a one-actuator node cannot do without, from a sleeping thread.

    A ``clock_nanosleep`` loop at 1 kHz in a thread of its own (as the node's stepping
    thread) that per tick takes every message of the node's 6 input topics (raw, with the
    node's input QoS) and publishes the node's payloads (``publish_raw``, the node's
    output QoS without event handlers), after one fleet step and its encoding; the main
    thread spins an executor with nothing in it. No decoding, no watchdog, no recorder,
    no /diagnostics, no parameters: the floor of the node's design over rclpy. ``parts``
    (default ``FLOOR_PARTS``, all) says which of the tick's parts it does (the encoding
    left out: it publishes the payloads encoded at start).
    """
    import rclpy
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.executors import SingleThreadedExecutor

    from eha_ros.model.actuators import Actuators
    from eha_ros.model.fleet import ActuatorFleet
    from eha_ros.recording.input_messages import input_topics
    from eha_ros.recording.output_messages import FleetEncoder, node_output_topics
    from eha_ros.ros.input_subscription import TakenSubscription
    from eha_ros.ros.message_types import message_class
    from eha_ros.ros.node import INPUT_QOS, OUTPUT_QOS

    rclpy.init()
    node = rclpy.create_node('eha_floor')
    actuators = Actuators(['eha'])
    topics = node_output_topics(actuators, per_actuator=True)
    no_events = PublisherEventCallbacks(use_default_callbacks=False)
    publishers = [node.create_publisher(message_class(t.msg_type), t.topic, OUTPUT_QOS,
                                        event_callbacks=no_events) for t in topics]
    publish = [publisher.handle.publish_raw for publisher in publishers]
    takers = [TakenSubscription(node, message_class(t.msg_type), t.topic, INPUT_QOS)
              for t in input_topics(actuators)]
    encode = FleetEncoder(actuators, topics)
    fleet = ActuatorFleet('first_order', n=1, dt=1.0 / spec['rate_hz'])
    window = _Window()
    taken = [0]
    parts = set(spec.get('parts', FLOOR_PARTS))
    encoded = encode(fleet.state_arrays, time.time_ns()).values()

    def loop():
        sleep = _AbsoluteSleep()
        period_ns = round(_NS / spec['rate_hz'])
        deadline_ns = time.monotonic_ns() + period_ns
        while not window.closed.is_set():
            sleep.until(deadline_ns)
            now = time.monotonic_ns()
            timed = window.tick(now)
            if 'take' in parts:
                for taker in takers:
                    for _ in taker.take_all(10):
                        taken[0] += 1
            if 'step' in parts:
                fleet.step(0.0, 0.0)
            payloads = (encode(fleet.state_arrays, time.time_ns()).values()
                        if 'encode' in parts else encoded)
            if 'publish' in parts:
                for send, data in zip(publish, payloads):
                    send(data)
            if timed:
                window.add(now, time.monotonic_ns() - now)
            deadline_ns += period_ns

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    inputs = _start_inputs(1) if spec['inputs'] else None
    stepping = threading.Thread(target=loop)
    window.schedule(spec['duration_s'])
    stepping.start()
    while not window.closed.is_set():
        executor.spin_once(timeout_sec=0.1)
    stepping.join()
    sent = _stop_inputs(inputs) if inputs else None
    node.destroy_node()
    rclpy.try_shutdown()
    result = window.stats()
    if sent:
        result['floor_taken'], result['floor_sent'] = taken[0], 2 * sent['sent']
    return result


def worker_inputs(spec):
    """Publish ``commands`` and ``load_torques`` at ``INPUT_RATE_HZ`` until SIGTERM.

    Prints ``matched`` once both publishers have matched the node and ``INPUT_SETTLE_S``
    has passed, then, at the end, the result (messages sent per topic, CPU).
    """
    import rclpy
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64MultiArray

    stop = threading.Event()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    node = rclpy.create_node('eha_bench_inputs')
    publishers = [node.create_publisher(Float64MultiArray, topic, 10)
                  for topic in ('commands', 'load_torques')]
    give_up = time.monotonic() + MATCH_TIMEOUT_S
    while any(p.get_subscription_count() < 1 for p in publishers):
        if time.monotonic() > give_up:
            raise SystemExit('inputs: the node did not match commands and load_torques')
        time.sleep(0.01)
    time.sleep(INPUT_SETTLE_S)
    print('matched', flush=True)
    commands, loads = publishers
    n = spec['actuators']
    sleep = _AbsoluteSleep()
    period_ns = round(_NS / INPUT_RATE_HZ)
    sent = 0
    cpu0, wall0 = time.process_time(), time.monotonic()
    deadline_ns = time.monotonic_ns() + period_ns
    while not stop.is_set():
        sleep.until(deadline_ns)
        angle = 0.1 * math.sin(2.0 * math.pi * deadline_ns * 1e-9)
        commands.publish(Float64MultiArray(data=[angle] * n))
        loads.publish(Float64MultiArray(data=[10.0 * angle] * n))
        sent += 1
        deadline_ns += period_ns
    cpu = (time.process_time() - cpu0) / (time.monotonic() - wall0)
    for publisher in publishers:  # the last inputs reach the node before the process ends
        publisher.wait_for_all_acked(Duration(seconds=1))
    node.destroy_node()
    rclpy.try_shutdown()
    return {'sent': sent, 'cpu': cpu}


def _start_inputs(n):
    """Start the input publisher process for ``n`` actuators; return it once matched."""
    spec = {'kind': 'inputs', 'actuators': n}
    process = subprocess.Popen([sys.executable, __file__, '--worker', json.dumps(spec)],
                               stdout=subprocess.PIPE, text=True)
    line = process.stdout.readline().strip()
    if line != 'matched':
        process.kill()
        raise RuntimeError(f'input publisher: {line or "exited"}')
    return process


def _stop_inputs(process):
    """Stop the input publisher; return its result."""
    process.send_signal(signal.SIGTERM)
    output, _ = process.communicate(timeout=10)
    return json.loads(output.strip().splitlines()[-1])


def worker_node(spec):
    """Run the real EhaNode with ``_tick`` timed; return the figures."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from eha_ros.ros.node import EhaNode

    n, rate_hz = spec['actuators'], spec['rate_hz']
    overrides = [Parameter('rate', value=rate_hz)]
    if n > 1:
        overrides.append(Parameter('actuators', value=[f'a{i:02d}' for i in range(n)]))
    if 'per_actuator_topics' in spec:
        overrides.append(Parameter('per_actuator_topics', value=spec['per_actuator_topics']))

    window = _Window(lambda: {'steps': node.fleet.steps,
                              'timing': node.stepper.counters.as_dict(),
                              'inputs': node.inputs.as_dict()})

    class TimedNode(EhaNode):
        def _tick(self, now):
            if not window.tick(now):
                super()._tick(now)
                return
            if not window.starts:
                self._worst_steps_behind = 0  # the worst over the window
            begin, cpu = time.monotonic_ns(), time.thread_time_ns()
            super()._tick(now)
            window.add(now, time.monotonic_ns() - begin, time.thread_time_ns() - cpu)

    rclpy.init()
    node = TimedNode(parameter_overrides=overrides)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    inputs = _start_inputs(n) if spec['inputs'] else None
    window.schedule(spec['duration_s'])
    _spin_until(executor, window.start_ns)
    cpu0, wall0 = _thread_cpu_s(), time.monotonic()
    _spin_until(executor, window.end_ns)
    cpu1, wall = _thread_cpu_s(), time.monotonic() - wall0
    if not window.closed.wait(10.0):
        raise RuntimeError('the stepping thread did not close the window')
    sent = _stop_inputs(inputs) if inputs else None
    _spin_until(executor, time.monotonic_ns() + _NS // 5)  # the inputs still on the way
    stepping_thread = node._thread.native_id  # the node lets go of its thread at stop
    node.stop()

    first, last = window.first, window.last
    timing = {k: last['timing'][k] - first['timing'][k] for k in first['timing']}
    window_s = (window.starts[-1] - window.starts[0]) * 1e-9
    threads = {tid: cpu1[tid] - cpu0.get(tid, 0.0) for tid in cpu1}
    stepping = threads.pop(stepping_thread, 0.0)
    executor_cpu = threads.pop(threading.get_native_id(), 0.0)
    result = window.stats()
    result.update({
        'actuators': n, 'rate_hz': rate_hz,
        'cpu_stepping': stepping / wall, 'cpu_executor': executor_cpu / wall,
        'cpu_other': sum(threads.values()) / wall,
        'cpu_in_tick': window.tick_cpu_ns * 1e-9 / window_s,
        'wall_in_tick': sum(window.durations) * 1e-9 / window_s,
        'steps': last['steps'] - first['steps'],
        'steps_due': node.stepper.steps_at(window.starts[-1]) - first['steps'],
        'ticks_counted': timing['ticks'], 'late_ticks': timing['late_ticks'],
        'catch_up_steps': timing['catch_up_steps'], 'skipped_steps': timing['skipped_steps'],
        'worst_steps_behind': node._worst_steps_behind,
    })
    if sent:
        taken = node.inputs
        result.update({
            'inputs_sent': 2 * sent['sent'],
            'inputs_taken': (taken.commands + taken.loads) // n,
            'inputs_rejected': taken.commands_rejected + taken.loads_rejected,
            'inputs_per_s': (last['inputs']['commands'] + last['inputs']['loads']
                             - first['inputs']['commands'] - first['inputs']['loads'])
            / n / window_s,
            'cpu_publisher': sent['cpu'],
        })
    node.destroy_node()
    rclpy.try_shutdown()
    return result


WORKERS = {'floor': worker_floor, 'inputs': worker_inputs, 'node': worker_node,
           'rclpy': worker_rclpy, 'sleep': worker_sleep}


def _label(spec):
    if spec['kind'] == 'floor':
        if 'parts' in spec:
            return 'floor idle: ' + ('+'.join(spec['parts']) or 'sleep loop')
        return f'floor 1 kHz {"inputs" if spec["inputs"] else "idle"}'
    if spec['kind'] != 'node':
        return f'{spec["kind"]} {spec["rate_hz"] / 1000:g} kHz'
    label = (f'node {spec["actuators"]} x {spec["rate_hz"] / 1000:g} kHz '
             f'{"inputs" if spec["inputs"] else "idle"}')
    if spec.get('per_actuator_topics') is False:
        label += ', 2 topics'
    return label


def _specs(duration_s, variants, floor_parts):
    """Return every worker's spec.

    ``variants``: 1 actuator without per-actuator topics too; ``floor_parts``: the idle
    floor with each of ``FLOOR_PART_CASES`` too.
    """
    specs = [{'kind': kind, 'rate_hz': BASE_RATE_HZ} for kind in ('sleep', 'rclpy')]
    specs += [{'kind': 'floor', 'rate_hz': BASE_RATE_HZ, 'inputs': inputs}
              for inputs in (False, True)]
    specs += [{'kind': 'node', 'actuators': n, 'rate_hz': rate_hz, 'inputs': inputs}
              for n, rate_hz in NODE_CASES for inputs in (False, True)]
    if variants:
        specs += [{'kind': 'node', 'actuators': 1, 'rate_hz': BASE_RATE_HZ, 'inputs': inputs,
                   'per_actuator_topics': False} for inputs in (False, True)]
    if floor_parts:
        specs += [{'kind': 'floor', 'rate_hz': BASE_RATE_HZ, 'inputs': False,
                   'parts': list(parts)} for parts in FLOOR_PART_CASES]
    for spec in specs:
        spec['duration_s'] = duration_s
    return specs


def _run_worker(spec, domain_id):
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    output = subprocess.run([sys.executable, __file__, '--worker', json.dumps(spec)],
                            env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(output.strip().splitlines()[-1])


def _cell(value, fmt):
    return '-' if value is None or value != value else fmt.format(value)


def _print_tables(results):
    nodes = {label: r for label, r in results.items() if 'steps' in r}
    print(f'\n{"timing":32}{"CPU":>7}{"period p50/p99/max ms":>22}{"late":>7}{"catch-up":>9}'
          f'{"skip":>5}{"behind":>7}{"steps/due":>14}')
    for label, r in results.items():
        period = '/'.join(_cell(r[k], '{:.3f}') for k in
                          ('period_p50_ms', 'period_p99_ms', 'period_max_ms'))
        row = f'{label:32}{r["cpu"]:>7.1%}{period:>22}'
        if label in nodes:
            late = r['late_ticks'] / r['ticks_counted']
            row += (f'{late:>7.2%}{r["catch_up_steps"]:>9}{r["skipped_steps"]:>5}'
                    f'{r["worst_steps_behind"]:>7}{r["steps"]:>8}/{r["steps_due"]:<5}')
        print(row)
    print(f'\n{"CPU by thread":32}{"total":>7}{"stepping":>9}{"_tick CPU":>10}{"wall":>6}'
          f'{"_tick p50/p99 us":>17}{"executor":>9}{"other":>7}')
    for label, r in nodes.items():
        tick = '/'.join(_cell(r[k], '{:.0f}') for k in ('tick_p50_us', 'tick_p99_us'))
        print(f'{label:32}{r["cpu"]:>7.1%}{r["cpu_stepping"]:>9.1%}{r["cpu_in_tick"]:>10.1%}'
              f'{r["wall_in_tick"]:>6.1%}{tick:>17}{r["cpu_executor"]:>9.1%}'
              f'{r["cpu_other"]:>7.1%}')
    print(f'\n{"inputs":32}{"taken/sent":>13}{"per s":>7}{"rejected":>9}{"sender CPU":>11}')
    for label, r in nodes.items():
        if 'inputs_sent' in r:
            taken = f'{r["inputs_taken"]}/{r["inputs_sent"]}'
            print(f'{label:32}{taken:>13}{r["inputs_per_s"]:>7.0f}{r["inputs_rejected"]:>9}'
                  f'{r["cpu_publisher"]:>11.1%}')


def _checks(results):
    """Return the targets as ``(statement, met)`` pairs."""
    base = results['rclpy 1 kHz']
    checks = []
    for mode in ('idle', 'inputs'):
        one = results[f'node 1 x 1 kHz {mode}']
        ratio = one['cpu'] / base['cpu']
        checks.append((f'{mode}: 1 actuator 1 kHz CPU / rclpy node CPU = {ratio:.2f}x '
                       f'(target <= 0.25x); tick period p99 {one["period_p99_ms"]:.3f} ms '
                       f'(rclpy node {base["period_p99_ms"]:.3f} ms)', ratio <= 0.25))
        ratio = results[f'node 16 x 1 kHz {mode}']['cpu'] / one['cpu']
        checks.append((f'{mode}: 16 actuators / 1 actuator CPU = {ratio:.2f}x '
                       '(target <= 1.3x)', ratio <= 1.3))
        for n, rate_hz, late_limit in ((64, 1000.0, 0.01), (1, 4000.0, None)):
            r = results[f'node {n} x {rate_hz / 1000:g} kHz {mode}']
            late = r['late_ticks'] / r['ticks_counted']
            every = r['steps'] == r['steps_due'] and not r['skipped_steps']
            text = (f'{mode}: {n} actuator(s) {rate_hz / 1000:g} kHz: every step executed '
                    f'({r["steps"]}/{r["steps_due"]}, {r["skipped_steps"]} skipped)')
            if late_limit is not None:
                text += f', late ticks {late:.2%} (target < {late_limit:.0%})'
                every = every and late < late_limit
            checks.append((text, every))
    return checks


def json_figures(results):
    """Return the figures of the page (``bench/figures.py``): the targets' and the floor's.

    The CPU of one actuator and of the floor are beside the bare rclpy node's, 16
    actuators' beside one actuator's, the late ticks at 64 actuators beside one
    actuator's; the steps executed have no baseline.
    """
    base = results['rclpy 1 kHz']
    rclpy_name = 'the bare rclpy timer node, 1 kHz'
    out = []
    for mode in ('idle', 'inputs'):
        one = results[f'node 1 x 1 kHz {mode}']
        ratio = one['cpu'] / base['cpu']
        name = f'1 actuator, 1 kHz, {mode}'
        out.append(figure('node timing', f'{name}: CPU', 100 * one['cpu'], '% of a core',
                          baseline=rclpy_name, baseline_value=100 * base['cpu'],
                          target='<= 0.25x', met=ratio <= 0.25))
        floor = results[f'floor 1 kHz {mode}']
        out.append(figure('node timing', f'floor (the rclpy I/O of a one-actuator node '
                          f'alone), 1 kHz, {mode}: CPU', 100 * floor['cpu'], '% of a core',
                          baseline=rclpy_name, baseline_value=100 * base['cpu']))
        sixteen = results[f'node 16 x 1 kHz {mode}']
        out.append(figure('node timing', f'16 actuators, 1 kHz, {mode}: CPU',
                          100 * sixteen['cpu'], '% of a core', baseline=name,
                          baseline_value=100 * one['cpu'], target='<= 1.3x',
                          met=sixteen['cpu'] / one['cpu'] <= 1.3))
        out.append(figure('node timing', f'{name}: tick period p99', one['period_p99_ms'], 'ms',
                          baseline=rclpy_name, baseline_value=base['period_p99_ms']))
        for n, rate_hz in ((64, 1000.0), (1, 4000.0)):
            r = results[f'node {n} x {rate_hz / 1000:g} kHz {mode}']
            label = (f'{n} actuator{"s" if n > 1 else ""}, {rate_hz / 1000:g} kHz, {mode}')
            if n == 64:
                late = r['late_ticks'] / r['ticks_counted']
                one_late = one['late_ticks'] / one['ticks_counted']
                out.append(figure('node timing', f'{label}: late ticks', 100 * late, '%',
                                  baseline=name, baseline_value=100 * one_late,
                                  target='< 1 %', met=late < 0.01))
            every = r['steps'] == r['steps_due'] and not r['skipped_steps']
            out.append(figure(
                'node timing', f'{label}: steps executed of those due', r['steps'], 'steps',
                text=f'{r["steps"]}/{r["steps_due"]}, {r["skipped_steps"]} skipped',
                target='every step', met=every))
    return out


def main():
    """Run every worker, print the tables and the targets; optionally save as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=20.0,
                        help='seconds measured per worker (default 20)')
    parser.add_argument('--quick', action='store_true', help=f'{QUICK_S:g} s per worker')
    parser.add_argument('--json', metavar='FILE', nargs='?', const='-',
                        help='save the results to FILE; alone: print the figures as JSON '
                        'on the last line')
    parser.add_argument('--domain-id', type=int, default=77,
                        help='ROS_DOMAIN_ID of the workers (default 77)')
    parser.add_argument('--variants', action='store_true',
                        help='also 1 actuator without its per-actuator topics')
    parser.add_argument('--floor-parts', action='store_true',
                        help="also the idle floor with only some of its tick's parts")
    parser.add_argument('--worker', help=argparse.SUPPRESS)
    options = parser.parse_args()
    if options.worker:
        spec = json.loads(options.worker)
        print(json.dumps(WORKERS[spec['kind']](spec)))
        return 0
    duration_s = QUICK_S if options.quick else options.duration
    load_before = os.getloadavg()
    with open(os.path.join(ROOT, 'eha_ros', 'ros', 'node.py'), 'rb') as source:
        node_sha = hashlib.sha256(source.read()).hexdigest()[:12]
    print(f'{os.cpu_count()} CPUs, load {load_before[0]:.2f}; {duration_s:g} s per worker '
          f'after a {WARMUP_S:g} s warm-up; ROS domain {options.domain_id}; node.py sha256 '
          f'{node_sha}')
    results = {_label(spec): _run_worker(spec, options.domain_id)
               for spec in _specs(duration_s, options.variants, options.floor_parts)}
    _print_tables(results)
    checks = _checks(results)
    print()
    for mode in ('idle', 'inputs'):
        floor = results[f'floor 1 kHz {mode}']
        print(f'{mode}: floor (rclpy I/O alone) CPU / rclpy node CPU = '
              f'{floor["cpu"] / results["rclpy 1 kHz"]["cpu"]:.2f}x; the node is '
              f'{results[f"node 1 x 1 kHz {mode}"]["cpu"] / floor["cpu"]:.2f}x the floor'
              + (f' (floor took {floor["floor_taken"]}/{floor["floor_sent"]} inputs)'
                 if 'floor_taken' in floor else ''))
    for text, met in checks:
        print(f'{"ok  " if met else "MISS"} {text}')
    load_after = os.getloadavg()
    print(f'load average (1 min) before {load_before[0]:.2f}, after {load_after[0]:.2f}')
    if options.json == '-':
        from eha_ros.model.actuators import Actuators
        from eha_ros.recording.output_messages import node_output_topics
        messages = len(node_output_topics(Actuators(['eha']), per_actuator=True))
        emit('node_timing', json_figures(results), [('node timing', (
            f'{duration_s:g} s measured per worker after a {WARMUP_S:g} s warm-up, each worker '
            f'its own process; CPU = process CPU time over wall time, in % of one core; '
            f'inputs: commands and load_torques at {INPUT_RATE_HZ:g} Hz each from another '
            f'process. The bare rclpy timer node publishes the {messages} messages a '
            f'one-actuator '
            f'node publishes per tick. A bare clock_nanosleep loop at 1 kHz cost '
            f'{results["sleep 1 kHz"]["cpu"]:.1%} of a core.'))])
    elif options.json:
        with open(options.json, 'w') as file:
            json.dump({'command': sys.argv, 'node_py_sha256': node_sha, 'duration_s': duration_s,
                       'warmup_s': WARMUP_S, 'cpus': os.cpu_count(),
                       'load_before': load_before, 'load_after': load_after,
                       'results': results,
                       'checks': [{'target': text, 'met': met} for text, met in checks]},
                      file, indent=1)
    return 0 if all(met for _, met in checks) else 1


if __name__ == '__main__':
    sys.exit(main())
