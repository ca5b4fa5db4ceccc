"""``eha_scenario``: plays a scenario's command and load onto an emulator, in real time.

The test-bench driver of a flight-control computer: ``eha_scenario paper_fig4`` (a name in
config/scenarios or a path) waits until the emulator (node ``eha`` in the same namespace,
or the nodes given with ``--listeners``) subscribes to ``command`` and ``load_torque`` and
every subscriber is matched, then publishes ``command`` [rad] = the scenario's command profile and
``load_torque`` [N*m] = its load profile at ``--rate`` (default 1/dt_s of the scenario),
with t [s] counted on the steady clock from the first sample, until t reaches
``duration_s``; then it exits 0. Topics are relative (``--ros-args -r __ns:=/left_tab``).
Publishers use the emulator's input QoS (reliable, keep last 10). It does not configure
the emulator: start ``eha_node`` with the scenario's model, preset and parameters.
"""

import argparse
import math
import signal
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Float64

from .node import INPUT_QOS
from .scenario import load_scenario, ScenarioError

__all__ = ['ScenarioPlayer', 'main']


class ScenarioPlayer(Node):
    """Publishes a scenario's profiles once the emulator listens; ``done`` when finished."""

    def __init__(self, scenario, rate_hz, listeners=('eha',)):
        """Create the publishers and the steady-clock timer at ``rate_hz``.

        Playing starts once every node named in ``listeners`` (in this namespace)
        subscribes to both inputs and every known subscriber is matched.
        """
        super().__init__('eha_scenario')
        self.scenario = scenario
        self.listeners = frozenset(listeners)
        self.done = False
        self.start_ns = None
        self.samples = 0
        self._command = self.create_publisher(Float64, 'command', INPUT_QOS)
        self._load = self.create_publisher(Float64, 'load_torque', INPUT_QOS)
        self._message = Float64()
        self._timer = self.create_timer(1.0 / rate_hz, self._on_tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def emulator_listening(self):
        """Return True once the listeners subscribe to both inputs and all are matched."""
        for publisher in (self._command, self._load):
            subscribers = [info for info in self.get_subscriptions_info_by_topic(
                publisher.topic_name) if info.node_namespace == self.get_namespace()]
            if not self.listeners <= {info.node_name for info in subscribers}:
                return False
            if publisher.get_subscription_count() < len(subscribers):
                return False
        return True

    def input_topics(self):
        """Return the resolved command and load topic names."""
        return self._command.topic_name, self._load.topic_name

    def _on_tick(self):
        if self.done or not self.emulator_listening():
            return
        now = time.monotonic_ns()
        if self.start_ns is None:
            self.start_ns = now
            self.get_logger().info(
                f'playing {self.scenario.name}: command {self.scenario.command}, '
                f'load {self.scenario.load}, {self.scenario.duration_s:g} s')
        t = min((now - self.start_ns) * 1e-9, self.scenario.duration_s)
        self._message.data = self.scenario.command.value(t)
        self._command.publish(self._message)
        self._message.data = self.scenario.load.value(t)
        self._load.publish(self._message)
        self.samples += 1
        if t >= self.scenario.duration_s:
            self.done = True


def main(args=None):
    """Play a scenario; exit 0 at its end, 2 on a bad scenario, 1 if no emulator listens."""
    argv = remove_ros_args(sys.argv if args is None else args)[1:]
    parser = argparse.ArgumentParser(prog='eha_scenario', description=__doc__.split('\n')[0])
    parser.add_argument('scenario', help='scenario name (config/scenarios) or YAML path')
    parser.add_argument('--rate', type=float, default=None,
                        help='samples per second [Hz] (default: 1/dt_s of the scenario)')
    parser.add_argument('--listeners', nargs='+', default=['eha'], metavar='NODE',
                        help='nodes that must subscribe before playing (default: eha)')
    parser.add_argument('--wait', type=float, default=30.0,
                        help='seconds to wait for the emulator to subscribe (default 30)')
    options = parser.parse_args(argv)
    try:
        scenario = load_scenario(options.scenario)
    except (ScenarioError, FileNotFoundError) as error:
        print(f'eha_scenario: {error}', file=sys.stderr)
        return 2
    rate_hz = options.rate or 1.0 / scenario.dt_s
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        print(f'eha_scenario: --rate must be > 0 (got {rate_hz!r})', file=sys.stderr)
        return 2

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop_requests = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda received, frame: stop_requests.append(received))
    node = ScenarioPlayer(scenario, rate_hz, options.listeners)
    deadline = time.monotonic() + options.wait
    status = 0
    try:
        while not (node.done or stop_requests):
            rclpy.spin_once(node, timeout_sec=0.1)
            if node.start_ns is None and time.monotonic() > deadline:
                node.get_logger().error('no emulator subscribed to %s and %s within %g s' % (
                    *node.input_topics(), options.wait))
                status = 1
                break
        if node.done:
            node.get_logger().info(f'{scenario.name} done: {node.samples} samples')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
