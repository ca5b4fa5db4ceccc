"""``eha_monitor``'s node: a ``HealthMonitor`` per actuator beside a running actuator.

Thin: the twin, the detectors and the estimator are ``eha_ros.health.monitor``. It
subscribes, in the namespace of the monitored node (``/eha``: ``/``), to
``joint_commands`` (``position``: the commands), ``joint_loads`` (``effort``: the loads),
``joint_states`` (``position``: the measured angles, stamped with the time of the step)
and ``actuator_states``, the ``sensor_msgs/JointState`` topics of ``eha_node`` and of a
real actuator driven through ``topic_based_ros2_control``, keeping the joints it
monitors by name. It takes their raw messages itself every ``1/poll_hz`` s (no executor
wakes per message) and feeds them to the monitors in time order, each ``joint_states``
one sample at its stamp. The inputs of a sample: once the actuator's
``actuator_states`` name ``<actuator>/applied_command`` (``eha_node``'s do: the inputs
each step was given), those of the ``actuator_states`` of the sample's stamp (the
sample waits for it), with no timing allowance; otherwise a command or a load from its
header stamp (from the time it arrived when the stamp is zero) until the next one, from
the actuator's first command on (before it, the twin would have nothing to follow), with
the allowance ``command_timing_s``. The stamps and the arrival times are compared
on the system clock: a node in real time (not on ``/clock``), or a rig whose clock is
the monitor's.

It publishes, at ``status_rate_hz`` and at once when a failure is detected:

- ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``): one status per actuator, name
  ``<this node>: health <actuator>``, ``hardware_id`` the actuator, level OK / WARN /
  ERROR, the message saying which failure was detected when, and the values of
  ``HealthStatus.values`` (residual, estimates with their deviation and verdict, the
  failure and its time);
- ``<this node>/health`` (``std_msgs/String``): the same as one JSON object,
  ``{actuator: {level, message, time_s, residual_rad, residual_rms_rad, failures:
  [[kind, time_s]], oscillation_hz, estimates: {name: {value, sd, identified,
  verdict}}}}``.

Its parameters (read-only, set at start): the thresholds (``MonitorThresholds``, one
double each), ``node``, ``actuators``, ``rate``, ``estimate``, ``status_rate_hz``,
``poll_hz``.
"""

import collections
import json
import math
from typing import Deque, Dict, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from .input_subscription import TakenSubscription
from .private_node import PrivateNode
from ..health.monitor import HealthMonitor, HealthStatus, MonitorThresholds, THRESHOLD_INFO
from ..model.outputs import ACTUATOR_STATES
from ..model.parameters import EhaParameters
from ..recording.cdr import CdrDecodeError, decode_joint_state_fields

__all__ = ['MonitorNode', 'NODE_NAME', 'topic_namespace']

NODE_NAME = 'eha_monitor'
# What the subscriptions keep between two polls (a poll every 20 ms takes 20 states at
# 1 kHz; the queue holds 2 s of them, for a monitor starved of CPU that long on a loaded
# machine); reliable, as eha_node's outputs and inputs are.
_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000,
                  reliability=ReliabilityPolicy.RELIABLE)
_TAKE_LIMIT = 2000


def topic_namespace(node: str) -> str:
    """Return the namespace of the fully qualified node name ``node`` ('' for ``/eha``)."""
    return node.rstrip('/').rpartition('/')[0]


class MonitorNode:
    """The monitors as a node on a context of its own; ``spin_once`` serves it.

    :param node: the monitored node's fully qualified name (its topics' namespace).
    :param params: ``{actuator: EhaParameters}``, the actuators monitored, in order.
    :param rate_hz: the actuators' model rate (the twins' step is its inverse).
    """

    def __init__(self, node: str = '/eha',
                 params: Dict[str, EhaParameters] = None, rate_hz: float = 1000.0,
                 thresholds: MonitorThresholds = MonitorThresholds(), estimate: bool = True,
                 status_rate_hz: float = 10.0, poll_hz: float = 50.0) -> None:
        """Create the monitors, the node, its subscriptions, publishers and timers."""
        params = params or {'eha': EhaParameters()}
        self.names: List[str] = list(params)
        self.monitors = {name: HealthMonitor(p, 1.0 / rate_hz, thresholds, estimate)
                         for name, p in params.items()}
        self._commands = dict.fromkeys(self.names)  # None until the first command
        self._loads = dict.fromkeys(self.names, 0.0)
        # The inputs the node says each step was given: {actuator: [(stamp, (command,
        # load))] in stamp order} once its actuator_states name them (else None), and the
        # states waiting for theirs, in stamp order.
        self._applied: Dict[str, Optional[Deque[Tuple[int, Tuple[float, float]]]]] = (
            dict.fromkeys(self.names))
        self._last_applied = dict.fromkeys(self.names, (0.0, 0.0))
        self._waiting: Dict[str, List[Tuple[int, float]]] = {name: [] for name in self.names}
        self._applied_keys = {f'{name}/{quantity}': (name, j) for name in self.names
                              for j, quantity in enumerate(('applied_command', 'applied_load'))}
        self._reported = dict.fromkeys(self.names, 0)
        self._ros = PrivateNode(NODE_NAME)
        ros = self.node = self._ros.node
        self._declare(node, rate_hz, thresholds, estimate, status_rate_hz, poll_hz)
        namespace = topic_namespace(node)
        self._inputs = [(kind, TakenSubscription(ros, JointState, f'{namespace}/{topic}', _QOS))
                        for kind, topic in (('command', 'joint_commands'),
                                            ('load', 'joint_loads'),
                                            ('state', 'joint_states'),
                                            ('applied', ACTUATOR_STATES))]
        self._diagnostics = ros.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._health = ros.create_publisher(String, '~/health', 10)
        self._status_name = ros.get_fully_qualified_name() + ': health '
        ros.create_timer(1.0 / poll_hz, self.poll)
        ros.create_timer(1.0 / status_rate_hz, self.publish)
        self.samples = 0
        self.rejected = 0

    def _declare(self, node, rate_hz, thresholds, estimate, status_rate_hz, poll_hz) -> None:
        """Declare the node's read-only parameters with their descriptors."""
        positive = [FloatingPointRange(from_value=0.0, to_value=math.inf, step=0.0)]
        ros = self.node
        for name, value in thresholds.as_dict().items():
            ros.declare_parameter(name, float(value), ParameterDescriptor(
                name=name, type=ParameterType.PARAMETER_DOUBLE, read_only=True,
                description=THRESHOLD_INFO[name], additional_constraints='> 0',
                floating_point_range=positive))
        for name, value, kind, text in (
                ('node', node, ParameterType.PARAMETER_STRING,
                 'the monitored node: its namespace holds the topics followed'),
                ('actuators', self.names, ParameterType.PARAMETER_STRING_ARRAY,
                 'the joints monitored, by their names in joint_states'),
                ('rate', float(rate_hz), ParameterType.PARAMETER_DOUBLE,
                 "the actuators' model rate [Hz]: the twins' step is 1/rate"),
                ('estimate', bool(estimate), ParameterType.PARAMETER_BOOL,
                 'estimate friction, leakage and valve bias with the bank of twins'),
                ('status_rate_hz', float(status_rate_hz), ParameterType.PARAMETER_DOUBLE,
                 'how often /diagnostics and health are published [Hz]'),
                ('poll_hz', float(poll_hz), ParameterType.PARAMETER_DOUBLE,
                 'how often the inputs are taken [Hz]')):
            ros.declare_parameter(name, value, ParameterDescriptor(
                name=name, type=kind, read_only=True, description=text))

    def poll(self) -> None:
        """Take the messages waiting, feed them in time order; publish a new failure.

        A state counts at its stamp (the node's step, on the system clock in real time),
        a command or a load from its stamp, or from when it arrived if it has none: so a
        state published late, in a burst, still gets the command its step had, and a
        monitor starved of CPU for a while still puts each command where it belongs.
        """
        events = []
        for order, (kind, subscription) in enumerate(self._inputs):
            for data, received in subscription.take_all(_TAKE_LIMIT):
                try:
                    stamp, names, positions, _, efforts = decode_joint_state_fields(data)
                except CdrDecodeError:
                    self.rejected += 1
                    continue
                values = efforts if kind == 'load' else positions
                if len(values) != len(names):
                    self.rejected += 1
                    continue
                at = stamp if kind == 'state' or stamp > 0 else received
                events.append((at, order, kind, stamp, names, values))
        events.sort(key=lambda event: (event[0], event[1]))
        for _, _, kind, stamp, names, values in events:
            if kind == 'applied':
                self._take_applied(stamp, names, values)
                continue
            for name, value in zip(names, values):
                if name not in self._reported or not math.isfinite(value):
                    continue
                if kind == 'command':
                    self._commands[name] = value
                elif kind == 'load':
                    self._loads[name] = value
                elif self._applied[name] is not None:
                    self._waiting[name].append((stamp, value))  # events in stamp order
                elif self._commands[name] is not None:
                    self.monitors[name].update(stamp * 1e-9, self._commands[name],
                                               self._loads[name], value)
                    self.samples += 1
        for name in self.names:
            if self._applied[name] is not None:
                self._feed_applied(name)
        if any(len(self.monitors[n].failures) != self._reported[n] for n in self.names):
            self.publish()

    def _take_applied(self, stamp: int, names, values) -> None:
        """Keep the applied command and load of each actuator an actuator_states names."""
        found = {}
        for key, value in zip(names, values):
            where = self._applied_keys.get(key)
            if where is not None and math.isfinite(value):
                found.setdefault(where[0], [None, None])[where[1]] = value
        for name, (command, load) in found.items():
            if command is None:
                continue
            if self._applied[name] is None:
                self._applied[name] = collections.deque()
                self._waiting[name].clear()
            self._applied[name].append((stamp, (command, 0.0 if load is None else load)))

    def _feed_applied(self, name: str) -> None:
        """Feed the waiting states of ``name`` whose step's applied inputs are known.

        A state waits for the actuator_states of its stamp (the two topics of one step
        may come in different polls); once that or a later step's has come, it takes the
        inputs of the latest step at or before its stamp (its own unless it was lost).
        """
        applied, waiting, monitor = self._applied[name], self._waiting[name], self.monitors[name]
        fed = 0
        for stamp, value in waiting:
            if not applied or applied[-1][0] < stamp:
                break
            while applied and applied[0][0] <= stamp:
                self._last_applied[name] = applied.popleft()[1]
            command, load = self._last_applied[name]
            monitor.update(stamp * 1e-9, command, load, value, timing_s=0.0)
            fed += 1
        self.samples += fed
        del waiting[:fed]

    def statuses(self) -> Dict[str, HealthStatus]:
        """Return each actuator's ``HealthStatus`` now."""
        return {name: monitor.status() for name, monitor in self.monitors.items()}

    def publish(self) -> None:
        """Publish every actuator's status on ``/diagnostics`` and ``health``."""
        statuses = self.statuses()
        array = DiagnosticArray()
        array.header.stamp = self.node.get_clock().now().to_msg()
        report = {}
        for name, status in statuses.items():
            self._reported[name] = len(status.failures)
            array.status.append(DiagnosticStatus(
                level=bytes([status.level]), name=self._status_name + name,
                message=status.message, hardware_id=name,
                values=[KeyValue(key=k, value=v) for k, v in status.values()]))
            report[name] = _as_json(status)
        self._diagnostics.publish(array)
        self._health.publish(String(data=json.dumps(report, allow_nan=False)))

    def spin_once(self, timeout_s: float = 0.05) -> None:
        """Serve the timers and the parameter services once."""
        self._ros.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        """Destroy the subscriptions, the node and its context."""
        for _, subscription in self._inputs:
            subscription.destroy()
        self._ros.close()


def _finite(value: float):
    """Return ``value``, or None where it is not finite (JSON has no NaN)."""
    return value if math.isfinite(value) else None


def _as_json(status: HealthStatus) -> dict:
    """Return ``status`` as the JSON object of the ``health`` topic."""
    return {'level': status.level, 'message': status.message, 'time_s': _finite(status.time_s),
            'residual_rad': status.residual_rad, 'residual_rms_rad': status.residual_rms_rad,
            'failures': [[kind, at] for kind, at in status.failures],
            'oscillation_hz': _finite(status.oscillation_hz),
            'estimates': {name: {'value': value, 'sd': _finite(sd), 'identified': identified,
                                 'verdict': text}
                          for name, (value, sd, identified, text) in status.estimates.items()}}
