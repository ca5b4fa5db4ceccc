"""``eha_scenario``: plays a scenario's command and load onto an emulator, in real time.

The test-bench driver of a flight-control computer: ``eha_scenario paper_fig4`` (a name in
config/scenarios or a path) waits until the emulator (node ``eha`` in the same namespace,
or the nodes given with ``--listeners``) subscribes to its input topics and every
subscriber is matched, then publishes the scenario's profiles at ``--rate`` (default
1/dt_s of the scenario), with t [s] counted on the steady clock from the first sample,
until t reaches ``duration_s``; then it exits 0. A scenario's fault schedule
(``faults:``, one actuator) is played into the emulator's parameters at its times:
``fault.ramp_s``, then the fault (``set_parameters`` of node ``eha`` in the namespace);
a refused fault is logged with the node's reason and the exit status is 1. A
one-actuator scenario plays ``command`` [rad] = its command profile and ``load_torque``
[N*m] = its load profile; a
scenario of several actuators plays ``joint_commands`` (position = each actuator's
command) and ``joint_loads`` (effort = each one's load), one message each per sample,
as a flight-control computer commands its surfaces. Topics are relative (``--ros-args
-r __ns:=/left_tab``). Publishers are reliable, keep last 10 (the ROS default). It does
not configure the emulator: start ``eha_node`` with the scenario's model, preset and
parameters (``config/aircraft.yaml`` for ``aircraft_manoeuvre``); with ``--managed`` it
drives a managed emulator through the case (``lifecycle_client.EmulatorRig``) and plays
once it is active (``held`` until then).
"""

import time
from typing import Iterable, List, Tuple, TYPE_CHECKING

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .node import INPUT_QOS

if TYPE_CHECKING:
    from ..sim.scenario import Scenario

__all__ = ['EMULATOR', 'ScenarioPlayer']

EMULATOR = 'eha'  # the node whose fault parameters a scenario's schedule sets


class ScenarioPlayer(Node):
    """Publishes a scenario's profiles once the emulator listens; ``done`` when finished."""

    def __init__(self, scenario: 'Scenario', rate_hz: float,
                 listeners: Iterable[str] = ('eha',), held: bool = False) -> None:
        """Create the publishers and the steady-clock timer at ``rate_hz``.

        Playing starts once every node named in ``listeners`` (in this namespace)
        subscribes to both inputs and every known subscriber is matched, and, if
        ``held``, once ``held`` is set False.
        """
        super().__init__('eha_scenario')
        self.held = held
        self.scenario = scenario
        self.listeners = frozenset(listeners)
        self.done = False
        self.start_ns = None
        self.samples = 0
        self._actuators = scenario.actuators
        if self._actuators:
            self._names = [actuator.name for actuator in self._actuators]
            self._command = self.create_publisher(JointState, 'joint_commands', INPUT_QOS)
            self._load = self.create_publisher(JointState, 'joint_loads', INPUT_QOS)
        else:
            self._command = self.create_publisher(Float64, 'command', INPUT_QOS)
            self._load = self.create_publisher(Float64, 'load_torque', INPUT_QOS)
            self._message = Float64()
        # The scenario's fault schedule, played into the emulator's fault parameters.
        self._faults = list(scenario.faults.events)
        self._parameters = AsyncParameterClient(self, EMULATOR) if self._faults else None
        self._fault_requests = []  # (spec, future) sent
        self._timer = self.create_timer(1.0 / rate_hz, self._on_tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def emulator_listening(self) -> bool:
        """Return True once the listeners subscribe to both inputs and all are matched.

        With a fault schedule, the emulator's parameter service must answer too.
        """
        if self._parameters is not None and not self._parameters.services_are_ready():
            return False
        for publisher in (self._command, self._load):
            subscribers = [info for info in self.get_subscriptions_info_by_topic(
                publisher.topic_name) if info.node_namespace == self.get_namespace()]
            if not self.listeners <= {info.node_name for info in subscribers}:
                return False
            if publisher.get_subscription_count() < len(subscribers):
                return False
        return True

    def wait_for_delivery(self, timeout_s: float) -> List[str]:
        """Wait up to ``timeout_s`` [s] for every subscriber to acknowledge every sample.

        Return the topics whose samples were not all acknowledged (empty when delivered):
        a reliable sample published just before the publisher is destroyed may otherwise
        never reach a subscriber that is still catching up.
        """
        deadline = time.monotonic() + timeout_s
        missing = []
        for publisher in (self._command, self._load):
            left = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                missing.append(publisher.topic_name)
        return missing

    def input_topics(self) -> Tuple[str, str]:
        """Return the resolved command and load topic names (``joint_commands`` ...)."""
        return self._command.topic_name, self._load.topic_name

    def _on_tick(self):
        if self.held or self.done or not self.emulator_listening():
            return
        now = time.monotonic_ns()
        if self.start_ns is None:
            self.start_ns = now
            self.get_logger().info(
                f'playing {self.scenario.name}: command {self.scenario.command}, '
                f'load {self.scenario.load}, {self.scenario.duration_s:g} s')
        t = min((now - self.start_ns) * 1e-9, self.scenario.duration_s)
        if self._actuators:
            self._command.publish(JointState(name=self._names, position=[
                actuator.command.value(t) for actuator in self._actuators]))
            self._load.publish(JointState(name=self._names, effort=[
                actuator.load.value(t) for actuator in self._actuators]))
        else:
            self._message.data = self.scenario.command.value(t)
            self._command.publish(self._message)
            self._message.data = self.scenario.load.value(t)
            self._load.publish(self._message)
        self.samples += 1
        while self._faults and self._faults[0].time_s <= t:
            self._inject(self._faults.pop(0))
        if t >= self.scenario.duration_s:
            self.done = True

    def _inject(self, event):
        """Set ``fault.ramp_s`` and the fault of ``event`` on the emulator, in that order."""
        parameters = [Parameter('fault.' + event.name, value=event.value)]
        if event.name != 'ramp_s':
            parameters.insert(0, Parameter('fault.ramp_s', value=float(event.ramp_s)))
        spec = f'{event.name}={event.value!r}@{event.time_s:g}~{event.ramp_s:g}'
        self.get_logger().info(f'fault {spec}')
        self._fault_requests.append((spec, self._parameters.set_parameters(parameters)))

    def refused_faults(self) -> List[str]:
        """Return the faults the emulator refused, with its reasons (once all answered).

        :raises RuntimeError: while a request is unanswered (spin until ``faults_answered``).
        """
        refused = []
        for spec, future in self._fault_requests:
            if not future.done():
                raise RuntimeError(f'fault {spec}: no answer yet')
            refused += [f'{spec}: {result.reason}' for result in future.result().results
                        if not result.successful]
        return refused

    def faults_answered(self) -> bool:
        """Return True when the emulator answered every fault request sent."""
        return all(future.done() for _, future in self._fault_requests)
