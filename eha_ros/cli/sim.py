"""``eha_sim``: run the actuator offline, faster than real time; write CSV and plots.

Usage::

    eha_sim [--scenario NAME|PATH] [--model {first_order,second_order}] [--duration S]
            [--dt S] [--command PROFILE] [--load PROFILE]
            [--preset {reversible,irreversible}] [--set NAME=VALUE ...]
            [--fault NAME=VALUE[@TIME_S][~RAMP_S] ...]
            [--csv FILE] [--plot FILE.png] [--mcap FILE.mcap]
    eha_sim --figure {inertia_sweep,fig4,faults} --plot FILE.png [run options as above]

A scenario provides the defaults and explicit options override it; without one the
defaults are first_order, reversible, 1.5 s, dt 1e-3 s, ``step:20deg``, ``const:0``.
``--set`` overrides one parameter (SI; ``deg`` allowed for angles), on top of the preset
and the scenario's parameters. A scenario of several actuators (``actuators:``, or a
``params_file`` listing them) runs them in one ``ActuatorFleet`` with the parameters the
node would have (``--set rudder.static_friction_nm=3`` for one of them, a plain name for
every one): the summary is per actuator, ``--csv`` writes ``t`` then per actuator
``<name>/command``, ``<name>/load_torque`` and ``<name>/<output>``, ``--plot`` every
actuator's angle against its command and its motor torque, and ``--mcap`` a run file of a
node of those actuators, which ``eha_replay`` reproduces. Its profiles are the
scenario's: ``--command``, ``--load`` and ``--fault`` are for one actuator. ``--fault``
injects a fault at a time, a magnitude ramping over ``~RAMP_S``
(``eha_ros.sim.fault_schedule``), after the scenario's ``faults:``. In ``--figure`` mode
the run options give the base test case (default: the scenario paper_fig4, a scenario of
one actuator) and the figure sweeps model, preset or inertia, or (``faults``) shows each
fault of the catalogue beside the healthy run.
Bad arguments or input files, a run larger than the memory limit
(``eha_ros.sim.simulation.MAX_RUN_BYTES``), an output that cannot be written and Ctrl-C
print one line ``eha_sim: error: ...`` and exit with status 2 (docs/cli.md, "Exit codes").
"""

import argparse
import dataclasses
import math
import os
import sys
from typing import Optional, Sequence

from .arguments import (actuator_parameter_argument, ArgumentParser, bounded_number,
                        EXIT_OK, run_program, UsageError)
from .. import make_model, MODEL_NAMES
from ..model.parameters import PRESETS
from ..sim.config_files import scenario_names
from ..sim.profiles import parse_profile, ProfileError
from ..sim.simulation import run_metrics, simulate, step_count

__all__ = ['build_parser', 'main', 'run']

PROG = 'eha_sim'
FIGURES = ('inertia_sweep', 'fig4', 'faults')
# The name of the run of the defaults (no --scenario).
_DEFAULT_NAME = 'defaults'
# Output options: name -> the file suffix it needs ('' for any).
_OUTPUTS = {'csv': '', 'plot': '.png', 'mcap': '.mcap'}


def _profile(text):
    """Parse a profile for argparse."""
    try:
        return parse_profile(text)
    except ProfileError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _fault(text):
    """Parse a fault spec for argparse."""
    from ..sim.fault_schedule import FaultScheduleError, parse_fault_spec  # the kernels
    try:
        return parse_fault_spec(text)
    except FaultScheduleError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def build_parser() -> ArgumentParser:
    """Return the argument parser of ``eha_sim``."""
    parser = ArgumentParser(prog=PROG, allow_abbrev=False, description=(
        'Run the electro-hydraulic actuator model offline and write a CSV and a plot.'))
    parser.add_argument('--scenario', metavar='NAME|PATH',
                        help='a scenario: one of %s, or a YAML path; it provides the '
                             'defaults, options override it' % ', '.join(scenario_names()))
    parser.add_argument('--model', choices=MODEL_NAMES, help='default first_order')
    parser.add_argument('--duration', type=bounded_number('s', above=0.0), metavar='S',
                        help='simulated time [s], default 1.5; at most what fits in '
                             'memory (the limit is in the error)')
    parser.add_argument('--dt', type=bounded_number('s', above=0.0, at_most=1.0),
                        metavar='S', help='model step [s] in (0, 1], default 1e-3')
    parser.add_argument('--command', type=_profile, metavar='PROFILE',
                        help='command angle [rad, or deg suffix], e.g. step:20deg@0, '
                             'sine:5deg,1, ramp:10deg; default step:20deg')
    parser.add_argument('--load', type=_profile, metavar='PROFILE',
                        help='load torque [N*m], > 0 resists positive rotation, e.g. '
                             'const:5, sine:10,2@0.5; default const:0')
    parser.add_argument('--preset', choices=tuple(PRESETS), help='default reversible')
    parser.add_argument('--set', type=actuator_parameter_argument, action='append',
                        default=[], metavar='[ACTUATOR.]NAME=VALUE',
                        help='override one parameter (repeatable); ACTUATOR. for one '
                             'actuator of a scenario of several')
    parser.add_argument('--fault', type=_fault, action='append', default=[],
                        metavar='NAME=VALUE[@TIME_S][~RAMP_S]',
                        help='inject a fault from TIME_S (default 0), a magnitude ramping '
                             'over RAMP_S, e.g. friction_factor=3@2.0~5, jam=true@0.8 '
                             '(repeatable)')
    parser.add_argument('--csv', metavar='FILE', help='write one row per step to FILE')
    parser.add_argument('--plot', metavar='FILE.png', help='write a plot of the run')
    parser.add_argument('--mcap', metavar='FILE.mcap',
                        help='write the run as an eha_ros run file (what eha_node records; '
                             'eha_replay verifies it)')
    parser.add_argument('--figure', choices=FIGURES,
                        help='write a paper figure to --plot instead of a single run')
    return parser


def _case(args):
    """Return the run as a validated ``Scenario``: defaults, then scenario, then options."""
    from ..sim.fault_schedule import FaultSchedule  # these check faults with the kernels
    from ..sim.figures import FIGURE_SCENARIO
    from ..sim.scenario import check_parameter_names, load_scenario, Scenario, ScenarioError
    base = Scenario(name=_DEFAULT_NAME, command=parse_profile('step:20deg'))
    name = args.scenario or (FIGURE_SCENARIO if args.figure else None)
    if name is not None:
        try:
            base = load_scenario(name)
        except (ScenarioError, FileNotFoundError, OSError) as error:
            raise UsageError(str(error)) from None
    overrides = {key: value for key, value in (
        ('model', args.model), ('duration_s', args.duration), ('dt_s', args.dt),
        ('command', args.command), ('load', args.load), ('preset', args.preset))
        if value is not None}
    if base.actuators:
        given = [f'--{option}' for option in ('command', 'load', 'fault')
                 if getattr(args, option)]
        if given:
            raise UsageError(f'{"/".join(given)}: scenario {base.name} has several actuators, '
                             'each with its own profiles (and no faults); edit the scenario '
                             'file instead')
    case = dataclasses.replace(base, parameters={**base.parameters, **dict(args.set)},
                               faults=FaultSchedule(base.faults.events + tuple(args.fault)),
                               **overrides)
    if not 0.0 < case.dt_s <= 1.0:
        raise UsageError(f'dt: must be in (0, 1] s (got {case.dt_s!r})')
    try:
        step_count(case.duration_s, case.dt_s, len(case.actuators))
        case.check_sampling(case.dt_s)
        if case.actuators:
            check_parameter_names(case.actuator_set(), case.parameters)
            case.parameter_sets()
        else:
            unknown = [name for name, _ in args.set if '.' in name]
            if unknown:
                raise UsageError(f'--set {unknown[0]}: a run of one actuator has no '
                                 'per-actuator parameters; use the plain name')
            case.faults.check(case.model, case.params(), case.dt_s)
    except ValueError as error:  # ParameterError and FaultScheduleError included
        raise UsageError(str(error)) from None
    return case


def _check_outputs(args):
    """Fail before running if an output path cannot be written."""
    if args.figure and not args.plot:
        raise UsageError('--figure needs --plot FILE.png')
    if args.figure and (args.csv or args.mcap):
        raise UsageError('--figure writes only the --plot file; drop --csv/--mcap')
    if args.figure == 'faults' and args.fault:
        raise UsageError('--figure faults injects each fault itself; drop --fault')
    if args.figure in ('inertia_sweep', 'fig4') and (
            args.model or (args.figure == 'fig4' and args.preset)):
        raise UsageError(f'--figure {args.figure} runs every model'
                         + (' and preset' if args.figure == 'fig4' else '')
                         + '; drop --model/--preset')
    for option, suffix in _OUTPUTS.items():
        path = getattr(args, option)
        if path is None:
            continue
        directory = os.path.dirname(os.path.abspath(path))
        if suffix and not path.lower().endswith(suffix):
            raise UsageError(f'--{option} {path}: the file name must end in {suffix}')
        if os.path.isdir(path):
            raise UsageError(f'--{option} {path}: is a directory')
        if not os.path.isdir(directory):
            raise UsageError(f'--{option} {path}: directory {directory} does not exist')
        if not os.access(directory, os.W_OK) or (
                os.path.exists(path) and not os.access(path, os.W_OK)):
            raise UsageError(f'--{option} {path}: not writable')


def _scenario_label(case):
    """Return ', scenario: NAME' for a run from a scenario, else ''."""
    return '' if case.name == _DEFAULT_NAME else f', scenario: {case.name}'


def _print_header(case, model):
    """Print the run's model and length, before it runs (flushed: a long run shows them)."""
    substeps = (f' ({model.substeps} sub-steps of {model.dt / model.substeps:.3g} s)'
                if case.model == 'second_order' else '')
    steps = step_count(case.duration_s, model.dt)
    print(f'model: {case.model}{substeps}, preset: {case.preset}{_scenario_label(case)}')
    print(f'steps: {steps} x dt {model.dt:g} s = {steps * model.dt:g} s', flush=True)


def _print_metrics(result, metrics):
    """Print the run's figures and cost."""
    def deg(rad):
        return 'n/a' if rad is None else f'{math.degrees(rad):.4f} deg'
    settle = 'not settled' if metrics.settle_time_s is None else f'{metrics.settle_time_s:.3f} s'
    print(f'settle time (2 %): {settle}, overshoot: {deg(metrics.overshoot_rad)}')
    print(f'final angle: {deg(metrics.final_angle_rad)}, '
          f'peak error after the step: {deg(metrics.peak_error_rad)}')
    print(f'wall time: {metrics.wall_time_s:.4f} s, '
          f'real-time factor: {metrics.real_time_factor:.1f}')


def _print_fleet_run(case, result):
    """Print the summary of a run of several actuators: one line per actuator."""
    def deg(rad):
        return 'n/a' if rad is None else f'{math.degrees(rad):.3f} deg'
    substeps = (f' (up to {result.substeps} sub-steps per step)'
                if case.model == 'second_order' else '')
    source = f', params_file {case.params_file}' if case.params_file else ''
    print(f'model: {case.model}{substeps}, preset: {case.preset}{_scenario_label(case)}, '
          f'{len(result.names)} actuators{source}')
    print(f'steps: {result.steps} x dt {result.dt:g} s = {result.duration_s:g} s')
    for i, name in enumerate(result.names):
        metrics = run_metrics(result.result(i))
        settle = ('not settled' if metrics.settle_time_s is None
                  else f'{metrics.settle_time_s:.3f} s')
        print(f'{name}: settle time (2 %): {settle}, overshoot: {deg(metrics.overshoot_rad)}, '
              f'final angle: {deg(metrics.final_angle_rad)}, '
              f'peak error after the step: {deg(metrics.peak_error_rad)}')
    print(f'wall time: {result.wall_time_s:.4f} s, '
          f'real-time factor: {result.real_time_factor:.1f}')


def _run_fleet(args, case):
    """Simulate a scenario of several actuators; print and write the requested outputs."""
    from ..sim.fleet_simulation import simulate_fleet
    result = simulate_fleet(case.model, case.names(), case.parameter_sets(), case.profiles(),
                            case.duration_s, case.dt_s, case.fault_sets())
    _print_fleet_run(case, result)
    if args.csv:
        result.write_csv(args.csv)
        print(f'wrote {args.csv}')
    if args.plot:
        from ..sim.fleet_simulation import plot_fleet
        plot_fleet(result, args.plot,
                   title=f'eha_sim: {case.model}{_scenario_label(case)}, '
                         f'{len(result.names)} actuators')
        print(f'wrote {args.plot}')
    if args.mcap:
        from ..recording.run_recorder import record_simulation
        recorder = record_simulation(args.mcap, result, preset=case.preset,
                                     parameters=case.run_parameters())
        if recorder.error is not None:
            raise OSError(recorder.error)
        print(f'wrote {args.mcap}')


def _run(args, case):
    """Simulate ``case``, print the summary and write the requested outputs."""
    if case.actuators:
        _run_fleet(args, case)
        return
    if args.mcap and case.faults:
        raise UsageError('--mcap: a run file does not record fault schedules yet; drop '
                         '--mcap or the faults')
    model = make_model(case.model, case.params(), case.dt_s)
    _print_header(case, model)
    result = simulate(model, case.command, case.load, case.duration_s, case.faults)
    _print_metrics(result, run_metrics(result))
    for event in case.faults.events:
        ramp = f' over {event.ramp_s:g} s' if event.ramp_s else ''
        print(f'fault: {event.name} = {event.value!r} from {event.time_s:g} s{ramp}')
    if args.csv:
        result.write_csv(args.csv)
        print(f'wrote {args.csv}')
    if args.plot:
        from ..sim.figures import plot_run
        plot_run(result, args.plot,
                 title=f'eha_sim: {case.model}, {case.preset}{_scenario_label(case)}')
        print(f'wrote {args.plot}')
    if args.mcap:
        from ..recording.run_recorder import record_simulation
        recorder = record_simulation(args.mcap, result, preset=case.preset,
                                     params=case.params())
        if recorder.error is not None:
            raise OSError(recorder.error)
        print(f'wrote {args.mcap}')


def _figure(args, case):
    """Draw the paper figure ``args.figure`` on the test case ``case``; print its numbers."""
    if case.actuators:
        raise UsageError(f'--figure: scenario {case.name} has several actuators; a figure '
                         'takes a one-actuator scenario')
    from ..sim import figures
    if args.figure == 'faults':
        for label, difference in figures.fault_effects(args.plot, case).items():
            print(f'{label}: max |theta - theta_healthy| = {math.degrees(difference):.4g} deg')
    elif args.figure == 'inertia_sweep':
        for inertia, difference in figures.inertia_sweep(args.plot, case).items():
            print(f'J = {inertia:g} kg*m^2: max |theta2 - theta1| = '
                  f'{math.degrees(difference):.4g} deg')
    else:
        for (preset_name, model), result in figures.fig4(args.plot, case).items():
            metrics = run_metrics(result)
            print(f'{preset_name}, {model}: '
                  f'final angle {math.degrees(metrics.final_angle_rad):.4f} deg, '
                  f'peak error after the step {math.degrees(metrics.peak_error_rad):.4f} deg')
    print(f'wrote {args.plot}')


def run(argv: Optional[Sequence[str]] = None) -> int:
    """Parse, check and run; return the exit status (``UsageError``, ``OSError`` raise)."""
    args = build_parser().parse_args(argv)
    case = _case(args)
    _check_outputs(args)
    (_figure if args.figure else _run)(args, case)
    return EXIT_OK


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``eha_sim`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    return run_program(PROG, run, argv, (OSError,))


if __name__ == '__main__':
    sys.exit(main())
