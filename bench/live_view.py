"""What the live view costs the emulator node: its CPU and late ticks with and without it.

Usage: ``python bench/live_view.py [--duration 15 | --quick] [--domain-id 83] [--json]``

One ``eha_node`` (one actuator at 1 kHz, default parameters, ``record:=false``) runs
through every phase, in ROS domain ``--domain-id`` with discovery on localhost only;
each phase is measured over ``--duration`` seconds after ``SETTLE_S``:

1. without eha_live (the baseline);
2. ``eha_live`` running (default ``--max-rate``), no client connected;
3. a client connected (the Foxglove WebSocket protocol, test/foxglove_client.py)
   subscribed to every topic the shipped layout (config/foxglove/eha_live.json) shows;
4. the same with ``eha_live --max-rate 0`` (every message passed on);
5. without eha_live again (the baseline is the mean of 1 and 5).

CPU is a process's CPU time (every thread, DDS's too, from ``/proc/PID/stat``) over the
phase's wall time, in % of one core; the node's is compared with the baseline, and
eha_live's own is given beside it. Late ticks are the node's own count
(``/diagnostics``, ``<node>: timing``: ``late_ticks`` over ``steps``, read by a probe
in this process in every phase alike). Target: eha_live running without a client
costs the node <= ``IDLE_TARGET`` of the baseline (it subscribes to nothing then).
``--quick``: ``QUICK_S`` s phases. ``--json`` also prints the figures as one JSON object
on the last line (``bench/figures.py``).
"""

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

from figures import emit, figure  # bench/figures.py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, 'test')]
from foxglove_client import FoxgloveClient  # noqa: E402, I100 (test/foxglove_client.py)

DURATION_S = 15.0
QUICK_S = 3.0
SETTLE_S = 1.0
START_TIMEOUT_S = 120.0
IDLE_TARGET = 1.1
LAYOUT = os.path.join(ROOT, 'config', 'foxglove', 'eha_live.json')
SUBJECT = 'live view'


def _env(domain_id):
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _cpu_s(pid):
    """Return the CPU time [s] of process ``pid`` so far (user + system, every thread)."""
    with open(f'/proc/{pid}/stat') as stat:
        fields = stat.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class _Process:
    """A child process whose output lines are kept; :meth:`wait_for` a line's pattern."""

    def __init__(self, argv, env):
        self.process = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True)
        self.lines = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.process.stdout:
            self.lines.append(line.rstrip('\n'))

    def wait_for(self, pattern, timeout_s=START_TIMEOUT_S):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in list(self.lines):
                match = re.search(pattern, line)
                if match:
                    return match
            if self.process.poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f'no line matching {pattern!r}: ' + ' | '.join(self.lines[-5:]))

    def stop(self, timeout_s=20.0):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                return self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
        return self.process.wait(timeout_s)


class _Timing:
    """The node's latest ``steps`` and ``late_ticks`` from /diagnostics, in a thread."""

    def __init__(self):
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        self.latest = None
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('live_view_bench', context=self.context)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on(self, array):
        for status in array.status:
            if status.name.endswith(': timing'):
                values = {v.key: v.value for v in status.values}
                self.latest = (int(values['steps']), int(values['late_ticks']))

    def _spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.1)

    def close(self):
        import rclpy
        self.running = False
        self.thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _layout_topics():
    with open(LAYOUT, encoding='utf-8') as stream:
        panels = json.load(stream)['configById']
    return sorted({path['value'].partition('.')[0] for panel in panels.values()
                   for path in panel.get('paths', ())} | {
        panel[key] for panel in panels.values()
        for key in ('topicPath', 'topicToRender') if key in panel})


class _Watcher:
    """A Foxglove client of ``url`` on the layout's topics, counting messages in a thread."""

    def __init__(self, url):
        self.client = FoxgloveClient(url)
        topics = _layout_topics()
        self.client.wait_for_channels(topics)
        self.client.subscribe(topics)
        self.count = 0
        self.running = True
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        while self.running:
            try:
                for _ in self.client.messages(0.5):
                    self.count += 1
                    if not self.running:
                        return
            except TimeoutError:
                continue
            except Exception:  # the connection closed under the reader
                return

    def close(self):
        self.running = False
        self.thread.join(5.0)
        self.client.close()


def _measure(node, live, timing, watcher, duration_s):
    """Return one phase's figures after ``SETTLE_S``, over ``duration_s``."""
    time.sleep(SETTLE_S)
    pids = [node.process.pid] + ([live.process.pid] if live else [])
    start = (time.monotonic(), [_cpu_s(pid) for pid in pids], timing.latest,
             watcher.count if watcher else 0)
    time.sleep(duration_s)
    end = (time.monotonic(), [_cpu_s(pid) for pid in pids], timing.latest,
           watcher.count if watcher else 0)
    wall = end[0] - start[0]
    cpu = [100.0 * (b - a) / wall for a, b in zip(start[1], end[1])]
    steps, late = (end[2][0] - start[2][0], end[2][1] - start[2][1]) \
        if start[2] and end[2] else (0, 0)
    return {'node_cpu': cpu[0], 'live_cpu': cpu[1] if live else None,
            'late_ticks': late, 'steps': steps,
            'messages_per_s': (end[3] - start[3]) / wall}


def _live(domain_id, *args):
    live = _Process([sys.executable, '-m', 'eha_ros.cli.live', '--port', '0', *args],
                    _env(domain_id))
    url = live.wait_for(r'on (ws://\S+)$').group(1)
    return live, url


def run(duration_s, domain_id):
    """Run the five phases; return ``{phase: figures}``."""
    os.environ.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    node = _Process([sys.executable, '-m', 'eha_ros.cli.node', '--ros-args', '-p',
                     'record:=false'], _env(domain_id))
    timing = _Timing()
    phases = {}
    try:
        node.wait_for(r'ready in ')
        deadline = time.monotonic() + START_TIMEOUT_S
        while timing.latest is None and time.monotonic() < deadline:
            time.sleep(0.05)
        phases['without'] = _measure(node, None, timing, None, duration_s)
        live, url = _live(domain_id)
        try:
            phases['idle'] = _measure(node, live, timing, None, duration_s)
            watcher = _Watcher(url)
            try:
                phases['watched'] = _measure(node, live, timing, watcher, duration_s)
            finally:
                watcher.close()
        finally:
            live.stop()
        live, url = _live(domain_id, '--max-rate', '0')
        try:
            watcher = _Watcher(url)
            try:
                phases['every'] = _measure(node, live, timing, watcher, duration_s)
            finally:
                watcher.close()
        finally:
            live.stop()
        phases['without again'] = _measure(node, None, timing, None, duration_s)
    finally:
        timing.close()
        node.stop()
    return phases


LABELS = {'idle': 'eha_live running, no client',
          'watched': "eha_live, a client on the layout's topics (--max-rate 100)",
          'every': "eha_live --max-rate 0, a client on the layout's topics"}


def figures(phases):
    """Return the figures of ``phases`` (``bench/figures.py``)."""
    baseline = (phases['without']['node_cpu'] + phases['without again']['node_cpu']) / 2
    name = 'eha_node without eha_live (mean of the first and last phase)'
    out = []
    for phase, label in LABELS.items():
        found = phases[phase]
        idle = phase == 'idle'
        ratio = found['node_cpu'] / baseline if baseline else None
        out.append(figure(SUBJECT, f'eha_node CPU, {label}', found['node_cpu'], '% core',
                          baseline=name, baseline_value=baseline,
                          target=f'<= {IDLE_TARGET:g}x' if idle else None,
                          met=(ratio is not None and ratio <= IDLE_TARGET) if idle else None))
        out.append(figure(SUBJECT, f'eha_live CPU, {label}', found['live_cpu'], '% core',
                          baseline=name, baseline_value=baseline))
    for phase in ('without', *LABELS, 'without again'):
        found = phases[phase]
        label = LABELS.get(phase, f'{phase} eha_live')
        out.append(figure(SUBJECT, f'eha_node late ticks, {label}', found['late_ticks'],
                          text=f'{found["late_ticks"]}/{found["steps"]}'))
    for phase in ('watched', 'every'):
        out.append(figure(SUBJECT, f'messages a second the client received, {LABELS[phase]}',
                          phases[phase]['messages_per_s'], '1/s'))
    return out


def main():
    """Measure and print; with ``--json`` the figures last. Exit 1 if the target is missed."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=DURATION_S,
                        help=f'seconds per phase (default {DURATION_S:g})')
    parser.add_argument('--quick', action='store_true', help=f'{QUICK_S:g} s phases')
    parser.add_argument('--domain-id', type=int, default=83,
                        help='the ROS domain of the node and eha_live (default 83)')
    parser.add_argument('--json', action='store_true',
                        help='print the figures as one JSON object on the last line')
    options = parser.parse_args()
    phases = run(QUICK_S if options.quick else options.duration, options.domain_id)
    for phase, found in phases.items():
        live = (f', eha_live {found["live_cpu"]:.1f} % core'
                if found['live_cpu'] is not None else '')
        print(f'{LABELS.get(phase, phase + " eha_live"):60s} node {found["node_cpu"]:.1f} % '
              f'core{live}, late ticks {found["late_ticks"]}/{found["steps"]}, '
              f'{found["messages_per_s"]:.0f} messages/s to the client')
    results = figures(phases)
    if options.json:
        emit('live_view', results)
    return 1 if any(result['met'] is False for result in results) else 0


if __name__ == '__main__':
    sys.exit(main())
