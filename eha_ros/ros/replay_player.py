"""Play a recorded run's inputs into the live ROS graph (``eha_replay --publish``).

With recorded timing (divided by a rate factor), or with ``/clock`` driven in lock-step
with the node's ``joint_states`` so that a ``use_sim_time`` node takes every input at its
recorded step and reproduces the run exactly.
"""

from concurrent.futures import ThreadPoolExecutor
import itertools
import sys
import time
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .clock_stepper import ClockStepper
from .diagnostics import CLOCK_LOCKED, CLOCK_STATE_KEY
from .message_types import message_class
from .private_node import PrivateNode
from ..recording.cdr import decode_joint_state_fields
from ..recording.run_stream import iter_run
from ..sim.replay import input_events

__all__ = ['NothingToPublish', 'publish_run']


# The lock-step player waits for each input to be acknowledged: with Fast DDS's 3 s
# heartbeat that takes 1.4 s per input on average; 2 ms makes it about 50 times faster.
_HEARTBEAT_NS = 2_000_000


class _Player:
    """The ROS side of ``--publish``: a node with the input (and /clock) publishers.

    An input topic's publisher is created at its first input, and the player waits for
    it to match a subscriber before it publishes on it.
    """

    def __init__(self, info, topics, clock):
        self._ros = PrivateNode('eha_replay', _HEARTBEAT_NS if clock else None)
        self.node = self._ros.node
        self._qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._types = {topic.role: topic.msg_type for topic in info.input_topic_table()}
        self._topics = topics
        self.inputs = {}
        self.clock = self.node.create_publisher(Clock, '/clock', self._qos) if clock else None
        self.stamp_ns = None
        self.started = False
        self._timing_status = info.node + ': timing'
        if clock:
            self.node.create_subscription(JointState, topics['joint_states'],
                                          self._on_joint_states, self._qos, raw=True)
            self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                          self._on_diagnostics, self._qos)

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

    def match(self, events):
        """Create the publishers of the roles of ``events`` not yet published; await them.

        :raises OSError: if a topic has no subscriber within the match timeout.
        """
        for role in dict.fromkeys(event[2] for event in events):
            if role not in self.inputs:
                publisher = self.node.create_publisher(
                    message_class(self._types[role]), self._topics[role], self._qos)
                self.wait(lambda: publisher.get_subscription_count() > 0, _MATCH_TIMEOUT_S,
                          f'a subscriber on {publisher.topic_name}')
                self.inputs[role] = publisher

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
# While the inputs are played with their timing, the next window is read in a thread:
# the player wakes at each input's due time and waits for the GIL up to this switch
# interval [s] (CPython's default, 5 ms, would delay an input by as much).
_TIMED_SWITCH_INTERVAL_S = 2e-4


def _play_timed(player, windows, rate):
    """Publish each input at its recorded receive time, relative to the first, / rate.

    A topic's first input waits for its publisher to match (:meth:`_Player.match`); the
    inputs after it keep their timing relative to it.
    """
    began = first = None
    for _, events in windows:
        events = sorted(events, key=lambda event: event[1])
        waited = time.monotonic_ns()
        player.match(events)
        if began is None:
            began, first = time.monotonic_ns(), events[0][1]
        else:
            began += time.monotonic_ns() - waited
        for _, time_ns, role, data in events:
            due = began + int((time_ns - first) / rate)
            while True:
                delay = due - time.monotonic_ns()
                if delay <= 0:
                    break
                time.sleep(min(delay * 1e-9, 0.05))
            player.inputs[role].publish(data)


def _origin(run, stepper):
    """Return the sim time [ns] of step 0 that gives ``run``'s recorded stamps, or None.

    None when ``run`` (a window) holds no output.
    """
    if not len(run.output_steps):
        return None
    return max(1_000_000_000, int(run.outputs['stamp_ns'][0])
               - stepper.step_time_ns(int(run.output_steps[0])))


def _play_lock_step(player, windows, stepper, origin, ack_timeout):
    """Drive /clock step by step so that every input reaches the node at its step."""
    _anchor(player, origin)
    done = steps = 0
    for run, events in windows:
        steps = run.steps
        groups = {}
        for event in events:
            groups.setdefault(event[0], []).append(event)
        for step in sorted(groups):
            done = _advance(player, stepper, origin, done, step)
            player.match(groups[step])
            for _, _, role, data in groups[step]:
                player.inputs[role].publish(data)
            for publisher in player.inputs.values():
                if not publisher.wait_for_all_acked(ack_timeout):
                    raise OSError('the node did not acknowledge the inputs of step %d' % step)
    _advance(player, stepper, origin, done, steps)


def _anchor(player, origin):
    """Anchor the node's clock lock at ``origin`` before the clock moves on.

    The node's /clock subscription keeps only the latest message: ``origin`` is repeated
    (harmless) until its /diagnostics say its clock lock started.
    """
    player.wait(lambda: player.clock.get_subscription_count() > 0, _MATCH_TIMEOUT_S,
                'a /clock subscriber')
    player.publish_clock(origin)
    player.wait(lambda: player.started, _MATCH_TIMEOUT_S, 'the node to take /clock',
                retry=lambda: player.publish_clock(origin))


def _advance(player, stepper, origin, done, step):
    """Advance /clock from step ``done`` to ``step``, awaiting each leap; return ``step``."""
    while done < step:
        done = min(step, done + _CLOCK_LEAP_STEPS)
        target = origin + stepper.step_time_ns(done)
        player.publish_clock(target)
        player.wait(lambda: player.stamp_ns is not None and player.stamp_ns >= target,
                    _STEP_TIMEOUT_S, f'the node to publish step {done}',
                    retry=lambda: player.publish_clock(target))
    return done


class NothingToPublish(ValueError):
    """The run holds no inputs."""


def _read_ahead(windows):
    """Yield ``(window, input_events(window))`` of ``windows``, reading one ahead in a thread.

    The reading of the next window overlaps the playing of this one.
    """
    with ThreadPoolExecutor(1, thread_name_prefix='read') as reading:
        def read():
            window = next(windows, None)
            return None if window is None else (window, input_events(window))
        pending = reading.submit(read)
        while True:
            item = pending.result()
            if item is None:
                return
            pending = reading.submit(read)
            yield item


def publish_run(path, rate: float = 1.0, clock: bool = False,
                ack_timeout_s: float = _STEP_TIMEOUT_S,
                window_steps: Optional[int] = None) -> str:
    """Publish the recorded inputs of the run at ``path`` into ROS; return a summary line.

    The run is read in windows of about ``window_steps`` steps (``run_stream.iter_run``;
    default: the run in one window) as it is played, so memory is bounded by a window
    whatever the run's length. Every subscriber must acknowledge the inputs within
    ``ack_timeout_s`` [s]: after the last one (recorded timing), or after each step's
    (lock-step).

    :raises RunFileError: as ``run_file.read_run``.
    :raises NothingToPublish: if the run holds no inputs.
    :raises OSError: if no subscriber matches, the node stops answering in lock-step, or
        a subscriber never acknowledges the inputs (the topics are named).
    """
    counted = _Counted(_read_ahead(iter_run(path, window_steps)))
    windows = iter(counted)
    stepper = origin = None
    for run, events in windows:  # up to the first window with inputs
        if stepper is None:
            stepper = ClockStepper(run.info.rate_hz)
            stepper.start(0)
        origin = origin or _origin(run, stepper)
        if events:
            break
    else:
        raise NothingToPublish(f'{path} holds no inputs to publish')
    player = _Player(run.info, run.topics, clock)
    ack_timeout = Duration(nanoseconds=int(ack_timeout_s * 1e9))
    played = itertools.chain([(run, events)], windows)
    switch_interval = sys.getswitchinterval()
    try:
        player.match(events)  # the first window's topics, before the clock starts
        began = time.monotonic()
        if clock:
            # The node's stamps as recorded: step 0 at the time the first output read
            # by then gives (before any input, in a sound run).
            _play_lock_step(player, played, stepper, origin or 1_000_000_000, ack_timeout)
        else:
            sys.setswitchinterval(_TIMED_SWITCH_INTERVAL_S)
            _play_timed(player, played, rate)
            unacknowledged = [publisher.topic_name for publisher in player.inputs.values()
                              if not publisher.wait_for_all_acked(ack_timeout)]
            if unacknowledged:
                raise OSError('the last inputs on %s were not acknowledged within %g s'
                              % (', '.join(unacknowledged), ack_timeout_s))
        return (f'published {counted.inputs} input(s) from {path} in '
                f'{time.monotonic() - began:.3f} s (read in {counted.windows} window(s))'
                + (f', /clock in lock-step up to step {counted.steps}' if clock else ''))
    finally:
        sys.setswitchinterval(switch_interval)
        player.close()


class _Counted:
    """The ``(window, events)`` of an iterable, counting windows and inputs as they pass."""

    def __init__(self, windows):
        self._windows = windows
        self.windows = self.inputs = self.steps = 0

    def __iter__(self):
        for run, events in self._windows:
            self.windows += 1
            self.inputs += len(events)
            self.steps = run.steps
            yield run, events
