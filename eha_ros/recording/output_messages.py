"""Encode and decode a step's output messages from the outputs table (``eha_ros.outputs``).

The node publishes, and the recorder stores, one message per output topic per published
step; :class:`StepEncoder` builds those CDR payloads from the model state as
``{role: bytes}``, and :func:`decode_output` turns one payload back into ``{quantity:
value}``. Which quantity goes into which message field comes from the table only; a
message type is handled here once (``JointState``, ``Float64``, ``Bool``). No rclpy.
"""

from typing import Callable, Dict, Sequence

from .cdr import decode_bool, decode_float64, encode_bool, encode_float64, encode_joint_state
from .run_file import decode_joint_state
from ..outputs import BOOL, FLOAT64, JOINT_STATE, OUTPUT_TOPICS, OutputTopic

__all__ = ['decode_output', 'StepEncoder']

_JOINT_FIELDS = ('position', 'velocity', 'effort')


def _encoder(topic: OutputTopic, joint_names: Sequence[str]) -> Callable:
    """Return ``encode(state, sec, nanosec) -> bytes`` for one output topic."""
    if topic.msg_type == JOINT_STATE:
        by_field = {row.field: row.attribute for row in topic.outputs}
        unknown = set(by_field) - set(_JOINT_FIELDS)
        if unknown:
            raise ValueError(f'outputs table: JointState has no field {sorted(unknown)}')
        attributes = [by_field.get(name) for name in _JOINT_FIELDS]
        names = list(joint_names)

        def encode(state, sec, nanosec):
            values = [(getattr(state, a),) if a else () for a in attributes]
            return encode_joint_state(sec, nanosec, '', names, *values)
        return encode
    (row,) = topic.outputs
    attribute = row.attribute
    if topic.msg_type == FLOAT64:
        return lambda state, sec, nanosec: encode_float64(getattr(state, attribute))
    if topic.msg_type == BOOL:
        return lambda state, sec, nanosec: encode_bool(getattr(state, attribute))
    raise ValueError(f'outputs table: no encoder for {topic.msg_type}')


class StepEncoder:
    """Encode a step's outputs: ``encoder(state, stamp_ns) -> {role: cdr bytes}``.

    :param joint_names: the ``JointState.name`` of every joint-state message.
    :param topics: the output topics (default: every one of the table).
    """

    def __init__(self, joint_names: Sequence[str],
                 topics: Sequence[OutputTopic] = OUTPUT_TOPICS) -> None:
        """Build one encoder per topic."""
        self.topics = tuple(topics)
        self._encoders = [(topic.role, _encoder(topic, joint_names)) for topic in self.topics]

    def __call__(self, state, stamp_ns: int) -> Dict[str, bytes]:
        """Return every topic's payload for ``state``, stamped ``stamp_ns`` (ROS time)."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return {role: encode(state, sec, nanosec) for role, encode in self._encoders}


def decode_output(topic: OutputTopic, data: bytes) -> Dict[str, object]:
    """Return ``{quantity: value}`` of one payload of ``topic``; a JointState adds ``stamp_ns``.

    :raises CdrDecodeError: if the payload is not such a message.
    """
    if topic.msg_type == JOINT_STATE:
        stamp_ns, *values = decode_joint_state(data)
        fields = dict(zip(_JOINT_FIELDS, values))
        decoded = {row.name: fields[row.field] for row in topic.outputs}
        decoded['stamp_ns'] = stamp_ns
        return decoded
    (row,) = topic.outputs
    if topic.msg_type == FLOAT64:
        return {row.name: decode_float64(data)}
    return {row.name: decode_bool(data)}
