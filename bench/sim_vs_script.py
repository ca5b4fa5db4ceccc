"""``eha_sim`` as a whole process against a plain Python script of the same model.

Usage: ``python bench/sim_vs_script.py [--pairs 7 | --quick] [--duration 20] [--json]``

A: ``eha_sim --duration 20`` (the first-order model, default parameters, the paper's
20 deg step, dt = 1 ms), the console script installed beside this interpreter, run as a
user runs it (without ``PYTHONPATH``). B: ``bench/first_order_script.py``, a plain loop
over the model's equations written apart from the package (standard library only), on
the same parameters (the reversible preset's, written to a JSON file for it) and the
same run, printing the same summary. Each is timed as a whole process, from its start
to its exit (wall time, and its user + system CPU time), in pairs A B A B ..., after a
pair that warms the caches and is not counted; each figure is the median over the
pairs of A's time over B's, beside the medians of A and of B. Their final angles are
compared, to show that B runs the same model.

Target: ``eha_sim`` costs at most the plain script (wall-time ratio <= 1.0).
``--quick`` runs ``QUICK_PAIRS`` pairs; ``--json`` also prints the figures as one JSON
object on the last line (``bench/figures.py``).
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

from figures import emit, figure  # bench/figures.py

HERE = os.path.dirname(os.path.abspath(__file__))
PLAIN_SCRIPT = os.path.join(HERE, 'first_order_script.py')
PAIRS = 7
QUICK_PAIRS = 5
TARGET_RATIO = 1.0
ANGLE_AGREEMENT_DEG = 0.01  # B is written apart: the same model within this, not bit for bit
_FINAL_ANGLE = re.compile(r'final angle: (-?[0-9.]+) deg')


def user_env():
    """Return this environment without ``PYTHONPATH``: the installed package is run."""
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    return env


def timed_process(argv, env):
    """Run ``argv``; return (wall time [s], user + system CPU time [s], its stdout)."""
    with tempfile.TemporaryFile() as output, tempfile.TemporaryFile() as errors:
        began = time.perf_counter()
        process = subprocess.Popen(argv, stdout=output, stderr=errors, env=env)
        _, status, usage = os.wait4(process.pid, 0)  # its own CPU time, as it ends
        wall_s = time.perf_counter() - began
        process.returncode = os.waitstatus_to_exitcode(status)
        output.seek(0)
        errors.seek(0)
        text, error = (stream.read().decode(errors='replace') for stream in (output, errors))
    if process.returncode != 0:
        raise RuntimeError(f'{" ".join(argv)} exited {process.returncode}: {error.strip()}')
    return wall_s, usage.ru_utime + usage.ru_stime, text


def final_angle_deg(text):
    """Return the final angle [deg] a summary prints."""
    match = _FINAL_ANGLE.search(text)
    return float(match.group(1)) if match else float('nan')


def main():
    """Run the pairs; print the figures (and their JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--pairs', type=int, default=PAIRS, help=f'default {PAIRS}')
    parser.add_argument('--duration', type=float, default=20.0,
                        help='simulated time [s], default 20')
    parser.add_argument('--quick', action='store_true', help=f'{QUICK_PAIRS} pairs')
    parser.add_argument('--json', action='store_true',
                        help='also print the figures as JSON on the last line')
    args = parser.parse_args()
    pairs = QUICK_PAIRS if args.quick else args.pairs
    from eha_ros.model.parameters import preset  # the parameters B runs with

    env = user_env()
    eha_sim = os.path.join(os.path.dirname(sys.executable), 'eha_sim')
    with tempfile.TemporaryDirectory(prefix='eha_sim_vs_script_') as directory:
        params = os.path.join(directory, 'params.json')
        with open(params, 'w') as stream:
            json.dump(preset('reversible').as_dict(), stream)
        a_argv = [eha_sim, '--duration', f'{args.duration:g}']
        b_argv = [sys.executable, PLAIN_SCRIPT, params, f'{args.duration:g}', '0.001']
        timed_process(a_argv, env)  # the warm-up pair
        timed_process(b_argv, env)
        a_runs, b_runs = [], []
        for pair in range(pairs):
            a_runs.append(timed_process(a_argv, env))
            b_runs.append(timed_process(b_argv, env))
            print(f'pair {pair + 1}: eha_sim {a_runs[-1][0]:.3f} s wall, {a_runs[-1][1]:.3f} s '
                  f'CPU; plain script {b_runs[-1][0]:.3f} s wall, {b_runs[-1][1]:.3f} s CPU',
                  flush=True)
    wall_ratio = statistics.median(a[0] / b[0] for a, b in zip(a_runs, b_runs))
    cpu_ratio = statistics.median(a[1] / b[1] for a, b in zip(a_runs, b_runs))
    a_wall, b_wall = (statistics.median(run[0] for run in runs) for runs in (a_runs, b_runs))
    a_cpu, b_cpu = (statistics.median(run[1] for run in runs) for runs in (a_runs, b_runs))
    angles = final_angle_deg(a_runs[0][2]), final_angle_deg(b_runs[0][2])
    print(f'median over {pairs} pairs of eha_sim / plain script: wall {wall_ratio:.2f}x '
          f'({a_wall:.3f} s / {b_wall:.3f} s), CPU {cpu_ratio:.2f}x ({a_cpu:.3f} s / '
          f'{b_cpu:.3f} s)')
    print(f'final angle: eha_sim {angles[0]:.4f} deg, plain script {angles[1]:.4f} deg')
    met = wall_ratio <= TARGET_RATIO
    same = abs(angles[0] - angles[1]) <= ANGLE_AGREEMENT_DEG
    print(f'{"ok  " if met else "MISS"} eha_sim / plain script wall time {wall_ratio:.2f}x '
          f'(target <= {TARGET_RATIO:.1f}x)')
    if args.json:
        run = f'`eha_sim --duration {args.duration:g}`, as a process'
        baseline = 'the plain Python script of the same model, as a process'
        emit('sim_vs_script', [
            figure('model', f'{run}: wall time (median of {pairs} pair ratios)', a_wall, 's',
                   baseline=baseline, baseline_value=b_wall, ratio=wall_ratio,
                   target=f'<= {TARGET_RATIO:.1f}x', met=met),
            figure('model', f'{run}: CPU time, user + system (median of {pairs} pair '
                   'ratios)', a_cpu, 's', baseline=baseline, baseline_value=b_cpu,
                   ratio=cpu_ratio),
        ], notes=[('model', f'`eha_sim --duration {args.duration:g}` and the plain script '
                   f'(bench/first_order_script.py) end at {angles[0]:.4f} and '
                   f'{angles[1]:.4f} deg' + (': the same run.' if same else
                                             ': they DIFFER, the baseline is not the same '
                                             'model.'))])
    return 0


if __name__ == '__main__':
    sys.exit(main())
