"""``eha_autopilot``: the example flight-control law as a node, until SIGINT or SIGTERM.

Usage::

    eha_autopilot [--scenario NAME|PATH] [--config NAME|PATH] [--duration S] [--real-time]

It subscribes to ``aircraft/imu`` and publishes ``joint_commands`` and
``autopilot/status``, tracking the scenario's bank and pitch references
(``eha_ros.ros.autopilot_node``; the law: docs/flight.md). By default in lock-step with
``eha_fdm``'s ``/clock``; ``--real-time`` at its own rate. Bad arguments or configuration
print one line ``eha_autopilot: error: ...`` and exit with status 2.
"""

import sys
from typing import Optional, Sequence

from .arguments import print_error, UsageError
from .flight import add_flight_arguments, flight_scenario
from .stop_signals import StopRequest

__all__ = ['build_parser', 'main']

PROG = 'eha_autopilot'


def build_parser():
    """Return the argument parser of ``eha_autopilot``."""
    from .arguments import ArgumentParser
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    add_flight_arguments(parser)
    parser.add_argument('--real-time', action='store_true',
                        help='update at the rate of the law on the latest Imu (default: '
                             'lock-step, answering each Imu of a law step)')
    return parser


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run the law until SIGINT or SIGTERM; return 0, or 2 for a bad start-up."""
    try:
        options = build_parser().parse_args(args)
        scenario = flight_scenario(options, needs_jsbsim=False)
    except (UsageError, ValueError, OSError) as error:
        print_error(PROG, error)
        return 2
    stop = StopRequest()
    from ..ros.autopilot_node import AutopilotNode
    node = AutopilotNode(scenario, lock_step=not options.real_time)
    try:
        while not stop.requested:
            node.spin_once(0.05)
    finally:
        node.close()
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
