"""Play a recorded run's inputs into the live ROS graph (``eha_replay --publish``).

With recorded timing (divided by a rate factor), or with ``/clock`` driven in lock-step
with the node's ``joint_states`` so that a ``use_sim_time`` node takes every input at its
recorded step and reproduces the run exactly.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .clock_stepper import ClockStepper
from .diagnostics import CLOCK_LOCKED, CLOCK_STATE_KEY
from .node import message_class
from .private_node import PrivateNode
from ..recording.cdr import decode_joint_state_fields
from ..recording.replay import input_events
from ..recording.run_file import Run

__all__ = ['NothingToPublish', 'publish_run']


# The lock-step player waits for each input to be acknowledged: with Fast DDS's 3 s
# heartbeat that took 1.4 s per input on average; 2 ms makes it about 50 times faster.
_HEARTBEAT_NS = 2_000_000


class _Player:
    """The ROS side of ``--publish``: a node with the input (and /clock) publishers."""

    def __init__(self, run, clock):
        self._ros = PrivateNode('eha_replay', _HEARTBEAT_NS if clock else None)
        self.node = self._ros.node
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        types = {topic.role: topic.msg_type for topic in run.info.input_topic_table()}
        self.inputs = {role: self.node.create_publisher(
            message_class(types[role]), run.topics[role], qos)
            for role, stream in run.inputs.items() if stream.data}
        self.clock = self.node.create_publisher(Clock, '/clock', qos) if clock else None
        self.stamp_ns = None
        self.started = False
        self._timing_status = run.info.node + ': timing'
        if clock:
            self.node.create_subscription(JointState, run.topics['joint_states'],
                                          self._on_joint_states, qos, raw=True)
            self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                          self._on_diagnostics, qos)

    def _on_diagnostics(self, message):
        """Note the node's clock lock anchored: its ``clock_state`` is ``locked``."""
        for status in message.status:
            if status.name == self._timing_status and any(
                    value.key == CLOCK_STATE_KEY and value.value == CLOCK_LOCKED
                    for value in status.values):
                self.started = True

    def _on_joint_states(self, data):
        self.stamp_ns = decode_joint_state_fields(data)[0]

    def wait(self, condition, timeout_s, what, retry=None):
        """Spin until ``condition()``; call ``retry()`` every 0.1 s; fail after timeout.

        :raises OSError: past ``timeout_s``.
        """
        self._ros.spin_until(condition, timeout_s, what, retry=retry, spin_s=0.01,
                             error=OSError)

    def publish_clock(self, time_ns):
        sec, nanosec = divmod(time_ns, 1_000_000_000)
        message = Clock()
        message.clock.sec, message.clock.nanosec = sec, nanosec
        self.clock.publish(message)

    def close(self):
        self._ros.close()


_MATCH_TIMEOUT_S = 30.0
_STEP_TIMEOUT_S = 10.0
# Steps per /clock advance in lock-step: below the node's catch-up limit (1 s of steps).
_CLOCK_LEAP_STEPS = 200


def _play_timed(player, events, rate):
    """Publish each input at its recorded receive time, relative to the first, / rate."""
    events = sorted(events, key=lambda event: event[1])
    began = time.monotonic_ns()
    first = events[0][1]
    for _, time_ns, role, data in events:
        due = began + int((time_ns - first) / rate)
        while True:
            delay = due - time.monotonic_ns()
            if delay <= 0:
                break
            time.sleep(min(delay * 1e-9, 0.05))
        player.inputs[role].publish(data)


def _play_lock_step(player, run, events, ack_timeout):
    """Drive /clock step by step so that every input reaches the node at its step."""
    stepper = ClockStepper(run.info.rate_hz)
    stepper.start(0)
    origin = 1_000_000_000
    if len(run.output_steps):
        origin = max(origin, int(run.outputs['stamp_ns'][0])
                     - stepper.step_time_ns(int(run.output_steps[0])))
    player.wait(lambda: player.clock.get_subscription_count() > 0, _MATCH_TIMEOUT_S,
                'a /clock subscriber')
    # Anchor the node at ``origin`` (repeating the same reading is harmless) until its
    # /diagnostics say its clock lock started: a /clock subscription keeps only the
    # latest message, so the anchor must have been taken before the clock moves on.
    player.publish_clock(origin)
    player.wait(lambda: player.started, _MATCH_TIMEOUT_S, 'the node to take /clock',
                retry=lambda: player.publish_clock(origin))

    def advance(step):
        target = origin + stepper.step_time_ns(step)
        player.publish_clock(target)
        player.wait(lambda: player.stamp_ns is not None and player.stamp_ns >= target,
                    _STEP_TIMEOUT_S, f'the node to publish step {step}',
                    retry=lambda: player.publish_clock(target))

    done = 0
    groups = {}
    for event in events:
        groups.setdefault(event[0], []).append(event)
    for step in sorted(groups) + [run.steps]:
        while done < step:
            done = min(step, done + _CLOCK_LEAP_STEPS)
            advance(done)
        for _, _, role, data in groups.pop(step, ()):
            player.inputs[role].publish(data)
        for publisher in player.inputs.values():
            if not publisher.wait_for_all_acked(ack_timeout):
                raise OSError('the node did not acknowledge the inputs of step %d' % step)


class NothingToPublish(ValueError):
    """The run holds no inputs."""


def publish_run(run: Run, rate: float = 1.0, clock: bool = False,
                ack_timeout_s: float = _STEP_TIMEOUT_S) -> str:
    """Publish the recorded inputs of ``run`` into ROS; return a one-line summary.

    Every subscriber must acknowledge the inputs within ``ack_timeout_s`` [s]: after the
    last one (recorded timing), or after each step's (lock-step).

    :raises NothingToPublish: if the run holds no inputs.
    :raises OSError: if no subscriber matches, the node stops answering in lock-step, or
        a subscriber never acknowledges the inputs (the topics are named).
    """
    events = input_events(run)
    if not events:
        raise NothingToPublish(f'{run.path} holds no inputs to publish')
    player = _Player(run, clock)
    ack_timeout = Duration(nanoseconds=int(ack_timeout_s * 1e9))
    try:
        for publisher in player.inputs.values():
            player.wait(lambda: publisher.get_subscription_count() > 0, _MATCH_TIMEOUT_S,
                        f'a subscriber on {publisher.topic_name}')
        began = time.monotonic()
        if clock:
            _play_lock_step(player, run, events, ack_timeout)
        else:
            _play_timed(player, events, rate)
            unacknowledged = [publisher.topic_name for publisher in player.inputs.values()
                              if not publisher.wait_for_all_acked(ack_timeout)]
            if unacknowledged:
                raise OSError('the last inputs on %s were not acknowledged within %g s'
                              % (', '.join(unacknowledged), ack_timeout_s))
        return (f'published {len(events)} input(s) from {run.path} in '
                f'{time.monotonic() - began:.3f} s'
                + (f', /clock in lock-step up to step {run.steps}' if clock else ''))
    finally:
        player.close()
