"""``eha_replay``: re-run a recorded run exactly, as a what-if, or play it into ROS.

Usage::

    eha_replay FILE [--csv OUT.csv] [--plot OUT.png]
    eha_replay FILE --model second_order [--set NAME=VALUE ...] [--csv ...] [--plot ...]
    eha_replay FILE --publish [--rate FACTOR] [--clock]

Default (verify): the recorded inputs go through the recorded model (name, preset
parameters, dt, sub-steps) step by step: every parameter change and every input from the
step the step table says it took effect, rejected (non-finite, undecodable) inputs
ignored as the node ignores them. Every recorded output is compared with the replayed
step it belongs to; the report gives the steps and, per quantity, the largest deviation
and the number of outputs that differ. Exit 0 when every output is bit-identical (node
and replay run the same library code), 1 on any mismatch.

What-if (``--model`` and/or ``--set``): the same inputs through another model or
parameters (``--set`` on top of the recorded parameters, winning over recorded changes of
the same name); the report gives the residuals against the recording. Exit 0.

``--publish``: play the recorded ``command`` and ``load_torque`` messages (raw bytes, on
their recorded topics) into the live ROS graph with their recorded relative timing,
divided by ``--rate`` (2 = twice as fast), to drive a running ``eha_node``. With
``--clock`` it also drives ``/clock`` for a node run with ``use_sim_time``, in lock-step
with the node's ``joint_states`` (it needs every step published: ``publish_divider`` 1),
so the new node takes every input at its recorded step and reproduces the run exactly.

``--csv``/``--plot`` export the replayed run (in verify mode: identical to the
recording) as ``eha_sim`` does (``SimulationResult``, ``figures.plot_run``).

A file that is missing, not a run file or corrupt: one line ``eha_replay: error: ...``,
exit 2. A file cut short or left by a killed recorder is replayed as far as it goes, and
the report says so.
"""

import argparse
import math
import os
import sys
import time

import numpy as np

from . import make_model, MODEL_NAMES
from .dds_heartbeat import PROFILES_VARIABLE, write_heartbeat_profile
from .parameters import EhaParameters, PARAMETER_INFO, ParameterError
from .run_file import QUANTITIES, read_run, RunFileError
from .sim_cli import number_argument, parameter_argument
from .simulation import SimulationResult

__all__ = ['Replay', 'compare', 'main', 'replay_run']

PROG = 'eha_replay'
_UNITS = {'angle': 'rad', 'velocity': 'rad/s', 'motor_torque': 'N*m',
          'friction_torque': 'N*m', 'stuck': '0/1', 'aiding': '0/1', 'current': 'A',
          'spool_position': 'm', 'pressure': 'Pa'}
_BOOL_QUANTITIES = ('stuck', 'aiding')


class UsageError(Exception):
    """A bad command line or input file; the message says what is wrong."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _events(stream):
    """Return ``[(steps_done, value)]`` of the accepted messages of an input stream."""
    return [(step, value) for step, value in zip(stream.steps_done, stream.values())
            if value is not None]


class Replay:
    """A replayed run: per step (1..steps) the inputs used and the state after it."""

    def __init__(self, run, model_name, params, dt, substeps, wall_time_s, command,
                 load, states, rejected):
        """Keep the arrays; ``states`` is ``{quantity: array}``."""
        self.run = run
        self.model_name = model_name
        self.params = params
        self.dt = dt
        self.substeps = substeps
        self.wall_time_s = wall_time_s
        self.command = command
        self.load = load
        self.states = states
        self.rejected = rejected

    def result(self):
        """Return the replay as an ``eha_ros.simulation.SimulationResult``."""
        steps = len(self.command)
        return SimulationResult(
            model=self.model_name, dt=self.dt, substeps=self.substeps,
            wall_time_s=self.wall_time_s, t=(np.arange(steps) + 1.0) * self.dt,
            command=self.command, load_torque=self.load, **self.states)


def replay_run(run, model_name=None, overrides=None):
    """
    Re-run ``run`` (a ``run_file.Run``) step by step; return a :class:`Replay`.

    :param model_name: another model (what-if); default the recorded one.
    :param overrides: ``{parameter: value}`` on top of the recorded parameters.
    :raises ParameterError: if the overrides make an invalid parameter set.
    """
    overrides = dict(overrides or {})
    start = run.parameters
    params = EhaParameters(**{name: start[name] for name in PARAMETER_INFO})
    if overrides:
        params = params.replace(**overrides)
    model_name = model_name or run.info['model']
    model = make_model(model_name, params, run.info['dt_s'])
    steps = run.steps
    commands = _events(run.inputs['command'])
    loads = _events(run.inputs['load_torque'])
    changes = [(step, {name: value for name, value in changed.items()
                       if name in PARAMETER_INFO})
               for step, _, changed in run.parameter_changes]
    rejected = {name: len(run.inputs[name].data) - len(events)
                for name, events in (('command', commands), ('load_torque', loads))}
    command_used = np.empty(steps)
    load_used = np.empty(steps)
    states = {q: np.zeros(steps, dtype=bool if q in _BOOL_QUANTITIES else float)
              for q in QUANTITIES}
    columns = [states[q] for q in QUANTITIES]
    command = load = 0.0
    ci = li = pi = 0
    step_model = model.step
    began = time.perf_counter()
    for k in range(steps):  # model step k + 1, after k steps done
        while ci < len(commands) and commands[ci][0] <= k:
            command = commands[ci][1]
            ci += 1
        while li < len(loads) and loads[li][0] <= k:
            load = loads[li][1]
            li += 1
        while pi < len(changes) and changes[pi][0] <= k:
            if changes[pi][1]:
                model.params = model.params.replace(**{**changes[pi][1], **overrides})
            pi += 1
        command_used[k] = command
        load_used[k] = load
        try:
            s = step_model(command, load)
        except FloatingPointError:
            for column in columns:
                column[k] = np.nan
            continue
        for column, name in zip(columns, QUANTITIES):
            column[k] = getattr(s, name)
    wall_time_s = time.perf_counter() - began
    return Replay(run, model_name, model.params, model.dt, getattr(model, 'substeps', 1),
                  wall_time_s, command_used, load_used, states, rejected)


def compare(replay):
    """Return ``{quantity: (max |replayed - recorded|, outputs that differ)}``."""
    run = replay.run
    index = run.output_steps - 1
    report = {}
    for quantity in QUANTITIES:
        recorded = run.outputs[quantity]
        replayed = replay.states[quantity][index]
        if quantity in _BOOL_QUANTITIES:
            differ = recorded != replayed
            deviation = float(np.count_nonzero(differ) > 0)
        else:
            same = (recorded == replayed) | (np.isnan(recorded) & np.isnan(replayed))
            differ = ~same
            deviation = float(np.max(np.abs(recorded - replayed), initial=0.0))
        report[quantity] = (deviation, int(np.count_nonzero(differ)))
    return report


def _describe(run):
    info = run.info
    lines = [f'{run.path}: {info.get("source")} run of {info["node"]}, {info["model"]} '
             f'model, preset {info["preset"]}, dt {info["dt_s"]:g} s, '
             f'{info["substeps"]} sub-step(s), '
             f'{"sim time" if info["sim_time"] else "real time"}, '
             f'eha_ros {info.get("version")}']
    if not run.complete:
        lines.append(f'note: the file is cut short (no index): replaying the {run.steps} '
                     'steps it holds completely')
    elif not run.closed:
        lines.append('note: the recorder did not close the file (killed?): replaying the '
                     f'{run.steps} steps up to its last mark')
    return lines


def _report(replay, what_if):
    run = replay.run
    rows = compare(replay)
    commands = len(run.inputs['command'].data)
    loads = len(run.inputs['load_torque'].data)
    duration = run.steps * replay.dt
    speed = duration / replay.wall_time_s if replay.wall_time_s > 0 else math.inf
    lines = _describe(run)
    if what_if is not None:
        lines.append(f'what-if: {replay.model_name} model'
                     + (f' ({replay.substeps} sub-steps)' if replay.substeps > 1 else '')
                     + ', parameters: ' + (', '.join(f'{k}={v!r}' for k, v in what_if.items())
                                           or 'as recorded'))
    lines.append(f'steps: {run.steps} ({duration:.3f} s of model time), outputs compared: '
                 f'{len(run.output_steps)}, inputs: {commands} command(s) '
                 f'({replay.rejected["command"]} rejected), {loads} load(s) '
                 f'({replay.rejected["load_torque"]} rejected), '
                 f'{len(run.parameter_changes)} parameter change(s)')
    lines.append(f'replay: {replay.wall_time_s:.3f} s wall, {speed:.1f} x real time')
    header = 'max |residual|' if what_if is not None else 'max |replay - recorded|'
    lines.append(f'{"quantity":<24} {header:>24}  outputs that differ')
    for quantity, (deviation, count) in rows.items():
        name = f'{quantity} [{_UNITS[quantity]}]'
        lines.append(f'{name:<24} {deviation:>24.6g}  {count}')
    mismatches = sum(count for _, count in rows.values())
    if what_if is not None:
        lines.append(f'what-if done: {mismatches} output values differ from the recording')
    elif mismatches:
        lines.append(f'MISMATCH: {mismatches} output values differ from the recording')
    else:
        lines.append('result: every output bit-identical to the recording')
    return lines, mismatches


def build_parser():
    """Return the argument parser of ``eha_replay``."""
    parser = _Parser(prog=PROG, allow_abbrev=False, description=(
        'Replay an eha_ros run file: verify it bit-exactly, run a what-if, or publish '
        'its inputs into ROS.'))
    parser.add_argument('file', metavar='FILE', help='the run file (.mcap)')
    parser.add_argument('--model', choices=MODEL_NAMES, help='what-if: another model')
    parser.add_argument('--set', type=parameter_argument, action='append', default=[],
                        metavar='NAME=VALUE', help='what-if: override one parameter')
    parser.add_argument('--csv', metavar='FILE', help='write the replayed run as CSV')
    parser.add_argument('--plot', metavar='FILE.png', help='plot the replayed run')
    parser.add_argument('--publish', action='store_true',
                        help='publish the recorded inputs into ROS with their timing')
    parser.add_argument('--rate', type=number_argument, default=1.0, metavar='FACTOR',
                        help='--publish: speed factor (default 1: recorded timing)')
    parser.add_argument('--clock', action='store_true',
                        help='--publish: also drive /clock in lock-step (use_sim_time node)')
    return parser


def _check(args):
    if args.publish and (args.model or args.set or args.csv or args.plot):
        raise UsageError('--publish plays the recording; drop --model/--set/--csv/--plot')
    if not args.publish and (args.clock or args.rate != 1.0):
        raise UsageError('--rate and --clock go with --publish')
    if not args.rate > 0.0:
        raise UsageError(f'--rate: must be > 0 (got {args.rate!r})')
    if args.plot and not args.plot.lower().endswith('.png'):
        raise UsageError(f'--plot {args.plot}: the file name must end in .png')


def _verify(args, run):
    try:
        replay = replay_run(run, args.model, dict(args.set))
    except ParameterError as error:
        raise UsageError(str(error)) from None
    lines, mismatches = _report(replay, dict(args.set) if (args.model or args.set) else None)
    print('\n'.join(lines))
    if args.csv:
        replay.result().write_csv(args.csv)
        print(f'wrote {args.csv}')
    if args.plot:
        from .figures import plot_run
        plot_run(replay.result(), args.plot,
                 title=f'eha_replay: {replay.model_name}, {run.info["preset"]}')
        print(f'wrote {args.plot}')
    return 1 if mismatches and not (args.model or args.set) else 0


def _input_events(run):
    """Return ``[(steps_done, receive_time_ns, role, data)]`` of the inputs, in order."""
    events = [(step, time_ns, role, data) for role, stream in run.inputs.items()
              for step, time_ns, data in zip(
                  stream.steps_done, stream.receive_time_ns, stream.data)]
    return sorted(events, key=lambda event: (event[0], event[1]))


# The lock-step player waits for each input to be acknowledged: with Fast DDS's 3 s
# heartbeat that took 1.4 s per input on average; 2 ms makes it about 50 times faster.
_HEARTBEAT_NS = 2_000_000


class _Player:
    """The ROS side of ``--publish``: a node with the input (and /clock) publishers."""

    def __init__(self, run, clock):
        self._profile = None
        if clock and PROFILES_VARIABLE not in os.environ:
            self._profile = write_heartbeat_profile(_HEARTBEAT_NS)
            os.environ[PROFILES_VARIABLE] = self._profile
        from diagnostic_msgs.msg import DiagnosticArray
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64
        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('eha_replay', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.Clock = Clock
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.inputs = {role: self.node.create_publisher(Float64, run.topics[role], qos)
                       for role in run.inputs}
        self.clock = self.node.create_publisher(Clock, '/clock', qos) if clock else None
        self.stamp_ns = None
        self.started = False
        self._timing_status = run.info['node'] + ': timing'
        if clock:
            self.node.create_subscription(JointState, run.topics['joint_states'],
                                          self._on_joint_states, qos, raw=True)
            self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                          self._on_diagnostics, qos)

    def _on_diagnostics(self, message):
        for status in message.status:
            if status.name == self._timing_status and status.message != 'waiting for /clock':
                self.started = True

    def _on_joint_states(self, data):
        from .run_file import decode_joint_state
        self.stamp_ns = decode_joint_state(data)[0]

    def wait(self, condition, timeout_s, what, retry=None):
        """Spin until ``condition()``; call ``retry()`` every 0.1 s; fail after timeout."""
        deadline = time.monotonic() + timeout_s
        next_retry = time.monotonic() + 0.1
        while not condition():
            now = time.monotonic()
            if now > deadline:
                raise OSError(f'timed out after {timeout_s:g} s waiting for {what}')
            if retry is not None and now > next_retry:
                retry()
                next_retry = now + 0.1
            self.executor.spin_once(timeout_sec=0.01)

    def publish_clock(self, time_ns):
        sec, nanosec = divmod(time_ns, 1_000_000_000)
        message = self.Clock()
        message.clock.sec, message.clock.nanosec = sec, nanosec
        self.clock.publish(message)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
        if self._profile is not None:
            os.unlink(self._profile)


_MATCH_TIMEOUT_S = 30.0
_STEP_TIMEOUT_S = 10.0
# Steps per /clock advance in lock-step: below the node's catch-up limit (1 s of steps).
_CLOCK_LEAP_STEPS = 200


def _ack_timeout():
    from rclpy.duration import Duration
    return Duration(seconds=_STEP_TIMEOUT_S)


def _play_timed(player, events, rate):
    """Publish each input at its recorded receive time, relative to the first, / rate."""
    events = sorted(events, key=lambda event: event[1])
    began = time.monotonic_ns()
    first = events[0][1]
    for _, time_ns, role, data in events:
        due = began + int((time_ns - first) / rate)
        while True:
            delay = due - time.monotonic_ns()
            if delay <= 0:
                break
            time.sleep(min(delay * 1e-9, 0.05))
        player.inputs[role].publish(data)


def _play_lock_step(player, run, events):
    """Drive /clock step by step so that every input reaches the node at its step."""
    from .clock_stepper import ClockStepper
    stepper = ClockStepper(run.parameters['rate'])
    stepper.start(0)
    origin = 1_000_000_000
    if len(run.output_steps):
        origin = max(origin, int(run.outputs['stamp_ns'][0])
                     - stepper.step_time_ns(int(run.output_steps[0])))
    player.wait(lambda: player.clock.get_subscription_count() > 0, _MATCH_TIMEOUT_S,
                'a /clock subscriber')
    # Anchor the node at ``origin`` (repeating the same reading is harmless) until its
    # /diagnostics say its clock lock started: a /clock subscription keeps only the
    # latest message, so the anchor must have been taken before the clock moves on.
    player.publish_clock(origin)
    player.wait(lambda: player.started, _MATCH_TIMEOUT_S, 'the node to take /clock',
                retry=lambda: player.publish_clock(origin))

    def advance(step):
        target = origin + stepper.step_time_ns(step)
        player.publish_clock(target)
        player.wait(lambda: player.stamp_ns is not None and player.stamp_ns >= target,
                    _STEP_TIMEOUT_S, f'the node to publish step {step}',
                    retry=lambda: player.publish_clock(target))

    done = 0
    groups = {}
    for event in events:
        groups.setdefault(event[0], []).append(event)
    for step in sorted(groups) + [run.steps]:
        while done < step:
            done = min(step, done + _CLOCK_LEAP_STEPS)
            advance(done)
        for _, _, role, data in groups.pop(step, ()):
            player.inputs[role].publish(data)
        for publisher in player.inputs.values():
            if not publisher.wait_for_all_acked(
                    _ack_timeout()):
                raise OSError('the node did not acknowledge the inputs of step %d' % step)


def publish_run(run, rate=1.0, clock=False):
    """Publish the recorded inputs of ``run`` into ROS (``--publish``); return 0."""
    events = _input_events(run)
    if not events:
        raise UsageError(f'{run.path} holds no inputs to publish')
    player = _Player(run, clock)
    try:
        for publisher in player.inputs.values():
            player.wait(lambda: publisher.get_subscription_count() > 0, _MATCH_TIMEOUT_S,
                        f'a subscriber on {publisher.topic_name}')
        began = time.monotonic()
        if clock:
            _play_lock_step(player, run, events)
        else:
            _play_timed(player, events, rate)
            for publisher in player.inputs.values():
                publisher.wait_for_all_acked(
                    _ack_timeout())
        print(f'{PROG}: published {len(events)} input(s) from {run.path} in '
              f'{time.monotonic() - began:.3f} s'
              + (f', /clock in lock-step up to step {run.steps}' if clock else ''))
    finally:
        player.close()
    return 0


def main(argv=None):
    """Run ``eha_replay`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    try:
        args = build_parser().parse_args(argv)
        _check(args)
        run = read_run(args.file)
        if args.publish:
            return publish_run(run, args.rate, args.clock)
        return _verify(args, run)
    except (UsageError, RunFileError) as error:
        print(f'{PROG}: error: ' + ' '.join(str(error).split()), file=sys.stderr)
        return 2
    except OSError as error:
        print(f'{PROG}: error: ' + ' '.join(str(error).split()), file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
