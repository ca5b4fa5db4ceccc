"""``eha_identify``: estimate an actuator's degradations from a recorded run.

    eha_identify INPUT [--params FILE] [--json FILE] [--plot FILE.png]
                 [--optimiser {cma,de}] [--seed N] [--noise RAD]

INPUT is a run file or bag directory (``eha_sim --mcap``, ``eha_node``'s recordings) or a
CSV with the columns ``t``, ``command``, ``load_torque``, ``measured_angle`` (``current``
and ``pressure`` used when present; SI units), as ``eha_sim --csv`` writes. Prints one
row per degradation of the catalogue (estimate, uncertainty, healthy range, verdict with
its threshold), the residual of the best fit and what the run cannot separate; ``--json``
writes the same report, ``--plot`` the measured and fitted response with the residual.
The position sensor's noise, which every candidate's loop is simulated with, is
estimated from the run as white noise of one level, or given with ``--noise``.
The nominal parameters are the run's own, or ``--params`` (a ROS params file, as
``eha_node`` takes). Exit status 0 when fitted, 2 on bad or unusable input
(docs/prognostics.md).
"""

import json
import sys
from typing import Optional, Sequence

from .arguments import ArgumentParser, bounded_number, print_error, UsageError
from ..model.faults import FAULT_RANGES
from ..model.parameters import ParameterError

__all__ = ['main']

PROG = 'eha_identify'


def _parser():
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    parser.add_argument('input', metavar='INPUT',
                        help='a run file, a bag directory, or a CSV (t, command, '
                             'load_torque, measured_angle [, current, pressure])')
    parser.add_argument('--params', metavar='FILE',
                        help='the nominal parameters (a ROS params file; default: the '
                             "run's own, or the reversible preset for a CSV)")
    parser.add_argument('--json', metavar='FILE', help='write the report as JSON to FILE')
    parser.add_argument('--plot', metavar='FILE.png',
                        help='write the measured and fitted response and the residual')
    parser.add_argument('--optimiser', choices=('cma', 'de'), default='cma',
                        help='CMA-ES (default) or scipy differential evolution')
    parser.add_argument('--seed', type=int, default=0, help='the optimiser seed (default 0)')
    low, high = FAULT_RANGES['sensor_noise_rad'][:2]
    parser.add_argument('--noise', metavar='RAD', type=bounded_number('rad', at_least=low,
                                                                      at_most=high),
                        help="the position sensor's noise (standard deviation) the fit "
                             'simulates; default: estimated from the run as white noise')
    return parser


def _optional_libraries(optimiser: str) -> None:
    """Refuse to run, in one line, without the libraries the fit needs."""
    needed = ['scipy'] + (['cma'] if optimiser == 'cma' else [])
    for name in needed:
        try:
            __import__(name)
        except ImportError:
            raise UsageError(f'{name} is not installed: pip install eha_ros[health] '
                             f'(or pip install {name})') from None


def run(argv: Optional[Sequence[str]] = None) -> int:
    """Fit the run and write the reports; return the exit status."""
    args = _parser().parse_args(argv)
    if args.plot and not args.plot.lower().endswith('.png'):
        raise UsageError(f'--plot {args.plot!r}: expected a .png file name')
    _optional_libraries(args.optimiser)
    from ..health.identification import identify
    from ..health.measured import MeasuredRunError, nominal_parameters, read_measured
    from ..sim.scenario import read_params_file, ScenarioError
    params = None
    if args.params:
        try:
            _, values = read_params_file(args.params)
        except ScenarioError as error:
            raise UsageError(str(error)) from None
        params = nominal_parameters(values)
    try:
        measured = read_measured(args.input, params)
    except MeasuredRunError as error:
        raise UsageError(str(error)) from None
    result = identify(measured, seed=args.seed, optimiser=args.optimiser,
                      noise_rad=args.noise)
    print(result.table())
    print(f'fitted in {result.wall_time_s:.2f} s, {result.evaluations} simulated runs '
          f'({result.optimiser})')
    if args.json:
        with open(args.json, 'w') as stream:
            json.dump(result.as_json(), stream, indent=2, allow_nan=False)
            stream.write('\n')
        print(f'wrote {args.json}')
    if args.plot:
        _plot(result, args.plot)
        print(f'wrote {args.plot}')
    return 0


def _plot(result, path: str) -> None:
    """Write the measured and fitted channels and their residuals to ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    channels = list(result.measured)
    figure, axes = pyplot.subplots(2 * len(channels), 1, sharex=True,
                                   figsize=(10, 2.6 * 2 * len(channels)))
    for k, channel in enumerate(channels):
        unit = result.residual[channel]['unit']
        top, bottom = axes[2 * k], axes[2 * k + 1]
        top.plot(result.time_s, result.measured[channel], label='measured', lw=1.0)
        top.plot(result.time_s, result.fitted[channel], '--', label='fitted', lw=1.0)
        top.set_ylabel(f'{channel} [{unit}]')
        top.legend(loc='upper right')
        bottom.plot(result.time_s, result.measured[channel] - result.fitted[channel],
                    color='tab:red', lw=0.8)
        bottom.set_ylabel(f'residual [{unit}]')
    axes[-1].set_xlabel('time t [s]')
    axes[0].set_title(f'{PROG}: {result.source}')
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    pyplot.close(figure)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Console-script entry point: exit 0 fitted, 2 bad or unusable input."""
    try:
        status = run(argv)
    except (UsageError, ParameterError, OSError) as error:
        print_error(PROG, error)
        status = 2
    except KeyboardInterrupt:
        print_error(PROG, 'interrupted')
        status = 2
    return status


if __name__ == '__main__':
    sys.exit(main())
