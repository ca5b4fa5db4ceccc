"""``eha_flight``: the aircraft flying on the actuators -- a JSBSim 737, seven EHAs, a law.

Usage::

    eha_flight [--scenario NAME|PATH] [--config NAME|PATH] [--duration S] [--offline]
               [--out DIR]

``--offline`` flies the loop in one process (``eha_ros.flight.loop``: the law, the
actuator fleet eha_node runs, the JSBSim aircraft with the hinge loads fed back). It
prints the summary (tracking errors, each surface's travel, peak rate and peak hinge load
against stall) and writes DIR/<scenario>.png; a scenario with faults is flown healthy
too, the effects stated in numbers (healthy -> faulty) and the two overlaid in the plot.
The loop, the frames, the hinge model and the scenarios: docs/flight.md. Bad arguments or
configuration print one line ``eha_flight: error: ...`` and exit with status 2.
"""

import os
import sys
from typing import Optional, Sequence

from .arguments import ArgumentParser, number_argument, print_error, UsageError

__all__ = ['build_parser', 'main']

PROG = 'eha_flight'


def build_parser() -> ArgumentParser:
    """Return the argument parser of ``eha_flight``."""
    from ..flight.scenario import flight_scenario_names
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='bank_doublet', metavar='NAME|PATH',
                        help='the flight scenario: one of %s, or a YAML path (default '
                             'bank_doublet)' % ', '.join(flight_scenario_names()))
    parser.add_argument('--config', default='', metavar='NAME|PATH',
                        help="a flight params file instead of the scenario's (config/flight)")
    parser.add_argument('--duration', type=number_argument, metavar='S',
                        help="fly this long [s] instead of the scenario's duration_s")
    parser.add_argument('--offline', action='store_true',
                        help='fly the loop in one process, without ROS')
    parser.add_argument('--out', default=os.path.join('out', 'flight'), metavar='DIR',
                        help='where the plots go (default out/flight)')
    return parser


def main(args: Optional[Sequence[str]] = None) -> int:
    """Fly the scenario; return 0, or 2 for a usage or configuration error."""
    try:
        options = build_parser().parse_args(args)
        scenario = _scenario(options)
        from ..flight.aircraft import Aircraft
        aircraft = Aircraft(scenario.config)
    except UsageError as error:
        print_error(PROG, error)
        return 2
    except (ValueError, RuntimeError, OSError) as error:  # FlightConfigError, JsbsimMissing
        print_error(PROG, error)
        return 2
    try:
        return _offline(options, scenario, aircraft)
    finally:
        aircraft.close()


def _scenario(options):
    """Return the loaded scenario of the options (``--duration`` applied)."""
    from ..flight.aircraft import import_jsbsim
    import_jsbsim()  # JsbsimMissing first, before any file is read
    from ..flight.scenario import load_flight_scenario
    scenario = load_flight_scenario(options.scenario, options.config)
    if options.duration is not None:
        if not 0.0 < options.duration <= 3600.0:
            raise UsageError(f'--duration: must be in (0, 3600] s (got {options.duration:g})')
        scenario.duration_s = options.duration
    return scenario


def _offline(options, scenario, aircraft) -> int:
    """Fly offline (and healthy, for a scenario with faults); summarize; plot.

    ``aircraft``: the scenario's, trimmed (the healthy twin gets its own).
    """
    from ..flight.loop import fly
    from ..flight.report import (fault_effects, format_effects, format_summary,
                                 plot_flight)
    print(f'scenario {scenario.name}: {scenario.description}')
    print(f'  aircraft {scenario.config.aircraft} ({scenario.config.name}), '
          f'{len(scenario.config.actuator_names)} actuators, {scenario.steps()} steps '
          f'at {scenario.config.rate_hz:g} Hz, offline')
    run = fly(scenario, aircraft)
    for line in format_summary(run):
        print(line)
    print(f'  speed: {scenario.duration_s / run.wall_time_s:.1f} model s per wall s')
    healthy = None
    if scenario.faults:
        healthy = fly(scenario.healthy())
        for line in format_effects(fault_effects(run, healthy)):
            print(line)
    os.makedirs(options.out, exist_ok=True)
    plot = os.path.join(options.out, scenario.name + '.png')
    plot_flight(plot, run, healthy, f'{scenario.name}: {scenario.description}')
    print(f'  plot: {plot}')
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
