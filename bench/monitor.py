"""eha_monitor's cost at 1 kHz beside the node it monitors, and its detection times.

Usage: ``python bench/monitor.py [--quick] [--domain-id N] [--json]``

- **CPU at 1 kHz**: an ``eha_node`` (one actuator, 1 kHz, no recorder) and an
  ``eha_monitor`` following it (started once the node publishes) run as processes of
  their own in ROS domain ``--domain-id``; this script drives the node with a 0.5 Hz
  sine command at 100 Hz and waits until the monitor's ``health`` reports samples, then
  measures both processes' CPU time (``/proc/PID/stat``: every thread, DDS's too) over
  ``WINDOW_S`` (``QUICK_S`` with ``--quick``) of wall time, in % of one core. The
  baseline is the node's own CPU in the same window. Twice: with the bank of twins (the
  default) and with ``--no-estimate`` (one twin). Target: the monitor with its bank
  <= 25 % of a core.
- **Per sample**: ``HealthMonitor.update`` timed over a simulated run (the library alone,
  without ROS), against one step of the scalar first-order model (``make_model``) timed
  the same way.
- **Detection times**: runs of ``eha_sim``'s ``simulate`` with a jam (on a 0.2 rad/s
  ramp), a runaway and an OFC (2 mA at 8 Hz in the current) injected at a known onset,
  the sensor noise of 1e-4 rad; each detection's latency against its bound
  (docs/prognostics.md, "Monitoring a live actuator"): the jam's
  max(jam_window_s, jam_motion_rad/v, jam_residual_rad/v) + 3 steps, the runaway's 40
  ms, the OFC's three periods.

``--json`` prints the figures as one JSON object on the last line (``bench/figures.py``).
The exit status is 1 when a target is missed.
"""

import argparse
import json
import os
import subprocess
import sys
import time

from figures import emit, figure  # bench/figures.py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
WINDOW_S, QUICK_S = 10.0, 3.0
CPU_TARGET = 25.0  # % of one core
_TICK_S = os.sysconf('SC_CLK_TCK')
_START_TIMEOUT_S = 60.0


def _env(domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    return env


def _cpu_s(pid):
    with open(f'/proc/{pid}/stat', encoding='ascii') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK_S


def cpu_at_1khz(window_s, domain_id, estimate):
    """Return (monitor %, node %) of one core over ``window_s`` of a live run."""
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import math
    import rclpy
    from rclpy.context import Context
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    env = _env(domain_id)
    node = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.node', '--ros-args',
                             '-p', 'record:=false'], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    monitor = None
    context = Context()
    rclpy.init(context=context)
    try:
        ros = rclpy.create_node('bench_monitor', context=context)
        commands = ros.create_publisher(JointState, 'joint_commands', 10)
        states, reports = [], []
        ros.create_subscription(JointState, 'joint_states', states.append, 10)
        ros.create_subscription(String, '/eha_monitor/health',
                                lambda m: reports.append(json.loads(m.data)), 10)
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(ros)
        deadline = time.monotonic() + _START_TIMEOUT_S
        while not states:  # the node runs: the monitor starts beside it
            if time.monotonic() > deadline:
                raise RuntimeError('the node published no joint_states')
            executor.spin_once(timeout_sec=0.05)
        monitor = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.monitor']
                                   + ([] if estimate else ['--no-estimate']), env=env,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                   text=True)
        while commands.get_subscription_count() < 2:
            if time.monotonic() > deadline:
                raise RuntimeError('the monitor did not subscribe to joint_commands')
            executor.spin_once(timeout_sec=0.05)
        began = time.monotonic()

        def drive(until):
            while time.monotonic() < until:
                t = time.monotonic() - began
                message = JointState(name=['eha'], position=[0.1 * math.sin(math.pi * t)])
                message.header.stamp = ros.get_clock().now().to_msg()
                commands.publish(message)
                executor.spin_once(timeout_sec=0.01)

        deadline = began + _START_TIMEOUT_S
        while not (reports and reports[-1]['eha']['time_s'] is not None):
            if time.monotonic() > deadline or monitor.poll() is not None:
                raise RuntimeError('the monitor reported no sample: ' + (
                    monitor.stderr.read() if monitor.poll() is not None else 'timed out'))
            drive(time.monotonic() + 0.1)
        drive(time.monotonic() + 1.0)  # warm-up
        start = time.monotonic()
        monitor_start, node_start = _cpu_s(monitor.pid), _cpu_s(node.pid)
        drive(start + window_s)
        wall = time.monotonic() - start
        monitor_cpu, node_cpu = _cpu_s(monitor.pid) - monitor_start, _cpu_s(node.pid) - node_start
        if reports[-1]['eha']['failures']:
            raise RuntimeError(f'the monitor reported a failure: {reports[-1]["eha"]}')
        executor.shutdown()
        ros.destroy_node()
        return 100.0 * monitor_cpu / wall, 100.0 * node_cpu / wall
    finally:
        rclpy.try_shutdown(context=context)
        for process in (monitor, node):
            if process is not None:
                process.terminate()
                process.wait(30)


def per_sample(duration_s):
    """Return (us per update with the bank, without, us per scalar model step)."""
    from eha_ros import make_model
    from eha_ros.health.monitor import HealthMonitor
    from eha_ros.sim.fault_schedule import FaultSchedule
    from eha_ros.sim.profiles import parse_profile
    from eha_ros.sim.simulation import simulate
    run = simulate(make_model('first_order', None, 1e-3), parse_profile('sine:5deg,0.5@0'),
                   parse_profile('sine:20,0.2@0'), duration_s,
                   FaultSchedule.parse(['sensor_noise_rad=1e-4', 'seed=3']))
    samples = list(zip(run.t.tolist(), run.command.tolist(), run.load_torque.tolist(),
                       run.measured_angle.tolist()))
    costs = []
    for estimate in (True, False):
        monitor = HealthMonitor(estimate=estimate)
        began = time.perf_counter()
        for sample in samples:
            monitor.update(*sample)
        costs.append(1e6 * (time.perf_counter() - began) / len(samples))
    model = make_model('first_order', None, 1e-3)
    began = time.perf_counter()
    for _, command, load, _ in samples:
        model.step(command, load)
    costs.append(1e6 * (time.perf_counter() - began) / len(samples))
    return costs


def detections():
    """Return [(case, latency s, bound s)] of the three failures on simulated runs."""
    from eha_ros import make_model
    from eha_ros.health.monitor import HealthMonitor, MonitorThresholds
    from eha_ros.sim.fault_schedule import FaultSchedule
    from eha_ros.sim.profiles import parse_profile
    from eha_ros.sim.simulation import simulate
    th = MonitorThresholds()
    noise = ['sensor_noise_rad=1e-4', 'seed=3']
    speed = 0.2
    cases = [
        ('a jam on a 0.2 rad/s ramp', 'jam', f'ramp:{speed}@0.2', 'const:0', 1.5,
         ['jam=true@1.0'], max(th.jam_window_s, th.jam_motion_rad / speed,
                               th.jam_residual_rad / speed) + 0.003),
        ('a runaway (+1) from rest', 'runaway', 'const:0.1', 'const:0', 1.3,
         ['runaway=1@1.0'], 0.04),
        ('an OFC of 2 mA at 8 Hz in the current', 'oscillation', 'sine:5deg,0.5@0',
         'sine:20,0.2@0', 2.0, ['oscillation_hz=8', 'oscillation_amplitude=0.002@1.0'],
         3.0 / 8.0),
    ]
    results = []
    for name, kind, command, load, duration, faults, bound in cases:
        run = simulate(make_model('first_order', None, 1e-3), parse_profile(command),
                       parse_profile(load), duration, FaultSchedule.parse(faults + noise))
        monitor = HealthMonitor()
        for k in range(len(run.t)):
            monitor.update(float(run.t[k]), float(run.command[k]),
                           float(run.load_torque[k]), float(run.measured_angle[k]))
        found = [t for k, t in monitor.failures if k == kind]
        latency = found[0] - 1.0 if found and monitor.failures[0][0] == kind else None
        results.append((name, latency, bound))
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='a short CPU window')
    parser.add_argument('--domain-id', type=int, default=os.getpid() % 100 + 101)
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    options = parser.parse_args()
    window = QUICK_S if options.quick else WINDOW_S
    figures, missed = [], False
    for estimate in (True, False):
        monitor_pct, node_pct = cpu_at_1khz(window, options.domain_id, estimate)
        what = 'with its bank of twins' if estimate else 'one twin (--no-estimate)'
        print(f'monitor {what}: {monitor_pct:.1f} % of a core; the node {node_pct:.1f} %')
        met = monitor_pct <= CPU_TARGET if estimate else None
        missed |= met is False
        figures.append(figure('prognostics', f'eha_monitor CPU at 1 kHz, {what}', monitor_pct,
                              '% of a core', baseline='eha_node at 1 kHz, same window',
                              baseline_value=node_pct,
                              target=f'<= {CPU_TARGET:g} % of a core' if estimate else None,
                              met=met))
    bank, single, model = per_sample(2.0 if options.quick else 10.0)
    print(f'per sample: {bank:.1f} us with the bank, {single:.1f} us one twin, '
          f'{model:.2f} us a scalar model step')
    for name, value in (('HealthMonitor.update, bank of twins', bank),
                        ('HealthMonitor.update, one twin', single)):
        figures.append(figure('prognostics', name, value, 'us/sample',
                              baseline='one scalar first-order step', baseline_value=model))
    for name, latency, bound in detections():
        met = latency is not None and 0.0 < latency <= bound
        missed |= not met
        print(f'{name}: detected after {latency} s (bound {bound:.3f} s)')
        figures.append(figure('prognostics', f'eha_monitor detects {name}',
                              None if latency is None else 1e3 * latency, 'ms',
                              target=f'<= {1e3 * bound:.0f} ms', met=met))
    if options.json:
        emit('monitor', figures)
    return 1 if missed else 0


if __name__ == '__main__':
    sys.exit(main())
