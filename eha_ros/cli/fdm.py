"""``eha_fdm``: the JSBSim aircraft as a node, flying one scenario on ``eha_node``'s positions.

Usage::

    eha_fdm [--scenario NAME|PATH] [--config NAME|PATH] [--duration S] [--real-time]
            [--node /NAMESPACE/NAME]

It trims the aircraft of the flight params file, then flies the scenario on the
``joint_states`` of the node (``eha_node --params-file`` the same actuators file, with
``use_sim_time`` in lock-step), publishing the aircraft state and ``joint_loads``
(``eha_ros.ros.fdm_node``; docs/flight.md). By default in lock-step: it owns ``/clock``
and advances one actuator step at a time once the node's outputs and the autopilot's
commands for it have arrived. ``--real-time``: at the FDM's own rate (``fdm_rate``) on the
latest positions. It prints the flight's summary when done. Bad arguments or
configuration print one line ``eha_fdm: error: ...`` and exit with status 2; a node or
autopilot that stops answering, one line and exit 1.
"""

import sys
from typing import Optional, Sequence

from .arguments import print_error, UsageError
from .flight import add_flight_arguments, flight_scenario

__all__ = ['build_parser', 'main']

PROG = 'eha_fdm'


def build_parser():
    """Return the argument parser of ``eha_fdm``."""
    from .arguments import ArgumentParser
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    add_flight_arguments(parser)
    parser.add_argument('--real-time', action='store_true',
                        help='fly at the FDM rate on the latest joint_states (default: '
                             'lock-step on /clock, which this node owns)')
    parser.add_argument('--node', default='/eha', metavar='/NAMESPACE/NAME',
                        help='the emulator node whose set_parameters takes the faults '
                             '(default /eha)')
    return parser


def main(args: Optional[Sequence[str]] = None) -> int:
    """Fly the scenario; return 0, 1 if a node stopped answering, 2 for a bad start-up.

    Ctrl-C: ``interrupted``, 2 (``arguments.run_program``).
    """
    from .arguments import run_program
    return run_program(PROG, _main, args)


def _main(args):
    try:
        options = build_parser().parse_args(args)
        scenario = flight_scenario(options)
        from ..flight.aircraft import Aircraft
        aircraft = Aircraft(scenario.config,
                            dt=1.0 / scenario.config.fdm_rate_hz if options.real_time else None)
    except (UsageError, ValueError, RuntimeError, OSError) as error:
        print_error(PROG, error)
        return 2
    from ..flight.report import format_summary
    from ..ros.fdm_node import FdmNode
    node = FdmNode(scenario, aircraft, lock_step=not options.real_time, node=options.node)
    print(f'{PROG}: flying {scenario.name} ({scenario.duration_s:g} s, '
          + ('real time' if options.real_time else 'lock-step') + ')', flush=True)
    try:
        run = node.fly_real_time() if options.real_time else node.fly_lock_step()
    except (TimeoutError, RuntimeError) as error:
        print_error(PROG, error)
        return 1
    finally:
        node.close()
        aircraft.close()
    print(f'{PROG}: flew {scenario.name} ({len(run.t)} steps) in {run.wall_time_s:.2f} s')
    for line in format_summary(run)[:1]:
        print(line)
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
