"""``eha_characterize``: the actuator acceptance test against a spec, offline or over ROS.

Runs the test sequence (frequency response by sine dwell at several amplitudes, no-load
rate, stall, threshold and resolution, hysteresis, step response) on the model offline
or on a live node, prints the report table against the spec and the equivalent JSBSim
``<actuator>``, and optionally writes the results as JSON and the plots as PNGs.
Live, ``--joint NAME`` tests actuator NAME of a node of several (``eha_node --ros-args
--params-file config/aircraft.yaml``, ``--joint rudder``) through ``joint_commands``,
``joint_loads`` and ``joint_states``; a NAME that is not one of the node's actuators is
bad input. Exit status 0 when every limited figure passes, 1 when one fails (a figure
not measured fails) or a real-time run did not keep its timing (its figures are then not
judged), 2 on bad input (a frequency at or above the Nyquist frequency of ``--dt``, a
segment too long for memory included) or Ctrl-C.
"""

import math
import os
import sys
from typing import Optional, Sequence

from .arguments import (ArgumentParser, bounded_number, EXIT_NO, EXIT_OK, parameter_argument,
                        run_program, UsageError)
from .. import MODEL_NAMES
from ..model.parameters import ParameterError, preset, PRESETS
from ..sim.characterization import PROCEDURES, SequenceError
from ..sim.characterization_jsbsim import fit_actuator, jsbsim_actuator_xml
from ..sim.characterization_spec import evaluate, format_report, load_spec, results_json
from ..sim.characterization_spec import SpecError, unjudged
from ..sim.characterization_target import ModelTarget
from ..sim.config_files import config_dir

__all__ = ['main']

PROG = 'eha_characterize'


def _number_list(text):
    try:
        values = [float(item) for item in text.split(',') if item.strip()]
    except ValueError:
        raise UsageError(f'{text!r}: expected numbers separated by commas') from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise UsageError(f'{text!r}: expected positive numbers separated by commas')
    return values


def _spec_names():
    """Return the names of the shipped spec files (config/acceptance), sorted."""
    directory = os.path.join(config_dir(), 'acceptance')
    return sorted(name[:-5] for name in os.listdir(directory) if name.endswith('.yaml'))


def _parser():
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    parser.add_argument('--spec', default='default',
                        help='a spec file, or one of %s (config/acceptance; default: '
                             'default)' % ', '.join(_spec_names()))
    parser.add_argument('--target', choices=('model', 'ros'), default='model',
                        help='the model offline (default) or a live node over ROS')
    parser.add_argument('--model', choices=MODEL_NAMES, default='first_order',
                        help='offline: the model (default first_order)')
    parser.add_argument('--preset', choices=sorted(PRESETS), default='reversible',
                        help='offline: the parameter preset (default reversible)')
    parser.add_argument('--set', action='append', type=parameter_argument, default=[],
                        metavar='NAME=VALUE', help='offline: override one parameter (SI)')
    parser.add_argument('--dt', type=bounded_number('s', above=0.0, at_most=0.1),
                        default=1.0e-3,
                        help="sample period [s] in (0, 0.1] (default 0.001; live: the node's "
                             'period)')
    parser.add_argument('--namespace', default='',
                        help="live: the node's namespace (the topics below in it)")
    parser.add_argument('--sim-time', action='store_true',
                        help='live: drive /clock in lock-step (node with use_sim_time:=true)')
    parser.add_argument('--timeout', type=bounded_number('s', above=0.0), default=10.0,
                        help='live: seconds to wait for the node and for each answer')
    parser.add_argument('--joint', default=None, metavar='NAME',
                        help='live: drive actuator NAME of the node through joint_commands '
                        'and joint_loads and read it in joint_states by name (default: the '
                        'topics command and load_torque, and the first joint)')
    parser.add_argument('--amplitudes', help='sine-dwell amplitudes [deg], e.g. 0.2,1,5,15')
    parser.add_argument('--frequencies',
                        help='sine-dwell frequencies [Hz], below the Nyquist frequency '
                             '1/(2*dt), e.g. 0.1,1,10')
    parser.add_argument('--procedures',
                        help='comma-separated subset of the procedures to run: '
                             + ', '.join(PROCEDURES))
    parser.add_argument('--json', metavar='FILE', help='write the results as JSON')
    parser.add_argument('--plots', metavar='DIR',
                        help='write bode.png, step.png, hysteresis.png there')
    parser.add_argument('--jsbsim-name', default='eha',
                        help='name of the fitted JSBSim actuator (default eha)')
    return parser


def _overrides(options):
    overrides = {}
    if options.amplitudes:
        overrides['amplitudes_deg'] = _number_list(options.amplitudes)
    if options.frequencies:
        overrides['frequencies_hz'] = _number_list(options.frequencies)
    if options.procedures:
        overrides['procedures'] = [p.strip() for p in options.procedures.split(',')
                                   if p.strip()]
    return overrides


# The options that override a sequence setting.
_OPTIONS = {'amplitudes_deg': '--amplitudes', 'frequencies_hz': '--frequencies',
            'procedures': '--procedures'}


def _check_dt(options):
    if options.target == 'ros' and abs(options.dt * 1e9 - round(options.dt * 1e9)) > 1e-6:
        raise UsageError(f'--dt: must be a whole number of nanoseconds (got {options.dt!r})')


def _check_sequence(spec, overrides, dt):
    """Refuse a sequence the sampling at ``dt`` cannot measure (``Sequence.check``)."""
    try:
        spec.sequence.check(dt)
    except SequenceError as error:
        if error.setting in overrides:
            raise UsageError(f'{_OPTIONS[error.setting]}: '
                             + str(error).removeprefix(f'sequence.{error.setting}: ')) from None
        raise UsageError(f'{spec.path}: {error} (--dt {dt:g})') from None


def _make_target(options):
    if options.target == 'model':
        if options.joint is not None:
            raise UsageError('--joint applies to a live node (--target ros)')
        params = preset(options.preset, **dict(options.set))
        return ModelTarget(options.model, params, options.dt)
    if options.set:
        raise UsageError("--set applies to the offline model; set a live node's parameters "
                         'with ros2 param set')
    try:  # rclpy only for a live run
        from ..ros.characterization_target import LiveTarget, UnknownJoint
    except ImportError as error:
        raise UsageError(f'--target ros needs rclpy: {error}') from None
    try:
        return LiveTarget(options.namespace, options.dt, options.sim_time, options.timeout,
                          options.joint)
    except UnknownJoint as error:
        raise UsageError(f'--joint: {error}') from None


def _reference(target, sequence):
    """Return the linearised model's response for the Bode plot (offline only, else None)."""
    if not isinstance(target, ModelTarget):
        return None
    import numpy as np
    try:
        from ..sim.characterization_linear import closed_loop_sampled, frequency_response
    except ImportError:  # python-control missing: the plot goes without the reference
        return None
    frequencies = np.geomspace(min(sequence.frequencies_hz), max(sequence.frequencies_hz), 200)
    system = closed_loop_sampled(target.params, target.dt)
    return ('linearised model (no friction)', frequencies,
            frequency_response(system, frequencies))


def run(argv: Optional[Sequence[str]] = None) -> int:
    """Run the program; return the exit status (errors raise)."""
    options = _parser().parse_args(argv)
    _check_dt(options)
    overrides = _overrides(options)
    spec = load_spec(options.spec, overrides)
    _check_sequence(spec, overrides, options.dt)
    target = _make_target(options)
    shutdown = ()  # live: rclpy's SIGINT/SIGTERM handlers shut the context down
    if options.target == 'ros':
        from rclpy.executors import ExternalShutdownException
        shutdown = (ExternalShutdownException,)
    try:
        print(f'{PROG}: {target.description}; spec {spec.path}'
              + (f' ({spec.description})' if spec.description else ''), flush=True)
        from ..sim.characterization import run_sequence
        results = run_sequence(target, spec.sequence,
                               progress=lambda name: print(f'  running {name} ...',
                                                           file=sys.stderr, flush=True))
    except shutdown:
        raise KeyboardInterrupt from None
    finally:
        close = getattr(target, 'close', None)
        if close is not None:
            close()
    rows = evaluate(spec, results.figures)
    print(format_report(rows))
    skipped = unjudged(spec, results.figures)
    if skipped:
        print(f'not judged (procedure not run): {", ".join(skipped)}')
    fit = fit_actuator(results)
    print('\nequivalent signal-level actuator (JSBSim):')
    print(jsbsim_actuator_xml(fit, options.jsbsim_name))
    if results.timing:
        print('\ntiming: ' + ', '.join(
            f'{key} {value:.4g}' if isinstance(value, float) else f'{key} {value}'
            for key, value in results.timing.items()))
    if options.json:
        os.makedirs(os.path.dirname(os.path.abspath(options.json)), exist_ok=True)
        with open(options.json, 'w') as stream:
            stream.write(results_json(results, spec, rows, {'jsbsim_fit': fit}) + '\n')
    if options.plots:
        from ..sim.characterization_plots import write_plots
        for path in write_plots(results, options.plots, _reference(target, spec.sequence)):
            print(f'wrote {path}')
    if not results.timing.get('timing_kept', True):
        timing = results.timing
        print(f'{PROG}: NOT JUDGED: the real-time run did not keep its timing '
              f'({timing["late_sends"]} of {timing["samples"]} samples sent more than 1 ms '
              f'late, the worst {timing["send_late_max_ms"]:.0f} ms): its figures measure '
              "this machine's stalls, not the actuator; run it again on a quieter machine, "
              'or drive the node in lock-step (--sim-time)')
        return EXIT_NO
    failed = [row[0] for row in rows if row[4] == 'FAIL']
    if failed:
        print(f'{PROG}: FAILED: {", ".join(failed)}')
        return EXIT_NO
    print(f'{PROG}: passed ({sum(1 for row in rows if row[4])} limited figures)')
    return EXIT_OK


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Console-script entry point: exit 0 all pass, 1 failed or timing not kept, 2 bad input."""
    return run_program(PROG, run, argv, (SpecError, SequenceError, ParameterError, OSError))


if __name__ == '__main__':
    sys.exit(main())
