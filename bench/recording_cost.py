"""What recording a run costs: CPU at 1 kHz, timing, bytes per minute, replay speed.

Not a test: it prints figures for the README. Usage::

    AMENT_PREFIX_PATH=$VENV PYTHONPATH=. python bench/recording_cost.py [--seconds 20]

1. The hook call itself: mean and worst time of one tick's ``on_step`` call (the seven
   output messages of a step) with the writer thread and with inline writes.
2. The node at 1 kHz, the same run three times (no recording; recording with the writer
   thread, the default; recording inline), each driven by a 100 Hz sine command for
   ``--seconds``: CPU of the node process (user + system, from /proc) as % of one core
   over the run, and from its last /diagnostics the late ticks (caught up) and the worst
   tick latency.
3. The run file of the default configuration: bytes per minute of run.
4. ``eha_replay`` of that file: replay speed as a multiple of real time (model steps
   only, and including reading the file).
"""

import argparse
import glob
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path[:0] = [REPO, os.path.join(REPO, 'test')]

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from eha_ros import __version__, make_model  # noqa: E402
from eha_ros.recording.output_messages import StepEncoder  # noqa: E402
from eha_ros.recording.replay import replay_run  # noqa: E402
from eha_ros.recording.run_file import read_run, RunInfo  # noqa: E402
from eha_ros.recording.run_recorder import RunRecorder  # noqa: E402
from ros_helpers import diagnostic_values, node_env, RosProbe  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

CONFIGURATIONS = ('none', 'threaded', 'inline')
_TICKS_NS = 10 ** 6


def hook_cost(threaded, ticks=5000):
    """Return (mean, worst) time [us] of one tick's on_step call, paced at 1 kHz."""
    with tempfile.TemporaryDirectory() as directory:
        recorder = RunRecorder(os.path.join(directory, 'run.mcap'), threaded=threaded)
        recorder.on_start(RunInfo(node='/eha', version=__version__, model='first_order',
                                  preset='reversible', rate_hz=1000.0, dt_s=1e-3,
                                  substeps=1, sim_time=False, start_time_ns=1,
                                  parameters={}))
        encode = StepEncoder(['eha'])
        state = make_model('first_order').step(0.1, 0.0)
        durations = []
        next_ns = time.monotonic_ns()
        for step in range(1, ticks + 1):
            time_ns = step * _TICKS_NS
            payloads = encode(state, time_ns)
            began = time.perf_counter_ns()
            recorder.on_step(step, time_ns, payloads)
            durations.append(time.perf_counter_ns() - began)
            next_ns += _TICKS_NS
            time.sleep(max(0, next_ns - time.monotonic_ns()) * 1e-9)
        recorder.close()
    return sum(durations) / len(durations) * 1e-3, max(durations) * 1e-3


_NODE_RUNNER = """
import signal, sys, rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from eha_ros.ros.node import EhaNode
from eha_ros.recording.run_recorder import run_file_path, RunRecorder
mode, directory = sys.argv[1], sys.argv[2]
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
node = EhaNode()
if mode != 'none':
    node.attach_recorder(RunRecorder(run_file_path(directory, '/eha'),
                                     threaded=mode == 'threaded'))
executor = SingleThreadedExecutor()
executor.add_node(node)
while not stop:
    executor.spin_once(timeout_sec=0.1)
node.close_recorder()
node.destroy_node()
rclpy.try_shutdown()
"""


def _cpu_s(pid):
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def node_run(mode, seconds, directory):
    """Run the node in ``mode`` for ``seconds``; return CPU %, timing figures, file."""
    process = subprocess.Popen([sys.executable, '-c', _NODE_RUNNER, mode, directory],
                               cwd=REPO, env=node_env(), stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        with RosProbe('bench') as probe:
            diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
            command = probe.publisher(Float64, 'command', timeout_s=30.0)
            probe.wait_for(lambda: diagnostics, 30.0, 'the first /diagnostics')
            cpu0, wall0 = _cpu_s(process.pid), time.monotonic()
            next_ns = time.monotonic_ns()
            while time.monotonic() - wall0 < seconds:
                t = time.monotonic() - wall0
                command.publish(Float64(data=0.2 * math.sin(2 * math.pi * 0.5 * t)))
                next_ns += 10 * _TICKS_NS
                probe.spin(max(0.0, (next_ns - time.monotonic_ns()) * 1e-9))
            cpu = (_cpu_s(process.pid) - cpu0) / (time.monotonic() - wall0) * 100.0
            count = len(diagnostics)
            probe.wait_for(lambda: len(diagnostics) > count, 5.0, 'a last /diagnostics')
            _, _, timing = diagnostic_values(diagnostics[-1], ': timing')
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(30)
    files = glob.glob(os.path.join(directory, '*.mcap'))
    return cpu, timing, files[0] if files else None


def main():
    """Measure and print the four figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='each node run [s]')
    args = parser.parse_args()
    print('1. recorder hook, one tick (on_step, 7 output messages):')
    for threaded in (True, False):
        mean_us, worst_us = hook_cost(threaded)
        print(f'   {"writer thread" if threaded else "inline":>13}: mean {mean_us:6.1f} us, '
              f'worst {worst_us:8.1f} us')
    print(f'2. eha_node at 1 kHz, {args.seconds:g} s each, 100 Hz sine command:')
    results = {}
    with tempfile.TemporaryDirectory() as root:
        for mode in CONFIGURATIONS:
            directory = os.path.join(root, mode)
            os.makedirs(directory)
            cpu, timing, path = node_run(mode, args.seconds, directory)
            results[mode] = (cpu, path, os.path.getsize(path) if path else 0)
            steps = int(timing['steps'])
            print(f'   recording {mode:>8}: CPU {cpu:5.1f} % of a core, '
                  f'late ticks {int(timing["late_ticks"])} of {steps} steps '
                  f'({int(timing["catch_up_steps"])} catch-up steps), worst tick latency '
                  f'{timing["worst_tick_latency_ms"]} ms')
        base = results['none'][0]
        for mode in ('threaded', 'inline'):
            print(f'   cost of recording ({mode}): {results[mode][0] - base:+.1f} % of a core')
        _, path, size = results['threaded']
        run = read_run(path)
        minutes = run.steps * run.info.dt_s / 60.0
        print(f'3. run file: {size / 1e6:.2f} MB for {run.steps} steps: '
              f'{size / minutes / 1e6:.2f} MB per minute of run')
        began = time.perf_counter()
        run = read_run(path)
        replay = replay_run(run)
        total = time.perf_counter() - began
        model_s = run.steps * replay.dt
        print(f'4. eha_replay: {model_s / replay.wall_time_s:.0f} x real time stepping, '
              f'{model_s / total:.0f} x including reading the file ({total:.2f} s)')


if __name__ == '__main__':
    main()
