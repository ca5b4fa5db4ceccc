"""``eha_scenario``: play a scenario's command and load onto an emulator, in real time.

``eha_scenario paper_fig4`` (a name in config/scenarios or a path); what it waits for and
publishes: ``eha_ros.ros.scenario_player``. A scenario of several actuators
(``aircraft_manoeuvre``) is played on ``joint_commands`` and ``joint_loads``, one message
each per sample naming every actuator; start the node as the scenario says (its
``params_file``: ``eha_node --ros-args --params-file config/aircraft.yaml``).

``--managed`` is a small lifecycle manager for a managed emulator (``eha_managed_node``):
it configures the node if unconfigured, resets it (``--reset``) or begins a take
(``--take NAME``: a bag directory of its own, beginning with a reset), activates it,
plays the scenario, then deactivates it and ends the take.
"""

import sys
import time
from typing import List, Optional

from .arguments import (ArgumentParser, bounded_number, EXIT_NO, EXIT_OK, interrupted,
                        run_program, UsageError, wants_help)
from ..model.step_bounds import MAX_RATE_HZ
from ..sim.config_files import scenario_names

__all__ = ['main']

PROG = 'eha_scenario'


def _parser() -> ArgumentParser:
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    parser.add_argument('scenario', metavar='NAME|PATH',
                        help='a scenario: one of %s, or a YAML path'
                        % ', '.join(scenario_names()))
    parser.add_argument('--rate', type=bounded_number('Hz', above=0.0, at_most=MAX_RATE_HZ),
                        default=None,
                        help='samples per second [Hz], in (0, %g] (default: 1/dt_s of the '
                             'scenario)' % MAX_RATE_HZ)
    parser.add_argument('--listeners', nargs='+', default=['eha'], metavar='NODE',
                        help='nodes that must subscribe before playing (default: eha)')
    parser.add_argument('--wait', type=bounded_number('s', above=0.0), default=30.0,
                        help='seconds to wait for the emulator to subscribe (default 30)')
    parser.add_argument('--managed', action='store_true',
                        help='drive a managed emulator (eha_managed_node): configure if '
                             'unconfigured, activate, play, deactivate')
    parser.add_argument('--reset', action='store_true',
                        help='with --managed: reset the actuators to their initial '
                             'conditions before playing')
    parser.add_argument('--take', metavar='NAME',
                        help='with --managed: record the case as the take NAME (a bag '
                             'directory in the record_dir of the emulator; begins with a '
                             'reset)')
    parser.add_argument('--ack-timeout', type=bounded_number('s', above=0.0), default=5.0,
                        metavar='S',
                        help='seconds to wait at the end for every subscriber to acknowledge '
                             'the last samples (default 5)')
    return parser


def _play(args: Optional[List[str]]) -> int:
    """Play the scenario; return the exit status (bad input raises ``UsageError``)."""
    if wants_help(sys.argv if args is None else args):
        _parser().print_help()
        return EXIT_OK
    import rclpy  # here, not at import: a Ctrl-C while rclpy loads is an interruption too
    from rclpy.utilities import remove_ros_args
    from .stop_signals import StopSignals
    options = _parser().parse_args(remove_ros_args(sys.argv if args is None else args)[1:])
    from ..ros.scenario_player import ScenarioPlayer  # the scenario's checks load the kernels
    from ..sim.scenario import load_scenario, ScenarioError
    try:
        scenario = load_scenario(options.scenario)
    except (ScenarioError, FileNotFoundError) as error:
        raise UsageError(str(error)) from None
    rate_hz = 1.0 / scenario.dt_s if options.rate is None else options.rate
    if rate_hz > MAX_RATE_HZ:
        raise UsageError(f'{scenario.name}: dt_s {scenario.dt_s:g} s is a rate above '
                         f'{MAX_RATE_HZ:g} Hz; give --rate')
    try:
        scenario.check_sampling(1.0 / rate_hz)
    except ScenarioError as error:
        raise UsageError(f'{scenario.name} at --rate {rate_hz:g} Hz: {error}') from None

    if (options.reset or options.take is not None) and not options.managed:
        raise UsageError('--reset and --take drive a managed emulator: give --managed')
    if options.take is not None:
        from ..recording.takes import check_take_name
        try:
            check_take_name(options.take)
        except ValueError as error:
            raise UsageError(f'--take: {error}') from None

    stop = StopSignals(args)
    node = ScenarioPlayer(scenario, rate_hz, options.listeners, held=options.managed)
    status = EXIT_OK
    try:
        if options.managed:
            from ..ros.lifecycle_client import EmulatorRig, RigError
            rig = EmulatorRig(node, timeout_s=options.wait)
            try:
                node.get_logger().info(rig.bring_up(options.reset, options.take))
            except RigError as error:
                node.get_logger().error(str(error))
                return EXIT_NO
            node.held = False
        deadline = time.monotonic() + options.wait
        while not (node.done or stop.requested):
            rclpy.spin_once(node, timeout_sec=0.1)
            if node.start_ns is None and time.monotonic() > deadline:
                node.get_logger().error('no emulator subscribed to %s and %s within %g s' % (
                    *node.input_topics(), options.wait))
                status = EXIT_NO
                break
        if node.done:
            deadline = time.monotonic() + options.ack_timeout
            while not (node.faults_answered() or stop.requested) \
                    and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            refused = (node.refused_faults() if node.faults_answered()
                       else ['the emulator did not answer every fault request'])
            for reason in refused:
                node.get_logger().error(f'{scenario.name}: fault refused: {reason}')
                status = EXIT_NO
            unacknowledged = node.wait_for_delivery(options.ack_timeout)
            if unacknowledged:
                node.get_logger().error(
                    f'{scenario.name}: the last samples on {", ".join(unacknowledged)} were '
                    f'not acknowledged within {options.ack_timeout:g} s')
                status = EXIT_NO
            else:
                node.get_logger().info(f'{scenario.name} done: {node.samples} samples, '
                                       'every one acknowledged')
        if options.managed and not stop.requested:
            try:
                node.get_logger().info(rig.wind_down(take=options.take is not None))
            except RigError as error:
                node.get_logger().error(str(error))
                status = EXIT_NO
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return interrupted(PROG) if stop.requested else status


def main(args: Optional[List[str]] = None) -> int:
    """Play a scenario; exit 0 at its end, 1 if no emulator listens, 2 on bad input or Ctrl-C."""
    return run_program(PROG, _play, args)


if __name__ == '__main__':
    sys.exit(main())
