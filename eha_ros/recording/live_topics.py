"""What ``eha_live`` serves of a running node: its topics, their schemas, a rate limit.

:func:`live_topics` lists the topics of a node of given actuators that the live view
serves to the Foxglove app, each with the full ``ros2msg`` definition of its type
(``ros_types.message_definition``, the schema rosbag2 stores too), so that the app
decodes the raw CDR payloads itself: the node's ``joint_states`` and
``actuator_states`` (every output of every actuator), with ``per_actuator`` each
actuator's own output topics (``output_messages.node_output_topics``), ``/diagnostics``
and the node's input topics (``input_messages.input_topics``: what the commands were).
Names are resolved in the node's namespace as a run file names them
(``run_format.run_topics``). :class:`RateLimit` passes at most a given number of
messages per second of one topic. No rclpy, no foxglove-sdk.
"""

from typing import NamedTuple, Optional, Tuple

from .input_messages import input_topics
from .output_messages import node_output_topics
from .ros_types import message_definition
from .run_format import run_topics
from ..model.actuators import Actuators

__all__ = ['DIAGNOSTICS', 'live_topics', 'LiveTopic', 'RateLimit']

# The run file's role of /diagnostics.
DIAGNOSTICS = 'diagnostics'


class LiveTopic(NamedTuple):
    """One served topic.

    ``name``: the absolute ROS topic name, also the Foxglove channel's topic;
    ``msg_type``: ``pkg/msg/Type``; ``schema``: its full ``ros2msg`` definition;
    ``output``: a topic the node publishes (False: an input topic, which another
    process publishes); ``role``: its run-file role.
    """

    name: str
    msg_type: str
    schema: str
    output: bool
    role: str


def live_topics(node: str, actuators: Actuators, per_actuator: bool) -> Tuple[LiveTopic, ...]:
    """Return the topics served for the node ``node`` (fully qualified) of ``actuators``.

    The outputs first, in the node's order, then ``/diagnostics``, then the inputs.
    ``per_actuator``: serve each actuator's own output topics too (a node publishes them
    with its ``per_actuator_topics`` parameter).

    :raises MessageDefinitionNotFoundError: a message type's ``.msg`` is not installed.
    """
    outputs = node_output_topics(actuators, per_actuator)
    inputs = input_topics(actuators)
    names = run_topics(node, output_topics=outputs, inputs=inputs)
    roles = ([(topic.role, True) for topic in outputs] + [(DIAGNOSTICS, True)]
             + [(topic.role, False) for topic in inputs])
    return tuple(LiveTopic(names[role][0], names[role][1], message_definition(names[role][1]),
                           output, role)
                 for role, output in roles)


class RateLimit:
    """Pass at most ``max_rate_hz`` messages a second of one topic (0: every message).

    By the times given (receive times [ns]): the first message passes, and each next one
    is due ``1 / max_rate_hz`` after the due time of the last that passed, so a 1 kHz
    topic limited to 100 Hz passes every tenth message whatever its jitter; after a gap
    longer than the interval the schedule restarts at the message that ends it (no burst).
    """

    def __init__(self, max_rate_hz: float) -> None:
        """Keep the interval between two passed messages [ns]."""
        if not max_rate_hz >= 0.0:
            raise ValueError(f'max_rate_hz must be >= 0 (got {max_rate_hz!r})')
        self.interval_ns = round(1e9 / max_rate_hz) if max_rate_hz else 0
        self._due_ns: Optional[int] = None

    def passes(self, time_ns: int) -> bool:
        """Return True for a message received at ``time_ns`` [ns] that goes on (counted)."""
        if self._due_ns is not None and time_ns < self._due_ns:
            return False
        late = self._due_ns is None or time_ns >= self._due_ns + self.interval_ns
        self._due_ns = (time_ns if late else self._due_ns) + self.interval_ns
        return True
