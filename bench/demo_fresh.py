"""``make demo`` on a fresh clone: its wall time with the install, then warm.

Usage: ``python bench/demo_fresh.py [--quick] [--json]``

The checkout's ``HEAD`` is cloned (``git clone``, so only what is committed) into a
temporary directory, and ``make demo`` runs there: a new venv, the runtime's packages,
the package, its kernels compiled into numba's cache, then the demo itself. It is timed
from its start to its exit, with an environment cleaned of this one's venv (``PATH``,
``VIRTUAL_ENV``, ``PYTHONPATH``, ``AMENT_PREFIX_PATH``) and of an enclosing make's
variables, so it builds as on a fresh machine. pip runs as configured here: its cache
and its configured indexes are used if it has them (the page says which). Then the same
clone's second ``make demo`` is timed (warm: the venv is there; the package is
installed again, as ``make demo`` always does); it is the fresh run's baseline. The
demo's own verdict line (``verdict:``, else eha_replay's ``result:``) is reported.

Target: the fresh ``make demo`` <= ``TARGET_S`` (60 s), install included. ``--quick``
skips the warm run; ``--json`` also prints the figures as one JSON object on the last
line (``bench/figures.py``).
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

from figures import emit, figure  # bench/figures.py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TARGET_S = 60.0
RUN_TIMEOUT_S = 1800.0
_VERDICT = re.compile(r'^\s*(verdict|result):\s*(.*)$')
# The recipe lines make echoes that begin each phase of `make demo` (the Makefile's).
PHASES = ((re.compile(r'-m venv '), 'the venv and the runtime packages'),
          (re.compile(r'pip install .*--no-deps'), 'the package'),
          (re.compile(r'-m eha_ros\.(cli|model)\.warm'), "the kernels into numba's cache"),
          (re.compile(r'bin/eha_demo '), 'the demo itself'))
# What an enclosing make (make bench) exports to its commands.
_MAKE_VARIABLES = ('MAKEFLAGS', 'MAKELEVEL', 'MFLAGS', 'MAKEOVERRIDES')


def fresh_env():
    """Return this environment without this venv or an enclosing make's variables."""
    env = dict(os.environ)
    venv_bins = {os.path.dirname(sys.executable), os.path.join(sys.prefix, 'bin')}
    if env.get('VIRTUAL_ENV'):
        venv_bins.add(os.path.join(env['VIRTUAL_ENV'], 'bin'))
    env['PATH'] = os.pathsep.join(
        part for part in env.get('PATH', '').split(os.pathsep)
        if part and os.path.realpath(part) not in {os.path.realpath(b) for b in venv_bins})
    for name in ('VIRTUAL_ENV', 'PYTHONPATH', 'AMENT_PREFIX_PATH', 'PYTHONHOME',
                 'PYTHONDONTWRITEBYTECODE', *_MAKE_VARIABLES):
        env.pop(name, None)
    return env


def pip_cache(env):
    """Say whether pip may use a cache and configured indexes, in words."""
    if env.get('PIP_NO_CACHE_DIR', '').lower() in ('1', 'true', 'yes', 'on', 'off', '0'):
        cache = 'pip runs without its cache (PIP_NO_CACHE_DIR)'
    else:
        python = shutil.which('python3', path=env['PATH']) or 'python3'
        done = subprocess.run([python, '-m', 'pip', 'cache', 'dir'], env=env,
                              capture_output=True, text=True, check=False)
        directory = done.stdout.strip()
        if done.returncode == 0 and directory and os.path.isdir(directory):
            cache = f"pip's cache ({directory}) may be used, as it is"
        else:
            cache = 'pip has no cache here'
    config = subprocess.run([shutil.which('python3', path=env['PATH']) or 'python3', '-m',
                             'pip', 'config', 'list'], env=env, capture_output=True,
                            text=True, check=False).stdout
    if re.search(r'(index-url|find-links)', config):
        cache += "; pip's configured indexes and find-links as well"
    return cache


def run_make_demo(clone, env):
    """Run ``make demo`` in ``clone``; return (wall time [s], exit status, output, phases).

    ``phases`` is ``[(label, seconds)]``: from each recipe line of ``PHASES`` that make
    echoes to the next one (or the end).
    """
    began = time.perf_counter()
    process = subprocess.Popen(['make', 'demo'], cwd=clone, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    timer = threading.Timer(RUN_TIMEOUT_S, process.kill)
    timer.start()
    lines, starts = [], []
    for line in process.stdout:
        lines.append(line)
        label = next((label for pattern, label in PHASES if pattern.search(line)), None)
        if label and (not starts or starts[-1][0] != label):
            starts.append((label, time.perf_counter() - began))
    status = process.wait()
    timer.cancel()
    wall_s = time.perf_counter() - began
    if status < 0:
        status = f'killed after {RUN_TIMEOUT_S:g} s'
    ends = [at for _, at in starts[1:]] + [wall_s]
    phases = [(label, end - at) for (label, at), end in zip(starts, ends)]
    return wall_s, status, ''.join(lines), phases


def verdict(output):
    """Return the demo's last ``verdict:`` line, else eha_replay's last ``result:`` line."""
    found = {}
    for line in output.splitlines():
        match = _VERDICT.match(line)
        if match:
            found[match.group(1)] = line.strip()
    return found.get('verdict') or found.get('result')


def main():
    """Clone, run ``make demo`` twice; print the figures (and their JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='only the fresh run')
    parser.add_argument('--json', action='store_true',
                        help='also print the figures as JSON on the last line')
    args = parser.parse_args()
    env = fresh_env()
    cache = pip_cache(env)
    head = subprocess.run(['git', '-C', ROOT, 'rev-parse', '--short', 'HEAD'],
                          capture_output=True, text=True, check=True).stdout.strip()
    runs = {}
    with tempfile.TemporaryDirectory(prefix='eha_demo_fresh_') as directory:
        clone = os.path.join(directory, 'eha_ros')
        subprocess.run(['git', 'clone', '--quiet', ROOT, clone], check=True)
        for name in ('fresh',) if args.quick else ('fresh', 'warm'):
            print(f'make demo ({name}) in a clone of {head}...', flush=True)
            runs[name] = run_make_demo(clone, env)
            wall_s, status, output, phases = runs[name]
            print(f'  {wall_s:.1f} s, exit {status}; ' + ', '.join(
                f'{label} {seconds:.1f} s' for label, seconds in phases), flush=True)
            print(f'  its verdict line: {verdict(output)}', flush=True)
            if status != 0:
                print('  its last lines:\n' + '\n'.join(output.splitlines()[-15:]),
                      flush=True)
    fresh_s, fresh_status, _, _ = runs['fresh']
    warm = runs.get('warm')
    met = fresh_status == 0 and fresh_s <= TARGET_S
    print(f'{"ok  " if met else "MISS"} make demo on a fresh clone: {fresh_s:.1f} s, exit '
          f'{fresh_status} (target <= {TARGET_S:g} s); {cache}')
    if args.json:
        def text(run):
            wall_s, status, _, _ = run
            return None if status == 0 else f'{wall_s:.0f} s, failed: exit {status}'
        figures = [figure(
            'demo', f'`make demo` on a fresh clone of {head}, install included', fresh_s, 's',
            text=text(runs['fresh']),
            baseline=None if warm is None else "the same clone's second `make demo`",
            baseline_value=None if warm is None else warm[0],
            target=f'<= {TARGET_S:g} s', met=met)]
        if warm is not None:
            figures.append(figure('demo', "the same clone's second `make demo` (warm)",
                                  warm[0], 's', text=text(warm)))
        notes = [('demo', f'{cache[0].upper()}{cache[1:]}.')]
        for name, (_, _, output, phases) in runs.items():
            line = verdict(output)
            notes.append(('demo', f'The {name} run: ' + ', '.join(
                f'{label} {seconds:.0f} s' for label, seconds in phases)
                + '; its verdict line: ' + (f'"{line}"' if line else 'none printed') + '.'))
        emit('demo_fresh', figures, notes)
    return 0


if __name__ == '__main__':
    sys.exit(main())
