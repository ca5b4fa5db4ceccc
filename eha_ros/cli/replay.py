"""``eha_replay``: re-run a recorded run exactly, as a what-if, or play it into ROS.

Usage::

    eha_replay RUN [--csv OUT.csv] [--plot OUT.png] [--actuator NAME] [--start S] [--end S]
    eha_replay RUN --model second_order [--set NAME=VALUE ...] [--csv ...] [--plot ...]
    eha_replay RUN --publish [--rate FACTOR] [--clock] [--ack-timeout S]

RUN is a run's bag directory (what ``eha_node`` prints) or one ``.mcap`` file. Verify
(the default) exits 0 only when the run is reproduced bit for bit and complete, 1 saying
why it is not reproduced, 3 when what the file holds is reproduced but the run is not
what the node was asked to do (a recording gap, skipped steps, inputs the node lost); a
what-if exits 0; a usage error, a missing, foreign or corrupt file, or an interrupt
(Ctrl-C) exits 2 with one line. A file of format 3 or later
must also end with the node's own step count equal to the steps it describes; one of
format 1 or 2 does not record that count: the report says so, and a closed one passes on
its outputs. Every mode reads the run in windows of about :data:`WINDOW_VALUES`
actuator-steps, so its memory does not grow with the run. The modes, the report and the
exit rules: docs/recording.md, "Replay" and "Publishing a run back"; the usage:
docs/cli.md, "eha_replay". The export (``--csv``, ``--plot``) is one actuator's, its
rows those of model time ``--start`` to ``--end`` if given; a run of several actuators
names it in every CSV column of its own (``rudder/angle``, ``outputs.output_key``) and
in the plot's title, and the plot's legend tells the true angle from the measured one.
"""

import contextlib
import dataclasses
import math
import os
import sys

from .arguments import actuator_parameter_argument, ArgumentParser, number_argument, \
    print_error, UsageError
from .warm import kernels_compiled
from .. import MODEL_NAMES
from ..model.outputs import output_key, OUTPUTS
from ..model.parameters import ParameterError
from ..sim.simulation import CSV_COLUMNS

__all__ = ['build_parser', 'main']

PROG = 'eha_replay'
# Exit statuses of a verification (docs/recording.md, "Replay").
REPRODUCED, NOT_REPRODUCED, USAGE_ERROR, INCOMPLETE_RUN = 0, 1, 2, 3
ACK_TIMEOUT_S = 10.0  # --publish: the default wait for the inputs to be acknowledged
# A verification replays the run in windows of this many steps x actuators (about 1 KB
# each while a window is replayed: memory bounded whatever the run's length), at least
# MIN_WINDOW_STEPS steps.
WINDOW_VALUES, MIN_WINDOW_STEPS = 1 << 16, 4096
_UNITS = {row.name: row.unit for row in OUTPUTS}


def _describe(run):
    info = run.info
    lines = [f'{run.path}: {info.source} run of {info.node}, {info.model} '
             f'model, preset {info.preset}, dt {info.dt_s:g} s, '
             f'{info.substeps} sub-step(s), '
             f'{"sim time" if info.sim_time else "real time"}, '
             f'eha_ros {info.version}']
    if not run.complete:
        lines.append(f'note: the file is cut short (no index): replaying the {run.steps} '
                     'steps it holds completely')
    elif run.gaps:
        lines.append(f'note: the recording has {len(run.gaps)} gap(s) (the recorder could not '
                     f'write, then resumed in a new part): replaying the {run.steps} steps '
                     'before the first')
    elif not run.closed:
        lines.append('note: the recorder did not close the file (the node was killed, or '
                     'its disk stayed full to the end): replaying the '
                     f'{run.steps} steps up to its last mark')
    if run.relocated:
        moved = run.relocated
        lines.append(f'note: the recorder moved the run to this file at step '
                     f'{moved.get("step", "?")}: {moved.get("previous_path", "?")} '
                     f'{moved.get("reason", "left its path")}; this file holds the run from '
                     'its start')
    return lines


def _ranges(ranges):
    """Return a ``StepRanges`` as ``1-1990, 2001-2010`` (its first runs)."""
    text = ', '.join(f'{a}-{b}' if b > a else f'{a}' for a, b in ranges.shown)
    if ranges.runs > len(ranges.shown):
        text += (f', ... ({ranges.runs} runs of consecutive steps, the last ending at '
                 f'{ranges.last[1]})')
    return text or 'none'


def _shortfalls(run):
    """Return (report lines, how the run is not what the node was asked to do)."""
    lines, shortfalls = [], []
    for number, gap in enumerate(run.gaps, 1):
        first, last = gap['first_step'], gap['last_step']
        steps = f'steps {first}-{last}' if last > first else f'step {first}'
        lines.append(f'recording gap {number}: {steps} not recorded (the recorder could not '
                     f'write: {gap["reason"]}); it resumed in a new part')
    if run.gaps:
        after = run.recorded_steps
        lines.append(f'after the gap(s): steps up to {after} recorded, not replayed (the '
                     "model's state after a gap is not in the file)")
        shortfalls.append(f'{len(run.gaps)} recording gap(s) from step '
                          f'{run.gaps[0]["first_step"]} on')
    lines.append('skipped steps (clock leaps: steps the clock asked for and the node did not '
                 f'run): {run.skipped_steps}')
    if run.skipped_steps:
        shortfalls.append(f'the node skipped {run.skipped_steps} step(s) (clock leaps)')
    losses = {key: count for key, count in sorted(run.input_losses.items()) if count}
    lines.append('inputs lost by the node (role/kind): ' + (', '.join(
        f'{key} {count}' for key, count in losses.items()) or 'none'))
    if losses:
        shortfalls.append(f'the node lost {sum(losses.values())} input message(s) ('
                          + ', '.join(losses) + ')')
    if run.info.record_topics:
        lines.append(_recorded_extras(run))
    return lines, shortfalls


def _recorded_extras(run):
    """Return the report line of the recorded extras (``record_topics``): not replayed."""
    listed = ', '.join(f'{extra["topic"]} ({extra["type"]}) '
                       f'{run.record_topics.get(extra["topic"], 0)}'
                       for extra in run.info.record_topics)
    losses = ', '.join(f'{key} {count}' for key, count
                       in sorted(run.record_topic_losses.items())) or 'none'
    return (f'recorded extras (messages; not actuator inputs, not replayed): {listed}; '
            f'lost: {losses}')


def _coverage(verification):
    """Return (report lines, reasons the file does not reproduce the whole run)."""
    run = verification.run
    lines, problems = [], []
    steps = run.steps
    compared, failed = verification.output_steps, verification.failed_steps
    covered = f'steps 1-{steps}' if steps else 'no step'
    if run.node_steps is not None:
        ran = f'the node ran {run.node_steps} step(s) (the end row)'
    elif run.closed:
        ran = (f'format {run.info.format} does not record how many steps the node ran '
               '(its last mark is the last step with an input, output or change)')
    elif run.gaps:
        ran = ('the node ran on past the last mark after the gap(s): the file is not all '
               'of the run')
    else:
        ran = 'the node ran on past the last mark: the file is not all of the run'
    lines.append(f'covered: {covered}; {ran}')
    lines.append(f'outputs compared at {compared.count} step(s): {_ranges(compared)}')
    lines.append('failed steps (refused by the model of the node, no outputs): '
                 f'{failed.count}' + (f': {_ranges(failed)}' if failed.count else ''))
    if not run.closed:
        problems.append(f'the file describes steps 1-{steps} only: the recorder did not close '
                        'it, and the node ran on')
    if failed.count:
        problems.append(f'{failed.count} step(s) failed in the node')
    if not compared.count:
        problems.append(f'no output of the {steps} step(s) is in the file: nothing to compare')
    return lines, problems


def _by_quantity(rows):
    """Return ``{quantity: (max deviation, outputs that differ)}`` over the actuators."""
    grouped = {}
    for key, (deviation, count) in rows.items():
        quantity = key.rpartition('/')[2]
        worst, total = grouped.get(quantity, (0.0, 0))
        grouped[quantity] = (max(worst, deviation), total + count)
    return grouped


def _input_counts(verification, quantity):
    """Return ``(messages, rejected, undecodable)`` of the inputs of ``quantity``."""
    roles = [topic.role for topic in verification.run.info.input_topic_table()
             if topic.quantity == quantity]
    return tuple(sum(counts[role] for role in roles) for counts in (
        verification.inputs, verification.rejected, verification.undecodable))


def _report(verification, what_if):
    from ..recording.input_messages import COMMAND, LOAD  # the readers load the kernels
    from ..sim.replay import fault_history
    run = verification.run
    rows = _by_quantity(verification.report)
    commands, commands_rejected, commands_undecodable = _input_counts(verification, COMMAND)
    loads, loads_rejected, loads_undecodable = _input_counts(verification, LOAD)
    duration = run.steps * verification.dt
    wall_s, total_s = verification.wall_time_s, verification.total_s
    speed = duration / wall_s if wall_s > 0 else math.inf
    total_speed = duration / total_s if total_s > 0 else math.inf
    lines = _describe(run)
    substeps = max(verification.substeps)
    if what_if is not None:
        lines.append(f'what-if: {verification.model_name} model'
                     + (f' ({substeps} sub-steps)' if substeps > 1 else '')
                     + ', parameters: ' + (', '.join(f'{k}={v!r}' for k, v in what_if.items())
                                           or 'as recorded'))
    lines.append(f'steps: {run.steps} ({duration:.3f} s of model time), outputs compared: '
                 f'{verification.output_steps.count}, inputs: {commands} command(s) '
                 f'({commands_rejected} rejected, {commands_undecodable} undecodable), '
                 f'{loads} load(s) ({loads_rejected} rejected, {loads_undecodable} '
                 f'undecodable), {len(verification.parameter_changes)} parameter change(s)')
    coverage, problems = _coverage(verification)
    lines.extend(coverage)
    shortfall_lines, shortfalls = _shortfalls(run)
    lines.extend(shortfall_lines)
    faults = fault_history(run, verification.parameter_changes)
    lines.append('faults: ' + ('; '.join(
        f'{"at start" if step == 0 else f"from step {step + 1}"}'
        f'{" " + actuator if actuator else ""}: '
        + ', '.join(f'{name}={value!r}' for name, value in changed.items())
        for step, actuator, changed in faults) if faults else 'none'))
    if verification.events:
        lines.append('resets and lifecycle transitions: ' + ', '.join(
            f'{kind} before step {step + 1}' for step, kind, _, _ in verification.events))
    lines.append(f'replay: {wall_s:.3f} s stepping, {speed:.1f} x real time; with reading '
                 f'the file {total_s:.3f} s, {total_speed:.1f} x real time in all '
                 f'({verification.windows} window(s))')
    header = 'max |residual|' if what_if is not None else 'max |replay - recorded|'
    lines.append(f'{"quantity":<24} {header:>24}  outputs that differ')
    for quantity, (deviation, count) in rows.items():
        name = f'{quantity} [{_UNITS[quantity]}]'
        lines.append(f'{name:<24} {deviation:>24.6g}  {count}')
    mismatches = sum(count for _, count in rows.values())
    if any(verification.disagreements.values()):
        disagreeing = sum(verification.disagreements.values())
        problems.append(f'{disagreeing} recorded output values disagree between two topics '
                        'of the same step (' + ', '.join(
                            key for key, count in verification.disagreements.items()
                            if count) + ')')
    if what_if is not None:
        lines.append(f'what-if done: {mismatches} output values differ from the recording')
        return lines, REPRODUCED
    if mismatches:
        lines.append(f'MISMATCH: {mismatches} output values differ from the recording')
        problems.insert(0, f'{mismatches} output values differ')
    elif problems or shortfalls:
        if verification.output_steps.count:
            lines.append('outputs: every output bit-identical to the recording')
    else:
        lines.append('result: every output bit-identical to the recording: the run is '
                     f'reproduced (steps 1-{run.steps})')
    if problems:
        lines.append('result: NOT REPRODUCED: ' + '; '.join(problems + shortfalls))
        return lines, NOT_REPRODUCED
    if shortfalls:
        lines.append(f'result: REPRODUCED what the file holds (steps 1-{run.steps}), but the '
                     'run is not what the node was asked to do: ' + '; '.join(shortfalls))
        return lines, INCOMPLETE_RUN
    return lines, REPRODUCED


def build_parser():
    """Return the argument parser of ``eha_replay``."""
    parser = ArgumentParser(prog=PROG, allow_abbrev=False, description=(
        'Replay an eha_ros run file: verify it bit-exactly, run a what-if, or publish '
        'its inputs into ROS.'))
    parser.add_argument('file', metavar='RUN',
                        help='the run: the bag directory eha_node prints, or one .mcap file')
    parser.add_argument('--model', choices=MODEL_NAMES, help='what-if: another model')
    parser.add_argument('--set', type=actuator_parameter_argument, action='append', default=[],
                        metavar='[ACTUATOR.]NAME=VALUE',
                        help='what-if: override one parameter (of every actuator, or of one)')
    parser.add_argument('--csv', metavar='FILE', help='write the replayed run as CSV')
    parser.add_argument('--plot', metavar='FILE.png', help='plot the replayed run')
    parser.add_argument('--actuator', metavar='NAME',
                        help='--csv/--plot: the actuator to export (a run of several: its '
                             'name is in the CSV columns and the plot title)')
    parser.add_argument('--start', type=number_argument, metavar='S',
                        help='--csv/--plot: export from model time S [s] on (default: the '
                             "run's start)")
    parser.add_argument('--end', type=number_argument, metavar='S',
                        help="--csv/--plot: export up to model time S [s] (default: the run's "
                             'end)')
    parser.add_argument('--publish', action='store_true',
                        help='publish the recorded inputs into ROS with their timing')
    parser.add_argument('--rate', type=number_argument, default=1.0, metavar='FACTOR',
                        help='--publish: speed factor (default 1: recorded timing)')
    parser.add_argument('--clock', action='store_true',
                        help='--publish: also drive /clock in lock-step (use_sim_time node)')
    parser.add_argument('--ack-timeout', type=number_argument, default=ACK_TIMEOUT_S,
                        metavar='S', help='--publish: seconds to wait for every subscriber '
                        f'to acknowledge the inputs (default {ACK_TIMEOUT_S:g})')
    return parser


def _check(args):
    if args.publish and (args.model or args.set or args.csv or args.plot):
        raise UsageError('--publish plays the recording; drop --model/--set/--csv/--plot')
    if not args.publish and (args.clock or args.rate != 1.0
                             or args.ack_timeout != ACK_TIMEOUT_S):
        raise UsageError('--rate, --clock and --ack-timeout go with --publish')
    if not args.rate > 0.0:
        raise UsageError(f'--rate: must be > 0 (got {args.rate!r})')
    if not args.ack_timeout >= 0.0:
        raise UsageError(f'--ack-timeout: must be >= 0 (got {args.ack_timeout!r})')
    if (args.start is not None or args.end is not None) and not (args.csv or args.plot):
        raise UsageError('--start and --end choose the rows of --csv/--plot: add one')
    if args.start is not None and args.start < 0.0:
        raise UsageError(f'--start: must be >= 0 s of model time (got {args.start:g})')
    if args.end is not None and not args.end > 0.0:
        raise UsageError(f'--end: must be > 0 s of model time (got {args.end:g})')
    if args.start is not None and args.end is not None and not args.start < args.end:
        raise UsageError(f'--start {args.start:g} s must be before --end {args.end:g} s')
    if args.plot and not args.plot.lower().endswith('.png'):
        raise UsageError(f'--plot {args.plot}: the file name must end in .png')
    if args.plot and not os.path.isdir(os.path.dirname(os.path.abspath(args.plot))):
        raise UsageError(f'--plot {args.plot}: its directory does not exist')


@contextlib.contextmanager
def _open_csv(path):
    """Open ``path`` to write; remove it again if the block fails (no half export).

    :raises UsageError: if it cannot be created (a missing directory...).
    """
    try:
        opened = open(path, 'w', encoding='ascii', newline='\n')
    except OSError as error:
        raise UsageError(f'--csv {path}: cannot write it: {error.strerror or error}') from None
    with opened as stream:
        try:
            yield stream
        except BaseException:
            stream.close()
            os.remove(path)
            raise


def _window_steps(actuators):
    """Return the steps of a window for a run of ``actuators``."""
    return max(MIN_WINDOW_STEPS, WINDOW_VALUES // len(actuators))


def csv_header(label: str) -> str:
    """Return the export's CSV header: ``eha_sim``'s columns, named for actuator ``label``.

    ``label``: the actuator's prefix of output keys (``Actuators.label``), empty for a
    run's only actuator, whose columns keep ``eha_sim``'s names; ``t`` is everyone's.
    """
    return ','.join(name if name == 't' else output_key(label, name)
                    for name in CSV_COLUMNS) + '\n'


def _in_window(result, start, end):
    """Return the rows of ``result`` with ``start <= t <= end`` (None: no bound)."""
    if start is None and end is None:
        return result
    t = result.t
    keep = (t >= (start if start is not None else -math.inf)) & (
        t <= (end if end is not None else math.inf))
    return dataclasses.replace(result, **{name: values[keep]
                                          for name, values in result.arrays().items()})


def _check_window(args, duration_s):
    """Refuse a window that is not within the run's model time [0, ``duration_s``]."""
    for option, value in (('--start', args.start), ('--end', args.end)):
        if value is not None and value > duration_s:
            raise UsageError(f'{option} {value:g} s: after the end of the run '
                             f'({duration_s:g} s of model time)')


def _verify(args):
    import numpy as np
    from ..sim.replay import verify_run
    from ..recording.run_file import read_run_info
    from ..sim.run_envelope import RunEnvelope
    info = read_run_info(args.file)
    actuators = info.actuator_set()
    if (args.csv or args.plot) and args.actuator is None and actuators.prefixed:
        raise UsageError('--csv/--plot export one actuator: add --actuator NAME (one of '
                         + ', '.join(actuators.names) + ')')
    if args.actuator is not None and args.actuator not in actuators.index:
        raise UsageError(f'--actuator {args.actuator}: not an actuator of the run (one of '
                         + ', '.join(actuators.names) + ')')
    actuator = actuators.index.get(args.actuator, 0)
    envelope = RunEnvelope() if args.plot else None
    exported = [None]  # the run's steps before the first row exported
    with contextlib.ExitStack() as files:
        csv = files.enter_context(_open_csv(args.csv)) if args.csv else None
        if csv is not None:
            csv.write(csv_header(actuators.label(actuator)))

        def export(replay):  # each window, as it is replayed
            whole = replay.result(actuator)
            result = _in_window(whole, args.start, args.end)
            if not len(result.t):
                return
            # the run's steps before this window's first row exported
            before = replay.run.first_step + int(np.argmax(whole.t >= result.t[0]))
            if exported[0] is None:
                exported[0] = before
            if csv is not None:
                result.write_csv_rows(csv)
            if envelope is not None:  # its steps count from the export's first row
                envelope.add(result, before - exported[0])
        compiled_before = kernels_compiled()
        try:
            verification, replay = verify_run(
                args.file, args.model, dict(args.set), _window_steps(actuators),
                export if csv is not None or envelope is not None else None)
        except ParameterError as error:
            raise UsageError(str(error)) from None
        if csv is not None or envelope is not None:
            _check_window(args, verification.run.steps * verification.dt)
            if exported[0] is None:
                raise UsageError(f'--start/--end: no model step of the run ends between '
                                 f'{args.start or 0.0:g} s and {args.end:g} s (a step is '
                                 f'{verification.dt:g} s)')
    lines, status = _report(verification, dict(args.set) if (args.model or args.set)
                            else None)
    compiled = kernels_compiled() - compiled_before
    if compiled:
        lines.insert(next(i for i, line in enumerate(lines) if line.startswith('replay: ')) + 1,
                     f'replay: {compiled} kernel(s) compiled first (numba had no cache of '
                     'them): the times above include compiling, not only the replay')
    print('\n'.join(lines))
    if args.csv:
        print(f'wrote {args.csv}')
    if args.plot:
        from ..sim.figures import plot_run
        name = f', actuator {actuators.names[actuator]}' if actuators.prefixed else ''
        window = (f', t {args.start or 0.0:g} to {args.end:g} s' if args.end is not None
                  else f', t from {args.start:g} s' if args.start is not None else '')
        plot_run(envelope.result(), args.plot,
                 title=f'eha_replay: {replay.model_name}, {info.preset}{name}{window}')
        print(f'wrote {args.plot}')
    return status


def main(argv=None):
    """Run ``eha_replay`` with ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Ctrl-C (SIGINT) ends it with ``interrupted`` and status 2, its files closed (a
    partial ``--csv`` removed).
    """
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print_error(PROG, 'interrupted')
        return USAGE_ERROR


def _main(argv):
    try:
        args = build_parser().parse_args(argv)
        _check(args)
    except UsageError as error:
        print_error(PROG, error)
        return USAGE_ERROR
    from ..recording.run_file import read_run_info, RunFileError  # loads the kernels
    try:
        if args.publish:
            from ..ros.replay_player import NothingToPublish, publish_run
            window_steps = _window_steps(read_run_info(args.file).actuator_set())
            try:
                print(f'{PROG}: ' + publish_run(args.file, args.rate, args.clock,
                                                args.ack_timeout, window_steps))
            except NothingToPublish as error:
                raise UsageError(str(error)) from None
            except OSError as error:  # not acknowledged: the inputs did not all arrive
                print_error(PROG, error)
                return NOT_REPRODUCED
            return REPRODUCED
        return _verify(args)
    except (UsageError, RunFileError, OSError) as error:
        print_error(PROG, error)
        return USAGE_ERROR


if __name__ == '__main__':
    sys.exit(main())
