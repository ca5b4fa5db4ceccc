"""``eha_scenario``: play a scenario's command and load onto an emulator, in real time.

``eha_scenario paper_fig4`` (a name in config/scenarios or a path); what it waits for and
publishes: ``eha_ros.ros.scenario_player``. A scenario of several actuators
(``aircraft_manoeuvre``) is played on ``joint_commands`` and ``joint_loads``, one message
each per sample naming every actuator; start the node as the scenario says (its
``params_file``: ``eha_node --ros-args --params-file config/aircraft.yaml``).
"""

import argparse
import math
import sys
import time
from typing import List, Optional

import rclpy
from rclpy.utilities import remove_ros_args

from .stop_signals import StopSignals
from ..sim.config_files import scenario_names

__all__ = ['main']


def main(args: Optional[List[str]] = None) -> int:
    """Play a scenario; exit 0 at its end, 2 on a bad scenario, 1 if no emulator listens."""
    argv = remove_ros_args(sys.argv if args is None else args)[1:]
    parser = argparse.ArgumentParser(prog='eha_scenario', description=__doc__.split('\n')[0])
    parser.add_argument('scenario', metavar='NAME|PATH',
                        help='a scenario: one of %s, or a YAML path'
                        % ', '.join(scenario_names()))
    parser.add_argument('--rate', type=float, default=None,
                        help='samples per second [Hz] (default: 1/dt_s of the scenario)')
    parser.add_argument('--listeners', nargs='+', default=['eha'], metavar='NODE',
                        help='nodes that must subscribe before playing (default: eha)')
    parser.add_argument('--wait', type=float, default=30.0,
                        help='seconds to wait for the emulator to subscribe (default 30)')
    parser.add_argument('--ack-timeout', type=float, default=5.0, metavar='S',
                        help='seconds to wait at the end for every subscriber to acknowledge '
                             'the last samples (default 5)')
    options = parser.parse_args(argv)
    from ..ros.scenario_player import ScenarioPlayer  # the scenario's checks load the kernels
    from ..sim.scenario import load_scenario, ScenarioError
    try:
        scenario = load_scenario(options.scenario)
    except (ScenarioError, FileNotFoundError) as error:
        print(f'eha_scenario: {error}', file=sys.stderr)
        return 2
    rate_hz = options.rate or 1.0 / scenario.dt_s
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        print(f'eha_scenario: --rate must be > 0 (got {rate_hz!r})', file=sys.stderr)
        return 2

    stop = StopSignals(args)
    node = ScenarioPlayer(scenario, rate_hz, options.listeners)
    deadline = time.monotonic() + options.wait
    status = 0
    try:
        while not (node.done or stop.requested):
            rclpy.spin_once(node, timeout_sec=0.1)
            if node.start_ns is None and time.monotonic() > deadline:
                node.get_logger().error('no emulator subscribed to %s and %s within %g s' % (
                    *node.input_topics(), options.wait))
                status = 1
                break
        if node.done:
            deadline = time.monotonic() + options.ack_timeout
            while not node.faults_answered() and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            refused = (node.refused_faults() if node.faults_answered()
                       else ['the emulator did not answer every fault request'])
            for reason in refused:
                node.get_logger().error(f'{scenario.name}: fault refused: {reason}')
                status = 1
            unacknowledged = node.wait_for_delivery(options.ack_timeout)
            if unacknowledged:
                node.get_logger().error(
                    f'{scenario.name}: the last samples on {", ".join(unacknowledged)} were '
                    f'not acknowledged within {options.ack_timeout:g} s')
                status = 1
            else:
                node.get_logger().info(f'{scenario.name} done: {node.samples} samples, '
                                       'every one acknowledged')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
