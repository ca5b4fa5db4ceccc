"""Timing of the eha node at 1 kHz and 2 kHz against two baselines, in one run.

Usage: ``python bench/node_timing.py [--duration 60] [--rates 1000 2000]``

For each rate, three workers run one after the other, each in its own process (so the CPU
figures are per process, DDS threads included), for ``--duration`` seconds after a 1 s
warm-up:

- ``node``: the real ``EhaNode`` (first-order model, default parameters, 8 topics
  published per step, /diagnostics at 1 Hz) spun as ``eha_node`` spins it;
- ``rclpy``: a minimal rclpy node whose steady-clock timer publishes the same 8 messages
  (the same CDR bytes, same QoS) per tick, with no model and no catch-up;
- ``sleep``: a bare ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` loop.

Reported: model-time drift (model steps x dt minus the steady-clock time since the lock
was anchored, read as each tick begins: at the last tick and the worst over the run;
between ticks the model waits, by design, for the next tick), steps executed against steps
expected from the clock at the last tick,
tick period p50/p99/max, callback time p50/p99 and CPU use (process CPU time / wall time).
Targets (issue 3): |drift| within one step, every step executed, node CPU <= 1.5x the
rclpy baseline. No subscriber is attached in any worker: the figures are the emulator's
own cost.
"""

import argparse
import ctypes
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WARMUP_S = 1.0


def _percentile(values, fraction):
    ordered = sorted(values)
    if not ordered:
        return float('nan')
    return ordered[min(len(ordered) - 1, int(fraction * len(ordered)))]


def _tick_stats(starts_ns, durations_ns):
    periods = [b - a for a, b in zip(starts_ns, starts_ns[1:])]
    return {
        'ticks': len(starts_ns),
        'period_p50_ms': _percentile(periods, 0.50) * 1e-6,
        'period_p99_ms': _percentile(periods, 0.99) * 1e-6,
        'period_max_ms': max(periods, default=float('nan')) * 1e-6,
        'callback_p50_us': _percentile(durations_ns, 0.50) * 1e-3,
        'callback_p99_us': _percentile(durations_ns, 0.99) * 1e-3,
    }


def _run_window(spin_once, duration_s):
    """Spin through the warm-up, then measure CPU and wall time over ``duration_s``."""
    end_warmup = time.monotonic() + WARMUP_S
    while time.monotonic() < end_warmup:
        spin_once()
    cpu0, wall0 = time.process_time(), time.monotonic()
    while time.monotonic() < wall0 + duration_s:
        spin_once()
    return wall0, (time.process_time() - cpu0) / (time.monotonic() - wall0)


def worker_node(rate_hz, duration_s):
    """Run the real EhaNode with its tick callback timed; return the figures."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from eha_ros.ros.node import EhaNode, SPIN_TIMEOUT_S

    starts, durations, steps_after = [], [], []
    recording = [False]

    class TimedNode(EhaNode):
        def _on_tick(self):
            start = time.monotonic_ns()
            super()._on_tick()
            if recording[0]:
                starts.append(start)
                durations.append(time.monotonic_ns() - start)
                steps_after.append(self.model.steps)

    rclpy.init()
    node = TimedNode(parameter_overrides=[Parameter('rate', value=float(rate_hz))])
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin_once():
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)

    end_warmup = time.monotonic() + WARMUP_S
    while time.monotonic() < end_warmup:
        spin_once()
    recording[0] = True
    steps0 = node.model.steps
    cpu0, wall0 = time.process_time(), time.monotonic()
    while time.monotonic() < wall0 + duration_s:
        spin_once()
    cpu = (time.process_time() - cpu0) / (time.monotonic() - wall0)
    # drift at each tick: the model's own step count x dt against the steady clock read
    # when the tick began, since the lock was anchored (the first tick's grid time)
    origin_ns = node.stepper.step_time_ns(0)
    dt = node.model.dt
    drifts = [n * dt - (t - origin_ns) * 1e-9 for t, n in zip(starts, steps_after)]
    expected = (starts[-1] - origin_ns) * rate_hz // 1e9
    counters = node.stepper.counters
    result = _tick_stats(starts, durations)
    result.update({
        'cpu': cpu, 'drift_steps': drifts[-1] * rate_hz,
        'drift_worst_steps': max(drifts, key=abs) * rate_hz,
        'steps': steps_after[-1], 'steps_expected': int(expected),
        'steps_in_window': steps_after[-1] - steps0,
        'catch_up_steps': counters.catch_up_steps, 'late_ticks': counters.late_ticks,
        'skipped_steps': counters.skipped_steps,
    })
    node.destroy_node()
    rclpy.try_shutdown()
    return result


def worker_rclpy(rate_hz, duration_s):
    """Run a model-free rclpy node publishing the same 8 messages per tick."""
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64

    from eha_ros.recording.cdr import encode_bool, encode_float64, encode_joint_state
    from eha_ros.ros.node import OUTPUT_QOS, SPIN_TIMEOUT_S

    rclpy.init()
    node = rclpy.create_node('eha_baseline')
    joint = node.create_publisher(JointState, 'joint_states', OUTPUT_QOS)
    floats = [node.create_publisher(Float64, t, OUTPUT_QOS) for t in (
        'friction/torque', 'servo/current', 'valve/spool_position', 'valve/pressure')]
    bools = [node.create_publisher(Bool, t, OUTPUT_QOS)
             for t in ('friction/stuck', 'friction/aiding')]
    starts, durations = [], []
    recording = [False]
    names = ['eha']

    def on_tick():
        start = time.monotonic_ns()
        sec, nanosec = divmod(time.time_ns(), 10 ** 9)
        joint.publish(encode_joint_state(sec, nanosec, '', names, (0.1,), (0.0,), (1.0,)))
        for publisher in floats:
            publisher.publish(encode_float64(0.5))
        for publisher in bools:
            publisher.publish(encode_bool(True))
        if recording[0]:
            starts.append(start)
            durations.append(time.monotonic_ns() - start)

    node.create_timer(1.0 / rate_hz, on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin_once():
        recording[0] = time.monotonic() >= start_s + WARMUP_S
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)

    start_s = time.monotonic()
    _, cpu = _run_window(spin_once, duration_s)
    result = _tick_stats(starts, durations)
    result['cpu'] = cpu
    node.destroy_node()
    rclpy.try_shutdown()
    return result


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


def worker_sleep(rate_hz, duration_s):
    """Run a bare absolute clock_nanosleep loop at ``rate_hz``."""
    libc = ctypes.CDLL(None, use_errno=True)
    clock_monotonic, timer_abstime = 1, 1
    period = int(round(1e9 / rate_hz))
    wake = _Timespec()
    starts = []
    next_ns = time.monotonic_ns() + period
    end_warmup = time.monotonic_ns() + int(WARMUP_S * 1e9)
    while time.monotonic_ns() < end_warmup:
        wake.tv_sec, wake.tv_nsec = divmod(next_ns, 10 ** 9)
        libc.clock_nanosleep(clock_monotonic, timer_abstime, ctypes.byref(wake), None)
        next_ns += period
    cpu0, wall0 = time.process_time(), time.monotonic()
    end = time.monotonic_ns() + int(duration_s * 1e9)
    while next_ns < end:
        wake.tv_sec, wake.tv_nsec = divmod(next_ns, 10 ** 9)
        libc.clock_nanosleep(clock_monotonic, timer_abstime, ctypes.byref(wake), None)
        starts.append(time.monotonic_ns())
        next_ns += period
    result = _tick_stats(starts, [])
    result['cpu'] = (time.process_time() - cpu0) / (time.monotonic() - wall0)
    return result


WORKERS = {'node': worker_node, 'rclpy': worker_rclpy, 'sleep': worker_sleep}


def _run_worker(kind, rate_hz, duration_s):
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 101))
    output = subprocess.run(
        [sys.executable, __file__, '--worker', kind, '--rates', str(rate_hz),
         '--duration', str(duration_s)],
        env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(output.strip().splitlines()[-1])


def _print_table(rate_hz, results):
    node, rclpy_, sleep = results['node'], results['rclpy'], results['sleep']
    print(f'\n== {rate_hz:g} Hz ==')
    print(f'{"":24}{"eha node":>12}{"rclpy base":>12}{"nanosleep":>12}')
    for key, label, fmt in (
            ('period_p50_ms', 'tick period p50 [ms]', '{:.3f}'),
            ('period_p99_ms', 'tick period p99 [ms]', '{:.3f}'),
            ('period_max_ms', 'tick period max [ms]', '{:.3f}'),
            ('callback_p50_us', 'callback p50 [us]', '{:.1f}'),
            ('callback_p99_us', 'callback p99 [us]', '{:.1f}'),
            ('cpu', 'CPU [% of a core]', '{:.1%}')):
        cells = [fmt.format(r[key]) if key in r and r[key] == r[key] else '-'
                 for r in (node, rclpy_, sleep)]
        print(f'{label:24}' + ''.join(f'{c:>12}' for c in cells))
    ratio = node['cpu'] / rclpy_['cpu']
    print(f'model-time drift at the last tick {node["drift_steps"]:+.3f} steps, worst over '
          f'{node["ticks"]} ticks {node["drift_worst_steps"]:+.3f} steps (target: within 1)')
    print(f'steps executed {node["steps"]} / expected {node["steps_expected"]} at the last '
          f'tick ({node["steps_in_window"]} in the window); catch-up '
          f'{node["catch_up_steps"]}, late ticks {node["late_ticks"]}, skipped '
          f'{node["skipped_steps"]}')
    print(f'CPU node / rclpy baseline: {ratio:.2f}x (target <= 1.5x)')
    met = (abs(node['drift_worst_steps']) <= 1.0 and node['skipped_steps'] == 0
           and abs(node['steps'] - node['steps_expected']) <= 1 and ratio <= 1.5)
    print('targets met' if met else 'TARGETS NOT MET')


def main():
    """Run every worker at every rate and print the side-by-side tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=60.0, help='seconds per worker')
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 2000.0])
    parser.add_argument('--worker', choices=sorted(WORKERS), help=argparse.SUPPRESS)
    options = parser.parse_args()
    if options.worker:
        print(json.dumps(WORKERS[options.worker](options.rates[0], options.duration)))
        return 0
    print(f'{os.cpu_count()} CPUs; {options.duration:g} s per worker after a '
          f'{WARMUP_S:g} s warm-up')
    for rate_hz in options.rates:
        results = {kind: _run_worker(kind, rate_hz, options.duration) for kind in WORKERS}
        _print_table(rate_hz, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())
