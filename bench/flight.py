"""The aircraft loop's speed: offline, in lock-step over ROS, and the FDM's CPU in real time.

Usage: ``python bench/flight.py [--quick] [--domain-id N] [--json]``

1. Offline (``eha_ros.flight.loop.fly``, in this process): the bank doublet, the 737 on
   seven actuators at 1 kHz, for ``OFFLINE_S`` of model time; model seconds per wall
   second, the median of ``OFFLINE_RUNS`` flights. Target: at least ``OFFLINE_TARGET``
   times real time.
2. Lock-step over ROS (``eha_flight --scenario bank_doublet --duration LOCK_STEP_S``: three
   processes' worth of nodes, the FDM owning ``/clock``): the model seconds per wall
   second it prints for the flight itself (start-up aside). Target: at least real time.
   Its floor, measured in the same run: a bare rclpy ping-pong between two processes
   (``--echo``: an rclpy node whose executor answers each ``/clock``-sized ``ping`` with
   a seven-joint ``JointState`` ``pong``, what the actuator node's least work per
   lock-step step is; this process waits for each answer on a wait set, as the FDM
   does), for ``PING_PONG_S``: round trips per wall second / 1000, the fastest a loop
   of one exchange per 1 kHz step could run here with nothing else to do.
3. Real time: ``eha_node`` (config/aircraft.yaml at 1 kHz), ``eha_autopilot --real-time``
   and ``eha_fdm --real-time`` (the FDM at 120 Hz) for ``REAL_TIME_S``; the CPU time
   (user + system) each of ``eha_fdm`` and ``eha_node`` spent while the FDM flew, from
   ``/proc/PID/stat`` when the FDM says it starts flying and when it says it flew (its
   node closed; its summary and its interpreter's exit after that not counted). Target:
   the FDM's at most the node's.

``--quick`` flies shorter (rougher figures); ``--json`` also prints the figures as one
JSON object on the last line (``bench/figures.py``).
"""

import argparse
import itertools
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from figures import emit, figure  # bench/figures.py

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
OFFLINE_S, QUICK_OFFLINE_S = 12.0, 2.0
OFFLINE_RUNS = 3
LOCK_STEP_S, QUICK_LOCK_STEP_S = 2.0, 0.3
REAL_TIME_S, QUICK_REAL_TIME_S = 10.0, 3.0
PING_PONG_S, QUICK_PING_PONG_S = 5.0, 1.0
ECHO_NAMES = ['left_aileron', 'right_aileron', 'left_elevator', 'right_elevator', 'rudder',
              'left_spoiler', 'right_spoiler']
OFFLINE_TARGET = 50.0
_FLOWN = re.compile(r'flown in ([0-9.]+) s: ([0-9.]+) model s per wall s')
_TICK_S = os.sysconf('SC_CLK_TCK')


def _env(domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    return env


def offline(duration_s):
    """Return the offline loop's model seconds per wall second over ``duration_s``.

    The median of ``OFFLINE_RUNS`` flights, after one that warms the kernels and JSBSim's
    files: one flight lasts a fraction of a second, which another process's burst on the
    shared cores can take a third of.
    """
    from eha_ros.flight.loop import fly
    from eha_ros.flight.scenario import load_flight_scenario
    scenario = load_flight_scenario('bank_doublet')
    scenario.duration_s = duration_s
    fly(scenario)
    return statistics.median(duration_s / fly(scenario).wall_time_s
                             for _ in range(OFFLINE_RUNS))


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


def echo():
    """Answer each ``ping`` (a ``Clock``) with a ``pong`` (a ``JointState``) until SIGINT.

    A plain rclpy node spun by its executor: a callback per ping, a publish per pong.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from eha_ros.ros.autopilot_node import QOS
    rclpy.init()
    node = rclpy.create_node('eha_bench_echo')
    pong = node.create_publisher(JointState, 'pong', QOS)
    zeros = [0.0] * len(ECHO_NAMES)

    def answer(message):
        reply = JointState(name=ECHO_NAMES, position=zeros, velocity=zeros, effort=zeros)
        reply.header.stamp = message.clock
        pong.publish(reply)
    node.create_subscription(Clock, 'ping', answer, QOS)
    try:  # rclpy's own signal handler ends the spin
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def ping_pong(duration_s, domain_id):
    """Return the round trips per wall second of a ping-pong with an ``echo`` process."""
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from eha_ros.recording.cdr import decode_joint_state_fields, encode_time
    from eha_ros.ros.autopilot_node import QOS
    from eha_ros.ros.input_subscription import TakenSubscription
    from eha_ros.ros.private_node import PrivateNode
    from eha_ros.ros.rclpy_private import WaitSet
    child = subprocess.Popen([sys.executable, os.path.abspath(__file__), '--echo'],
                             env=_env(domain_id))
    ros = PrivateNode('eha_bench_ping')
    try:
        ping = ros.node.create_publisher(Clock, 'ping', QOS)
        pong = TakenSubscription(ros.node, JointState, 'pong', QOS)
        wait_set = WaitSet(1, 0, 0, 0, 0, 0, ros.context.handle)
        deadline = time.monotonic() + 60.0
        while ping.get_subscription_count() == 0 or pong.publisher_count() == 0:
            if time.monotonic() > deadline or child.poll() is not None:
                raise RuntimeError('ping-pong: the echo process did not match')
            time.sleep(0.01)

        def exchange(sequence):
            ping.publish(encode_time(sequence, 0))
            for waits in itertools.count():
                for data, _ in pong.take_all(10):
                    if decode_joint_state_fields(data)[0] == sequence * 1_000_000_000:
                        return
                if waits > 100:  # 10 s of 100 ms waits
                    raise RuntimeError('ping-pong: the echo process stopped answering')
                wait_set.clear_entities()
                wait_set.add_subscription(pong.handle)
                wait_set.wait(100_000_000)
        for sequence in range(1, 101):  # the first pings may precede the echo's match
            ping.publish(encode_time(sequence, 0))
            time.sleep(0.01)
        exchange(101)
        sequence, began = 101, time.monotonic()
        while time.monotonic() - began < duration_s:
            sequence += 1
            exchange(sequence)
        rate = (sequence - 101) / (time.monotonic() - began)
        pong.destroy()
        return rate
    finally:
        ros.close()
        child.send_signal(signal.SIGINT)
        try:
            child.wait(30)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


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
        line = fdm.stdout.readline()
        if not line.startswith('eha_fdm: flew'):
            fdm.wait(60)
            raise RuntimeError(f'eha_fdm exited {fdm.returncode}: {line}{fdm.stderr.read()}')
        fdm_end, node_end = _cpu_s(fdm.pid), _cpu_s(node.pid)
        wall_s = time.monotonic() - began
        fdm.stdout.read()
        if fdm.wait(60) != 0:
            raise RuntimeError(f'eha_fdm exited {fdm.returncode}: {fdm.stderr.read()}')
        return fdm_end - fdm_start, node_end - node_start, wall_s
    finally:
        for process in (autopilot, node):
            process.terminate()
            process.wait(30)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--domain-id', type=int, default=os.getpid() % 100 + 101)
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    options = parser.parse_args()
    if options.echo:
        echo()
        return
    quick = options.quick
    figures = []
    speed = offline(QUICK_OFFLINE_S if quick else OFFLINE_S)
    print(f'offline loop: {speed:.1f} model s per wall s (737, 7 EHAs, 1 kHz)')
    figures.append(figure('model', 'aircraft loop offline (737, 7 EHAs, 1 kHz): model s per '
                          f'wall s, median of {OFFLINE_RUNS} flights', speed, 'x',
                          target=f'>= {OFFLINE_TARGET:g}x', met=speed >= OFFLINE_TARGET))
    speed = lock_step(QUICK_LOCK_STEP_S if quick else LOCK_STEP_S, options.domain_id)
    print(f'lock-step ROS loop: {speed:.2f} model s per wall s')
    trips = ping_pong(QUICK_PING_PONG_S if quick else PING_PONG_S, options.domain_id)
    print(f'bare rclpy ping-pong: {trips:.0f} round trips per s ({trips / 1000:.2f}x a 1 kHz '
          'lock-step)')
    figures.append(figure('node timing', 'aircraft loop in lock-step over ROS (eha_flight): '
                          'model s per wall s', speed, 'x',
                          baseline='a bare rclpy two-process ping-pong, one round trip per '
                                   '1 kHz step: its floor', baseline_value=trips / 1000,
                          target='>= 1x', met=speed >= 1.0))
    fdm_s, node_s, wall_s = real_time(QUICK_REAL_TIME_S if quick else REAL_TIME_S,
                                      options.domain_id)
    print(f'real time, {wall_s:.1f} s of flight: eha_fdm {fdm_s:.2f} s CPU, eha_node '
          f'{node_s:.2f} s CPU')
    figures.append(figure('node timing', 'eha_fdm CPU in real time (120 Hz), per eha_node '
                          'CPU (1 kHz, 7 EHAs)', fdm_s / wall_s, 'cores', baseline='eha_node',
                          baseline_value=node_s / wall_s, target='<= 1x',
                          met=fdm_s <= node_s))
    notes = [('node timing', 'The lock-step floor: a bare rclpy node (executor, one '
              'callback and one publish per message) answering a Clock with a 7-joint '
              'JointState, the other process publishing raw CDR and waiting on a wait set; '
              'its round trips per second / 1000 are the model s per wall s a 1 kHz '
              'lock-step of one exchange per step and no work could reach.')]
    if options.json:
        emit('flight', figures, notes)


if __name__ == '__main__':
    main()
