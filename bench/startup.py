"""Each console script's time from its start to its first work, on a warm cache.

Usage: ``python bench/startup.py [--rounds 5 | --quick] [--domain-id 79] [--json]``

Every job is a whole process started as a user starts it (the console scripts installed
beside this interpreter, without ``PYTHONPATH``), in a temporary working directory, in
ROS domain ``--domain-id`` with discovery on localhost only, timed from its start:

- the baselines: ``python -c pass`` (the interpreter alone) and ``python -c 'import
  numpy'`` (the least any numpy program pays), to its exit;
- a minimal job of the offline scripts, to its exit: ``eha_sim`` one 1 ms step,
  ``eha_replay`` of a 0.05 s run file (made by ``eha_sim --mcap`` before, untimed),
  ``eha_characterize`` its step procedure alone;
- ``--help`` of every console script of ``CONSOLE_SCRIPTS`` (and any other ``eha_*``
  installed), to its exit; a script that is not installed is named as such, one that has
  not exited after ``HELP_TIMEOUT_S`` is stopped and reported as not exiting;
- ``eha_node`` (``record:=false``): to its INFO log line containing ``ready in ``; while
  the node has no such line, to the first ``joint_states`` message a probe in this
  process receives (best effort, so it matches any publisher), labelled so.

The jobs run in rounds, each round every job once (the baselines first), after one round
that warms the caches and is not counted; each figure is the median over the rounds,
beside the ``import numpy`` baseline's median.

Target: each script's time <= ``TARGET_S`` (0.3 s). ``--quick`` runs ``QUICK_ROUNDS``
rounds; ``--json`` also prints the figures as one JSON object on the last line
(``bench/figures.py``).
"""

import argparse
import glob
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from figures import emit, figure  # bench/figures.py

ROUNDS = 5
QUICK_ROUNDS = 2
TARGET_S = 0.3
HELP_TIMEOUT_S = 15.0
JOB_TIMEOUT_S = 120.0
NODE_TIMEOUT_S = 60.0
READY_AFTER_FIRST_MESSAGE_S = 2.0  # how long the ready line may follow the first message
CONSOLE_SCRIPTS = ('eha_sim', 'eha_node', 'eha_scenario', 'eha_demo', 'eha_replay',
                   'eha_characterize', 'eha_ctl')
_READY = re.compile(r'ready in ([0-9.]+) s(?: \(([0-9.na]+) s since the process started\))?')


def user_env(domain_id):
    """Return this environment as a user's: no ``PYTHONPATH``, the bench's ROS domain."""
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'  # each log line as it is written
    return env


def _stop(process, timeout_s=20.0):
    """SIGINT ``process`` (our own child), then SIGKILL it if it has not exited."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def timed_exit(argv, env, cwd, timeout_s):
    """Return (seconds from start to exit, exit status), or (None, 'timeout')."""
    began = time.perf_counter()
    process = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        status = process.wait(timeout_s)
    except subprocess.TimeoutExpired:
        _stop(process)
        return None, 'timeout'
    return time.perf_counter() - began, status


class Probe:
    """A node in this process that notes when a ``joint_states`` message first arrives."""

    def __init__(self):
        """Join the domain of this process's environment."""
        import rclpy
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import JointState

        self._rclpy = rclpy
        self._qos, self._type = qos_profile_sensor_data, JointState
        rclpy.init()
        self.node = rclpy.create_node('eha_bench_startup_probe')
        self._subscription = None
        self.received = None

    def _on_message(self, _):
        if self.received is None:
            self.received = time.perf_counter()

    def listen(self):
        """Subscribe afresh (best effort, volatile): no message of an earlier node is kept."""
        if self._subscription is not None:
            self.node.destroy_subscription(self._subscription)
        self.received = None
        self._subscription = self.node.create_subscription(
            self._type, '/joint_states', self._on_message, self._qos)

    def wait_first(self, timeout_s, alive):
        """Spin until a message arrives (return its time) or ``alive()`` is false."""
        give_up = time.monotonic() + timeout_s
        while self.received is None and time.monotonic() < give_up and alive():
            self._rclpy.spin_once(self.node, timeout_sec=0.005)
        return self.received

    def close(self):
        """Leave the domain."""
        self.node.destroy_node()
        self._rclpy.try_shutdown()


def node_ready(argv, env, cwd, probe):
    """Start the node, wait for its first message and its ready line, stop it.

    Return (s from the start to its ready line or None, that line, s to its first
    ``joint_states`` message or None, its exit status after SIGINT).
    """
    lines = []
    ready = {}
    probe.listen()
    began = time.perf_counter()
    process = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)

    def read():
        for line in process.stdout:
            lines.append(line)
            if 'ready in ' in line and 'at' not in ready:
                ready['at'], ready['line'] = time.perf_counter(), line.strip()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    first = probe.wait_first(NODE_TIMEOUT_S, lambda: process.poll() is None)
    give_up = time.monotonic() + READY_AFTER_FIRST_MESSAGE_S
    while 'at' not in ready and time.monotonic() < give_up and process.poll() is None:
        time.sleep(0.01)
    _stop(process)
    reader.join(5.0)
    if first is None and 'at' not in ready:
        raise RuntimeError('eha_node published nothing and logged no ready line: '
                           + ''.join(lines[-5:]).strip())
    return (ready['at'] - began if 'at' in ready else None, ready.get('line'),
            None if first is None else first - began, process.returncode)


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def main():
    """Time every job over the rounds; print the figures (and their JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rounds', type=int, default=ROUNDS, help=f'default {ROUNDS}')
    parser.add_argument('--quick', action='store_true', help=f'{QUICK_ROUNDS} rounds')
    parser.add_argument('--domain-id', type=int, default=79,
                        help='ROS_DOMAIN_ID of the jobs and the probe (default 79)')
    parser.add_argument('--json', action='store_true',
                        help='also print the figures as JSON on the last line')
    args = parser.parse_args()
    rounds = QUICK_ROUNDS if args.quick else args.rounds
    env = user_env(args.domain_id)
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    bin_dir = os.path.dirname(sys.executable)
    scripts = list(CONSOLE_SCRIPTS) + sorted(
        name for name in (os.path.basename(p) for p in glob.glob(os.path.join(bin_dir, 'eha_*')))
        if name not in CONSOLE_SCRIPTS)
    installed = [name for name in scripts if os.access(os.path.join(bin_dir, name), os.X_OK)]
    missing = [name for name in scripts if name not in installed]

    def script(name):
        return os.path.join(bin_dir, name)

    with tempfile.TemporaryDirectory(prefix='eha_startup_') as cwd:
        run_file = os.path.join(cwd, 'run.mcap')
        # (the command as shown, its argv, what it does beyond starting)
        jobs = [('python -c pass', [sys.executable, '-c', 'pass'], None),
                ("python -c 'import numpy'", [sys.executable, '-c', 'import numpy'], None)]
        if 'eha_sim' in installed:
            subprocess.run([script('eha_sim'), '--duration', '0.05', '--mcap', run_file],
                           cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL)
            jobs.append(('eha_sim --duration 0.001', [script('eha_sim'), '--duration',
                                                      '0.001'], 'one 1 ms step'))
            if 'eha_replay' in installed:
                jobs.append(('eha_replay RUN.mcap', [script('eha_replay'), run_file],
                             'verifies a 0.05 s run file'))
        if 'eha_characterize' in installed:
            jobs.append(('eha_characterize --procedures step',
                         [script('eha_characterize'), '--procedures', 'step'],
                         'its step procedure alone'))
        jobs += [(f'{name} --help', [script(name), '--help'], None) for name in installed]
        times = {label: [] for label, _, _ in jobs}
        failures = {}
        node = {'ready': [], 'first': [], 'lines': []}
        probe = Probe() if 'eha_node' in installed else None
        try:
            for round_ in range(rounds + 1):  # round 0 warms the caches
                for label, argv, _ in jobs:
                    if label in failures:
                        continue
                    timeout_s = HELP_TIMEOUT_S if label.endswith('--help') else JOB_TIMEOUT_S
                    seconds, status = timed_exit(argv, env, cwd, timeout_s)
                    if status != 0:
                        failures[label] = (f'did not exit within {timeout_s:g} s'
                                           if status == 'timeout' else f'exit {status}')
                    elif round_:
                        times[label].append(seconds)
                if probe is not None and 'error' not in node:
                    try:
                        ready_s, line, first_s, _ = node_ready(
                            [script('eha_node'), '--ros-args', '-p', 'record:=false'], env,
                            cwd, probe)
                    except RuntimeError as error:
                        node['error'] = str(error)
                    else:
                        if round_:
                            node['ready'].append(ready_s)
                            node['first'].append(first_s)
                            node['lines'].append(line)
                print(f'round {round_}{" (warm-up)" if not round_ else ""} done', flush=True)
        finally:
            if probe is not None:
                probe.close()

    base = _median(times["python -c 'import numpy'"])
    interpreter = _median(times['python -c pass'])
    figures = []
    print(f'median over {rounds} rounds (warm cache), to the exit unless said otherwise:')
    for label, _, what in jobs:
        value = _median(times[label])
        name = f'`{label}`' + (f' ({what})' if what else '') + ', to its exit'
        shown = failures.get(label) or f'{value:.3f} s'
        print(f'  {label:48} {shown}')
        if label.startswith('python -c'):
            continue
        if label in failures:
            help_less = label == 'eha_node --help' and 'within' in failures[label]
            text = failures[label] + (' (no --help: the node started)' if help_less else '')
            figures.append(figure('start-up', name, None, 's', text=text,
                                  target=f'<= {TARGET_S:g} s', met=False))
            continue
        figures.append(figure(
            'start-up', name, value, 's', baseline="`python -c 'import numpy'`",
            baseline_value=base, target=f'<= {TARGET_S:g} s', met=value <= TARGET_S))
    notes = []
    if probe is not None and 'error' in node:
        print(f'  eha_node: {node["error"]}')
        figures.append(figure('start-up', '`eha_node`: to its first work', None, 's',
                              text=node['error'], target=f'<= {TARGET_S:g} s', met=False))
    elif probe is not None:
        with_line = all(s is not None for s in node['ready'])
        key = 'ready' if with_line else 'first'
        value = _median(node[key])
        label = ('`eha_node`: to its "ready in" log line' if with_line else
                 '`eha_node`: to the first joint_states a probe receives (the node logs '
                 'no "ready in" line)')
        print(f'  {label}: {value:.3f} s')
        figures.append(figure('start-up', label, value, 's',
                              baseline="`python -c 'import numpy'`", baseline_value=base,
                              target=f'<= {TARGET_S:g} s', met=value <= TARGET_S))
        first = _median(node['first'])
        if with_line and first is not None:
            notes.append(('start-up', f'eha_node: its first joint_states reached a probe '
                          f'{first:.3f} s after its start (median).'))
        own = [_READY.search(line) for line in node['lines'] if line]
        if own and all(own):
            since_main = statistics.median(float(m.group(1)) for m in own)
            since_start = _median([float(m.group(2)) for m in own
                                   if m.group(2) and m.group(2) != 'nan'])
            notes.append(('start-up', 'eha_node logs itself ready '
                          f'{since_main:.3f} s after its main() began'
                          + ('' if since_start is None else
                             f' and {since_start:.3f} s after its process started')
                          + ' (medians).'))
    notes.append(('start-up', f'Each figure is a whole process on a warm cache, the median '
                  f'of {rounds} rounds, of the console scripts installed in the venv (`make '
                  f'bench` installs the checkout first); `python -c pass` took '
                  f'{interpreter:.3f} s.'))
    for name in missing:
        notes.append(('start-up', f'`{name}` is not installed: not measured.'))
    for name in missing:
        print(f'  {name}: not installed')
    if args.json:
        emit('startup', figures, notes)
    return 0


if __name__ == '__main__':
    sys.exit(main())
