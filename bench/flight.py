"""The aircraft loop's speed: offline, in lock-step over ROS, and the FDM's CPU in real time.

Usage: ``python bench/flight.py [--quick] [--domain-id N] [--json]``

1. Offline (``eha_ros.flight.loop.fly``, in this process): the bank doublet, the 737 on
   seven actuators at 1 kHz, for ``OFFLINE_S`` of model time; model seconds per wall
   second. Target: at least ``OFFLINE_TARGET`` times real time.
2. Lock-step over ROS (``eha_flight --scenario bank_doublet --duration LOCK_STEP_S``: three
   processes' worth of nodes, the FDM owning ``/clock``): the model seconds per wall
   second it prints for the flight itself (start-up aside). Target: at least real time.
3. Real time: ``eha_node`` (config/aircraft.yaml at 1 kHz), ``eha_autopilot --real-time``
   and ``eha_fdm --real-time`` (the FDM at 120 Hz) for ``REAL_TIME_S``; the CPU time
   (user + system) each of ``eha_fdm`` and ``eha_node`` spent while the FDM flew, from
   ``/proc/PID/stat`` when the FDM says it starts and from ``os.wait4`` (the FDM) or
   ``/proc`` (the node) when it ends. Target: the FDM's at most the node's.

``--quick`` flies shorter (rougher figures); ``--json`` also prints the figures as one
JSON object on the last line (``bench/figures.py``).
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

from figures import emit, figure  # bench/figures.py

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
OFFLINE_S, QUICK_OFFLINE_S = 12.0, 2.0
LOCK_STEP_S, QUICK_LOCK_STEP_S = 2.0, 0.3
REAL_TIME_S, QUICK_REAL_TIME_S = 10.0, 3.0
OFFLINE_TARGET = 50.0
_FLOWN = re.compile(r'flown in ([0-9.]+) s: ([0-9.]+) model s per wall s')
_TICK_S = os.sysconf('SC_CLK_TCK')


def _env(domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    return env


def offline(duration_s):
    """Return the offline loop's model seconds per wall second over ``duration_s``."""
    from eha_ros.flight.loop import fly
    from eha_ros.flight.scenario import load_flight_scenario
    scenario = load_flight_scenario('bank_doublet')
    scenario.duration_s = duration_s
    fly(scenario)  # the kernels and JSBSim's files warm
    run = fly(scenario)
    return duration_s / run.wall_time_s


def lock_step(duration_s, domain_id):
    """Return the lock-step ROS loop's model seconds per wall second (eha_flight's)."""
    with tempfile.TemporaryDirectory(prefix='eha_bench_flight_') as out:
        done = subprocess.run(
            [sys.executable, '-m', 'eha_ros.cli.flight', '--scenario', 'bank_doublet',
             '--duration', repr(duration_s), '--out', out, '--domain-id', str(domain_id)],
            env=_env(domain_id), capture_output=True, text=True, timeout=3600)
    match = _FLOWN.search(done.stdout)
    if done.returncode != 0 or match is None:
        raise RuntimeError(f'eha_flight exited {done.returncode}: '
                           + (done.stderr.strip().splitlines() or [''])[-1])
    return float(match.group(2))


def _cpu_s(pid):
    with open(f'/proc/{pid}/stat', encoding='ascii') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK_S


def real_time(duration_s, domain_id):
    """Return (FDM CPU s, node CPU s, flight wall s) of a real-time flight."""
    env = _env(domain_id)
    node = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.node', '--ros-args',
                             '--params-file', os.path.join(ROOT, 'config', 'aircraft.yaml'),
                             '-p', 'record:=false'], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    autopilot = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.autopilot',
                                  '--real-time'], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    try:
        fdm = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.fdm', '--real-time',
                                '--duration', repr(duration_s)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = fdm.stdout.readline()
        if not line.startswith('eha_fdm: flying'):
            raise RuntimeError('eha_fdm did not start flying: ' + line + fdm.stderr.read())
        began = time.monotonic()
        fdm_start, node_start = _cpu_s(fdm.pid), _cpu_s(node.pid)
        _, status, usage = os.wait4(fdm.pid, 0)
        node_end = _cpu_s(node.pid)
        wall_s = time.monotonic() - began
        fdm.returncode = os.waitstatus_to_exitcode(status)
        if fdm.returncode != 0:
            raise RuntimeError(f'eha_fdm exited {fdm.returncode}: {fdm.stderr.read()}')
        return usage.ru_utime + usage.ru_stime - fdm_start, node_end - node_start, wall_s
    finally:
        for process in (autopilot, node):
            process.terminate()
            process.wait(30)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--domain-id', type=int, default=os.getpid() % 100 + 101)
    parser.add_argument('--json', action='store_true')
    options = parser.parse_args()
    quick = options.quick
    figures = []
    speed = offline(QUICK_OFFLINE_S if quick else OFFLINE_S)
    print(f'offline loop: {speed:.1f} model s per wall s (737, 7 EHAs, 1 kHz)')
    figures.append(figure('model', 'aircraft loop offline (737, 7 EHAs, 1 kHz): model s per '
                          'wall s', speed, 'x', target=f'>= {OFFLINE_TARGET:g}x',
                          met=speed >= OFFLINE_TARGET))
    speed = lock_step(QUICK_LOCK_STEP_S if quick else LOCK_STEP_S, options.domain_id)
    print(f'lock-step ROS loop: {speed:.2f} model s per wall s')
    figures.append(figure('node timing', 'aircraft loop in lock-step over ROS (eha_flight): '
                          'model s per wall s', speed, 'x', target='>= 1x', met=speed >= 1.0))
    fdm_s, node_s, wall_s = real_time(QUICK_REAL_TIME_S if quick else REAL_TIME_S,
                                      options.domain_id)
    print(f'real time, {wall_s:.1f} s of flight: eha_fdm {fdm_s:.2f} s CPU, eha_node '
          f'{node_s:.2f} s CPU')
    figures.append(figure('node timing', 'eha_fdm CPU in real time (120 Hz), per eha_node '
                          'CPU (1 kHz, 7 EHAs)', fdm_s / wall_s, 'cores', baseline='eha_node',
                          baseline_value=node_s / wall_s, target='<= 1x',
                          met=fdm_s <= node_s))
    if options.json:
        emit('flight', figures)


if __name__ == '__main__':
    main()
