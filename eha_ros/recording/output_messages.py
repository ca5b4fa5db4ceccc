"""Encode and decode a step's output messages from the outputs table (``eha_ros.outputs``).

The node publishes one message per output topic per published step.
:func:`node_output_topics` lists a node's output topics: ``joint_states`` and
``actuator_states`` for all its actuators, then (``per_actuator_topics``) each
actuator's own topics of the table; :func:`run_output_topics` those a run file records
(the first two: they carry every output of every actuator, and the per-actuator topics
are views of them). :class:`FleetEncoder` builds their CDR payloads
from the actuators' state arrays, :class:`StepEncoder` the one-actuator topics from one
model state (``eha_sim --mcap``), both as ``{role: bytes}``; :func:`decode_output` turns
one payload back into ``{output key: value}`` (``outputs.output_key``). Which quantity
goes into which message field comes from the table only; a message type is handled here
once (``JointState``, ``Float64``, ``Bool``). No rclpy.
"""

from typing import Callable, Dict, Sequence, Tuple

import numpy as np

from .cdr import (CdrDecodeError, decode_bool, decode_float64, decode_joint_state_fields,
                  decode_joint_states, encode_bool, encode_float64, encode_joint_state,
                  JointStateTemplate)
from .mcap_messages import TopicMessages
from ..actuators import Actuators
from ..outputs import (ACTUATOR_STATES, BOOL, FLOAT64, INTERNAL_OUTPUTS, JOINT_OUTPUTS,
                       JOINT_STATE, JOINT_STATES, output_key, OUTPUT_TOPICS, OutputTopic)

__all__ = ['decode_output', 'decode_outputs', 'FleetEncoder', 'node_output_topics',
           'run_output_topics', 'StepEncoder']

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


def node_output_topics(actuators: Actuators, per_actuator: bool) -> Tuple[OutputTopic, ...]:
    """Return the output topics of a node of ``actuators``, in step-table order.

    ``joint_states`` and ``actuator_states`` (every actuator), then, if ``per_actuator``,
    each actuator's topics of the table (named as ``Actuators.topic`` says; a node's only
    actuator has its ``joint_states`` in the first topic already).
    """
    topics = [OutputTopic(JOINT_STATES, JOINT_STATES, JOINT_STATE, JOINT_OUTPUTS),
              OutputTopic(ACTUATOR_STATES, ACTUATOR_STATES, JOINT_STATE, INTERNAL_OUTPUTS)]
    if per_actuator:
        for i in range(len(actuators)):
            for topic in OUTPUT_TOPICS:
                if topic.topic == JOINT_STATES and not actuators.prefixed:
                    continue
                topics.append(OutputTopic(actuators.topic(i, topic.role),
                                          actuators.topic(i, topic.topic), topic.msg_type,
                                          topic.outputs, actuators.label(i)))
    return tuple(topics)


def run_output_topics(actuators: Actuators) -> Tuple[OutputTopic, ...]:
    """Return the output topics a run of ``actuators`` records (those of every actuator).

    Every output of every actuator in two messages per step: the per-actuator topics
    repeat their values, and recording them would multiply the messages (and the 16 bytes
    of index each message costs) by up to 4.5 for one actuator.
    """
    return node_output_topics(actuators, False)


class FleetEncoder:
    """Encode a step's outputs of every actuator: ``encoder(fleet, stamp_ns) -> {role: cdr}``.

    ``fleet`` is anything with the state arrays of ``model.fleet`` (one element per
    actuator, named as ``ActuatorState``'s attributes).
    """

    def __init__(self, actuators: Actuators, topics: Sequence[OutputTopic]) -> None:
        """Build one encoder per topic of ``topics`` (``node_output_topics``)."""
        self.topics = tuple(topics)
        self._names = list(actuators.names)
        self._internal_names = [f'{name}/{row.name}' for name in actuators.names
                                for row in INTERNAL_OUTPUTS]
        self._encoders = [(topic.role, self._encoder(topic, actuators)) for topic in topics]

    def _encoder(self, topic, actuators):
        n = len(actuators)
        if topic.role == ACTUATOR_STATES:
            attributes = [row.attribute for row in topic.outputs]
            template = JointStateTemplate(self._internal_names, (n * len(attributes), 0, 0))
            values = np.empty((n, len(attributes)))  # actuator by actuator, as named

            def encode(fleet, sec, nanosec):
                for column, attribute in enumerate(attributes):
                    values[:, column] = getattr(fleet, attribute)
                return template.encode(sec, nanosec, values.ravel(), None, None)
            return encode
        i = actuators.index.get(topic.actuator, 0) if topic.actuator else None
        if topic.msg_type == JOINT_STATE:
            by_field = {row.field: row.attribute for row in topic.outputs}
            attributes = [by_field.get(name) for name in _JOINT_FIELDS]
            names = self._names if i is None else [actuators.names[i]]
            pick = slice(None) if i is None else slice(i, i + 1)
            template = JointStateTemplate(names, [len(names) if a else 0 for a in attributes])

            def encode(fleet, sec, nanosec):
                return template.encode(sec, nanosec, *(
                    getattr(fleet, a)[pick] if a else None for a in attributes))
            return encode
        (row,) = topic.outputs
        attribute, i = row.attribute, i or 0
        if topic.msg_type == FLOAT64:
            return lambda fleet, sec, nanosec: encode_float64(getattr(fleet, attribute)[i])
        return lambda fleet, sec, nanosec: encode_bool(bool(getattr(fleet, attribute)[i]))

    def __call__(self, fleet, stamp_ns: int) -> Dict[str, bytes]:
        """Return every topic's payload for the state of ``fleet``, stamped ``stamp_ns``."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return {role: encode(fleet, sec, nanosec) for role, encode in self._encoders}


def _joint_state_keys(topic: OutputTopic, names: Sequence[str], prefixed: bool) -> list:
    """Return ``[(output key, field number, joint index)]`` of a ``JointState`` of ``topic``.

    ``actuator_states``: entry j, named ``<actuator>/<quantity>``, in ``position``;
    another ``JointState``: each row's field, one value per joint (named by actuator).
    """
    if topic.role == ACTUATOR_STATES:
        keys = []
        for j, name in enumerate(names):
            actuator, _, quantity = name.rpartition('/')
            keys.append((output_key(actuator if prefixed else '', quantity), 0, j))
        return keys
    return [(output_key(name if prefixed else '', row.name), _JOINT_FIELDS.index(row.field), j)
            for row in topic.outputs for j, name in enumerate(names)]


def _check_sizes(topic: OutputTopic, names: Sequence[str], sizes: Sequence[int]) -> None:
    """Refuse a ``JointState`` whose fields of ``topic``'s rows are not one value per name."""
    fields = [0] if topic.role == ACTUATOR_STATES else [
        _JOINT_FIELDS.index(row.field) for row in topic.outputs]
    for number in fields:
        if sizes[number] != len(names):
            raise CdrDecodeError(f'JointState: {len(names)} names but {sizes[number]} '
                                 f'{_JOINT_FIELDS[number]} values')


def decode_output(topic: OutputTopic, data: bytes, prefixed: bool = False) -> Dict[str, object]:
    """Return ``{output key: value}`` of one payload of ``topic``; a JointState adds ``stamp_ns``.

    :param prefixed: the run has several actuators: keys carry the actuator's name
        (``outputs.output_key``), as the messages' names say.
    :raises CdrDecodeError: if the payload is not such a message.
    """
    if topic.msg_type == JOINT_STATE:
        stamp_ns, names, *values = decode_joint_state_fields(data)
        _check_sizes(topic, names, [len(v) for v in values])
        decoded = {key: values[number][j]
                   for key, number, j in _joint_state_keys(topic, names, prefixed)}
        decoded['stamp_ns'] = stamp_ns
        return decoded
    (row,) = topic.outputs
    key = output_key(topic.actuator, row.name)
    if topic.msg_type == FLOAT64:
        return {key: decode_float64(data)}
    return {key: decode_bool(data)}


def decode_outputs(topic: OutputTopic, messages: TopicMessages,
                   prefixed: bool = False) -> Dict[str, np.ndarray]:
    """Return ``{output key: array}`` of every message of ``messages`` (``decode_output``).

    JointState messages of one layout (a node's) are decoded at once by numpy
    (``cdr.decode_joint_states``); others one by one. Keys as ``decode_output``'s, with
    ``stamp_ns`` (int64) for a JointState; values float64 (flags 0.0/1.0 as floats, or
    bool from a ``Bool`` topic). Empty when there is no message.
    """
    columns = decode_joint_states(messages.payloads, messages.offsets) \
        if topic.msg_type == JOINT_STATE else None
    if columns is not None:
        stamp_ns, names, *values = columns
        _check_sizes(topic, names, [v.shape[1] for v in values])
        decoded = {key: values[number][:, j]
                   for key, number, j in _joint_state_keys(topic, names, prefixed)}
        decoded['stamp_ns'] = stamp_ns
        return decoded
    rows = [decode_output(topic, data, prefixed) for _, data in messages]
    if not rows:
        return {}
    return {key: np.array([row[key] for row in rows],
                          dtype=np.int64 if key == 'stamp_ns' else None)
            for key in rows[0]}
