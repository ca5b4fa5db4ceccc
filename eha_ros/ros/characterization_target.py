"""The acceptance test's live target: any node speaking the emulator's topics over ROS.

The node takes ``command`` and ``load_torque`` (``std_msgs/Float64``, RELIABLE) and
publishes ``joint_states`` (``sensor_msgs/JointState``: position, velocity, effort), as
``eha_node`` or a real actuator's driver does. Given a ``joint``, the target drives that
one actuator of a node of several through ``joint_commands`` and ``joint_loads``
(``JointState`` naming it: position the command, effort the load) and reads its state in
``joint_states`` by name; no per-actuator topic is needed. The joint must be one of the
node's ``actuators`` (its parameter, read through the node's parameter service), or of
the names in its ``joint_states`` for a node without that parameter: else
:class:`UnknownJoint`. Two ways to drive it:

- **sim time** (the node runs with ``use_sim_time:=true``): this target owns ``/clock``
  and advances it in lock-step. Before each run of steps with the same inputs it
  publishes the inputs, waits until the node acknowledged them, then advances the clock
  (at most 200 steps at a time) and waits for the ``joint_states`` stamped with the last
  step. Every sample lands on its step, so the run is deterministic: against
  ``eha_node`` it reproduces the offline model exactly.
- **real time**: the inputs are published on this process's clock every ``dt`` (a loop
  that sleeps to each send time, then takes the ``joint_states`` received itself: an
  executor spun between sends cost most of a core) and the ``joint_states`` are
  interpolated at each sample's send time plus ``dt``; the timing
  achieved (late sends, gaps in ``joint_states``) is reported, and whether the run kept
  its timing (:func:`timing_kept`): a machine that stalls the sender for tenths of a
  second makes figures of its stalls, not of the actuator.
"""

import difflib
import math
import time
from typing import Optional, Sequence

import numpy as np
from rcl_interfaces.srv import GetParameters
from rclpy.duration import Duration
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .clock_stepper import ClockStepper
from .private_node import PrivateNode
from .spin_until import spin_until
from ..sim.characterization_target import Record

__all__ = ['LiveTarget', 'TargetUnavailable', 'timing_kept', 'UnknownJoint']

# The node name the graph gives an endpoint discovered before its node's own graph entry.
_UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
# Acknowledgements in lock-step: Fast DDS's 3 s heartbeat would make each one slow.
_HEARTBEAT_NS = 500_000
_CLOCK_LEAP_STEPS = 200
_ORIGIN_NS = 1_000_000_000
# A real-time run keeps its timing when at most this share of its samples are sent more
# than 1 ms late and none more than this [ms] late. Runs on this project's 2-core machine
# send about 1 % late, the worst 6 ms; a run starved by the host sends 66 % late, the
# worst 658 ms, and measures a 5.7 deg/s no-load rate for about 290. The shortest hold of a
# procedure is 0.25 s, a rate window 20 ms.
LATE_SHARE_KEPT = 0.05
LATE_MAX_KEPT_MS = 50.0


class TargetUnavailable(OSError):
    """The node is missing or stopped answering; the message says which topic."""


class UnknownJoint(ValueError):
    """The joint asked for is not an actuator of the node; the message names its actuators."""

    def __init__(self, joint: str, node: str, names: Sequence[str]) -> None:
        """Say that ``joint`` is not among ``names``, those of ``node``, and what it may mean."""
        meant = difflib.get_close_matches(joint, names, n=1)
        super().__init__(f'{joint!r} is not an actuator of {node} ({", ".join(names)})'
                         + (f'; did you mean {meant[0]!r}?' if meant else ''))


def _topic(namespace, name):
    namespace = namespace.strip('/')
    return f'/{namespace}/{name}' if namespace else name


def _node_of(info):
    """Return the fully qualified name of the node of a graph endpoint (``TopicEndpointInfo``)."""
    return f'{info.node_namespace.rstrip("/")}/{info.node_name}'


def timing_kept(counters: dict, sim_time: bool) -> bool:
    """Return whether a run with these ``counters`` kept its timing (sim time: always).

    In real time: at most ``LATE_SHARE_KEPT`` of the samples sent more than 1 ms late
    (``late_sends``), none more than ``LATE_MAX_KEPT_MS`` late (``send_late_max_ms``).
    """
    return sim_time or (counters['late_sends'] <= LATE_SHARE_KEPT * counters['samples']
                        and counters['send_late_max_ms'] <= LATE_MAX_KEPT_MS)


class LiveTarget:
    """Drive a node over ROS; ``play`` as ``ModelTarget.play``.

    :param namespace: the node's namespace ('' for relative topics in this one's).
    :param dt: the sample period [s]; under sim time it must be a whole number of the
        node's steps and of nanoseconds.
    :param sim_time: drive ``/clock`` in lock-step (the node runs with use_sim_time).
    :param timeout_s: how long to wait for the node to appear and for each answer.
    :param joint: the actuator to drive through ``joint_commands`` and ``joint_loads`` and
        read in ``joint_states`` by name (default: ``command`` and ``load_torque``, and
        the first joint of ``joint_states``).
    :raises TargetUnavailable: if no node subscribes to the inputs or publishes
        ``joint_states`` within ``timeout_s``.
    :raises UnknownJoint: if ``joint`` is not an actuator of the node.
    """

    def __init__(self, namespace: str = '', dt: float = 1.0e-3, sim_time: bool = True,
                 timeout_s: float = 10.0, joint: Optional[str] = None) -> None:
        """Create the ROS node, wait for the actuator's node, and (sim time) anchor /clock."""
        self.dt = float(dt)
        self.dt_ns = round(self.dt * 1e9)
        self.sim_time = sim_time
        self.timeout_s = timeout_s
        self.joint = joint
        # The input topic of each role: one Float64 each, or one JointState naming the joint.
        inputs = (('command', 'command'), ('load_torque', 'load_torque')) if joint is None \
            else (('command', 'joint_commands'), ('load_torque', 'joint_loads'))
        self.topics = {role: _topic(namespace, name)
                       for role, name in (*inputs, ('joint_states', 'joint_states'))}
        self.description = (f'live node on {self.topics["joint_states"]}, '
                            + ('' if joint is None else
                               f'joint {joint} (inputs {self.topics["command"]}, '
                               f'{self.topics["load_torque"]}), ')
                            + f'{"sim time, /clock in lock-step" if sim_time else "real time"}'
                            f', dt = {self.dt:g} s')
        self._ros = PrivateNode('eha_characterize', _HEARTBEAT_NS)
        self.node = self._ros.node
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        message_type = Float64 if joint is None else JointState
        self.inputs = {role: self.node.create_publisher(message_type, self.topics[role], qos)
                       for role in ('command', 'load_torque')}
        self._joint_messages = {role: JointState(name=[joint]) for role in self.inputs} \
            if joint is not None else {}
        self.clock = self.node.create_publisher(Clock, '/clock', qos) if sim_time else None
        self.samples = {}
        self.latest_ns = None
        self._other_names = None  # the names of a joint_states without the joint, if one came
        self._joint_states = self.node.create_subscription(
            JointState, self.topics['joint_states'], self._on_joint_states,
            QoSProfile(depth=1000))
        self.held = {'command': None, 'load_torque': None}
        self.counters = {'samples': 0, 'clock_advances': 0, 'late_sends': 0,
                         'send_late_max_ms': 0.0, 'joint_states': 0,
                         'joint_states_gap_max_ms': 0.0}
        self._started_wall = time.monotonic()
        try:
            for role, publisher in self.inputs.items():
                self._wait(lambda p=publisher: p.get_subscription_count() > 0,
                           f'a node subscribing to {self.topics[role]} (is it running?)')
            self._wait(lambda: self.node.count_publishers(self.topics['joint_states']) > 0,
                       f'a node publishing {self.topics["joint_states"]}')
            if joint is not None:
                self._check_joint()
            self._publish_inputs(0.0, 0.0)
            if sim_time:
                self._wait(lambda: self.clock.get_subscription_count() > 0,
                           'a /clock subscriber (start the node with use_sim_time:=true)')
                self._anchor()
            else:
                self._wait(self._first_sample, f'a message on {self.topics["joint_states"]}')
                self._next_send = time.monotonic()
        except BaseException:
            self.close()
            raise

    # -- ROS plumbing -------------------------------------------------------------------

    def _check_joint(self):
        """Refuse a joint that is not an actuator of the node publishing ``joint_states``.

        Each publishing node's ``actuators`` parameter is read through its parameter
        service; a node that has no such parameter (not an ``eha_node``), or no parameter
        service within the timeout, is judged by the names of its first ``joint_states``
        instead (:meth:`_first_sample`).
        """
        nodes = []

        def named():
            infos = self.node.get_publishers_info_by_topic(self.topics['joint_states'])
            nodes[:] = sorted({_node_of(info) for info in infos})
            return bool(infos) and all(info.node_name != _UNKNOWN_NODE_NAME for info in infos)
        self._wait(named, f'the name of the node publishing {self.topics["joint_states"]}')
        known = {}
        for node in nodes:
            actuators = self._actuators_of(node)
            if actuators is not None:
                if self.joint in actuators:
                    return
                known[node] = actuators
        if known:
            node, actuators = next(iter(known.items()))
            raise UnknownJoint(self.joint, node, actuators)

    def _actuators_of(self, node):
        """Return ``node``'s ``actuators`` parameter, or None if it has none or no service.

        The request is sent again each second: a response sent before the node has
        discovered this client's reader is lost.
        """
        client = self.node.create_client(GetParameters, f'{node}/get_parameters')
        try:
            try:
                self._wait(client.service_is_ready, f'the parameter service of {node}')
            except TargetUnavailable:
                return None
            request = GetParameters.Request(names=['actuators'])
            futures = [client.call_async(request)]
            spin_until(self._ros.executor, lambda: any(f.done() for f in futures),
                       self.timeout_s, f'the actuators parameter of {node}',
                       retry=lambda: futures.append(client.call_async(request)),
                       retry_period_s=1.0, error=TargetUnavailable)
            values = next(f for f in futures if f.done()).result().values
            actuators = parameter_value_to_python(values[0]) if values else None
            return list(actuators) if isinstance(actuators, list) else None
        finally:
            self.node.destroy_client(client)

    def _first_sample(self):
        """Return whether a sample of the joint came; raise if only other joints did."""
        if self.latest_ns is None and self._other_names is not None:
            raise UnknownJoint(self.joint, f'the node on {self.topics["joint_states"]}',
                               self._other_names)
        return self.latest_ns is not None

    def _on_joint_states(self, message):
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        index = 0
        if self.joint is not None:
            if self.joint not in message.name:
                self._other_names = list(message.name)
                return
            index = list(message.name).index(self.joint)
        if len(message.position) <= index:
            return
        velocity = message.velocity[index] if len(message.velocity) > index else math.nan
        effort = message.effort[index] if len(message.effort) > index else math.nan
        if self.latest_ns is not None:
            gap = (stamp - self.latest_ns) * 1e-6
            self.counters['joint_states_gap_max_ms'] = max(
                self.counters['joint_states_gap_max_ms'], gap)
        self.samples[stamp] = (message.position[index], velocity, effort)
        self.latest_ns = stamp if self.latest_ns is None else max(self.latest_ns, stamp)
        self.counters['joint_states'] += 1

    def _take_joint_states(self):
        """Handle the ``joint_states`` received, taken here (the executor is not spinning)."""
        subscription = self._joint_states
        with subscription.handle:
            take = subscription.handle.take_message
            while (taken := take(subscription.msg_type, False)) is not None:
                self._on_joint_states(taken[0])

    def _wait(self, condition, what, retry=None, timeout_s=None):
        self._ros.spin_until(condition, self.timeout_s if timeout_s is None else timeout_s,
                             what, retry=retry, error=TargetUnavailable)

    def _input_message(self, role, value):
        """Return the message that sets ``role`` to ``value``: a Float64, or the joint's.

        The joint's two ``JointState`` messages are built once and refilled (``publish``
        serializes at once): half the cost of a new one, each sample of a real-time run.
        """
        if self.joint is None:
            return Float64(data=value)
        message = self._joint_messages[role]
        if role == 'command':
            message.position = [value]
        else:
            message.effort = [value]
        return message

    def _publish_inputs(self, command, load, acknowledge=True):
        published = []
        for role, value in (('command', command), ('load_torque', load)):
            if self.held[role] != value:
                self.inputs[role].publish(self._input_message(role, float(value)))
                self.held[role] = value
                published.append(self.inputs[role])
        if acknowledge:
            for publisher in published:
                if not publisher.wait_for_all_acked(Duration(seconds=self.timeout_s)):
                    raise TargetUnavailable(
                        f'the node did not acknowledge {publisher.topic_name}')

    def _publish_clock(self, time_ns):
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(time_ns, 1_000_000_000)
        self.clock.publish(message)

    def _anchor(self):
        """Advance /clock one step at a time from the origin until the node publishes."""
        clock_ns = [_ORIGIN_NS]
        self._publish_clock(clock_ns[0])

        def advance():
            clock_ns[0] += self.dt_ns
            self._publish_clock(clock_ns[0])

        self._wait(self._first_sample,
                   f'a message on {self.topics["joint_states"]} as /clock advances',
                   retry=advance)
        self._wait(lambda: self.latest_ns >= clock_ns[0], 'the node to catch up with /clock')
        self.stepper = ClockStepper(1.0 / self.dt)
        self.stepper.start(self.latest_ns)
        self.steps = 0

    # -- the target interface -----------------------------------------------------------

    def timing(self) -> dict:
        """Return what the run achieved: wall time, samples, late sends, gaps, kept."""
        wall = time.monotonic() - self._started_wall
        return {**self.counters, 'wall_s': wall, 'mode': 'sim time' if self.sim_time
                else 'real time',
                'samples_per_s': self.counters['samples'] / wall if wall > 0 else 0.0,
                'timing_kept': timing_kept(self.counters, self.sim_time)}

    def play(self, command_rad: np.ndarray, load_nm: np.ndarray) -> Record:
        """Play the input samples (one per ``dt``); return the node's state after each."""
        command_rad = np.asarray(command_rad, dtype=float)
        load_nm = np.asarray(load_nm, dtype=float)
        if self.sim_time:
            record = self._play_lock_step(command_rad, load_nm)
        else:
            record = self._play_real_time(command_rad, load_nm)
        self.counters['samples'] += len(command_rad)
        return record

    def _play_lock_step(self, command, load):
        n = len(command)
        first_step = self.steps
        change = np.nonzero((np.diff(command) != 0.0) | (np.diff(load) != 0.0))[0] + 1
        starts = np.concatenate([[0], change, [n]]).astype(int)
        for begin, end in zip(starts[:-1].tolist(), starts[1:].tolist()):
            self._publish_inputs(float(command[begin]), float(load[begin]))
            done = begin
            while done < end:
                done = min(end, done + _CLOCK_LEAP_STEPS)
                target = self.stepper.step_time_ns(first_step + done)
                self._publish_clock(target)
                self.counters['clock_advances'] += 1
                self._wait(lambda t=target: self.latest_ns is not None and self.latest_ns >= t,
                           f'{self.topics["joint_states"]} of the step at /clock '
                           f'{target * 1e-9:.6f} s', retry=lambda t=target: self._publish_clock(t))
        self.steps = first_step + n
        angle, velocity, effort = np.empty(n), np.empty(n), np.empty(n)
        for k in range(n):
            stamp = self.stepper.step_time_ns(first_step + k + 1)
            sample = self.samples.pop(stamp, None)
            if sample is None:
                raise TargetUnavailable(
                    f'no {self.topics["joint_states"]} stamped {stamp * 1e-9:.6f} s: the node '
                    'must publish every step (publish_divider 1) at the period dt')
            angle[k], velocity[k], effort[k] = sample
        return Record(angle, velocity, effort)

    def _play_real_time(self, command, load):
        n = len(command)
        sent_ns = np.empty(n, dtype=np.int64)
        clock = self.node.get_clock()
        for k in range(n):
            delay = self._next_send - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            late_ms = (time.monotonic() - self._next_send) * 1e3
            if late_ms > 1.0:
                self.counters['late_sends'] += 1
            self.counters['send_late_max_ms'] = max(self.counters['send_late_max_ms'], late_ms)
            self._publish_inputs(float(command[k]), float(load[k]), acknowledge=False)
            sent_ns[k] = clock.now().nanoseconds
            self._next_send += self.dt
            self._take_joint_states()
        wanted = int(sent_ns[-1]) + 2 * self.dt_ns
        self._wait(lambda: self.latest_ns is not None and self.latest_ns >= wanted,
                   f'{self.topics["joint_states"]} after the last sample')
        stamps = np.array(sorted(self.samples), dtype=np.int64)
        values = np.array([self.samples[s] for s in stamps])
        at = sent_ns + self.dt_ns
        angle = np.interp(at, stamps, values[:, 0])
        velocity = np.interp(at, stamps, values[:, 1])
        effort = np.interp(at, stamps, values[:, 2])
        # Keep only what the next segment can still need.
        for stamp in stamps[stamps < sent_ns[-1] - 10 * self.dt_ns]:
            del self.samples[int(stamp)]
        return Record(angle, velocity, effort)

    def close(self) -> None:
        """Destroy the ROS node and context."""
        self._ros.close()
