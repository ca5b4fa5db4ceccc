"""Encode and decode a step's output messages from the outputs table (``eha_ros.outputs``).

The node publishes one message per output topic per published step.
:func:`node_output_topics` lists a node's output topics: ``joint_states`` and
``actuator_states`` for all its actuators, then (``per_actuator_topics``) each
actuator's own topics of the table; :func:`run_output_topics` those a run file records
(the first two: they carry every output of every actuator, and the per-actuator topics
are views of them). :class:`FleetEncoder` builds their CDR payloads from the actuators'
state arrays (the node's, and ``eha_sim --mcap``'s) as ``{role: bytes}``;
:func:`decode_output` turns one payload back into ``{output key: value}``
(``outputs.output_key``). Which quantity goes into which message field comes from the
table only; a message type is handled here once (``JointState``, ``Float64``, ``Bool``).
No rclpy.
"""

from typing import Dict, Sequence, Tuple

import numba
import numpy as np

from .cdr import (CdrDecodeError, decode_bool, decode_float64, decode_joint_state_fields,
                  decode_joint_states, encode_bool, encode_float64, joint_state_template)
from .mcap_messages import TopicMessages
from ..model.actuators import Actuators
from ..model.fleet import state_source, StateSource
from ..model.layout import new_arrays
from ..model.outputs import (ACTUATOR_STATES, BOOL, FLOAT64, INTERNAL_OUTPUTS, JOINT_OUTPUTS,
                             JOINT_STATE, JOINT_STATES, output_key, OUTPUT_TOPICS, OutputTopic)

__all__ = ['decode_output', 'decode_outputs', 'FleetEncoder', 'node_output_topics',
           'run_output_topics']

_JOINT_FIELDS = ('position', 'velocity', 'effort')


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


# How a value goes into the payloads (column 1 of FleetEncoder's places).
_DOUBLE, _FLAG_DOUBLE, _BOOL_DOUBLE, _BOOL_BYTE, _MEASURED_DOUBLE = range(5)


class FleetEncoder:
    """Encode a step's outputs of every actuator: ``encoder(state, stamp_ns) -> {role: cdr}``.

    ``state`` is ``(floats, flags)``, the state arrays of ``model.fleet``
    (``ActuatorFleet.state_arrays``, or arrays written by ``fleet.write_state``). The
    payloads of every topic are laid out once, at construction, in one buffer (each
    message's doubles 8-aligned), and a call writes the stamps and every value in place
    in one compiled pass (``_write_step``) and cuts the buffer into the messages: the
    same bytes as ``cdr.encode_joint_state``, ``encode_float64`` and ``encode_bool`` of
    the values.
    """

    def __init__(self, actuators: Actuators, topics: Sequence[OutputTopic]) -> None:
        """Lay out the payloads of ``topics`` (``node_output_topics``) in one buffer."""
        self.topics = tuple(topics)
        self._bounds = []  # (role, first byte, end)
        places = []  # (slot, how, row, actuator, measured row, faulted row)
        stamps = []  # the uint32 word of each JointState's stamp.sec
        templates = bytearray()
        for topic in self.topics:
            start = len(templates) + (4 - len(templates)) % 8  # 4 mod 8: doubles 8-aligned
            templates += bytes(start - len(templates))
            payload, fields = self._template(topic, actuators)
            for offset, values in fields:
                for j, (attribute, i) in enumerate(values):
                    source = state_source(attribute)
                    how = _how(topic.msg_type, source.kind)
                    # a Bool's one byte, or a double's index in the buffer as float64
                    slot = (start + offset if how == _BOOL_BYTE
                            else (start + offset + 8 * j) // 8)
                    places.append((slot, how, source.row, i, source.measured_row,
                                   source.faulted_row))
            if topic.msg_type == JOINT_STATE:
                stamps.append((start + 4) // 4)
            templates += payload
            self._bounds.append((topic.role, start, len(templates)))
        templates += bytes(-len(templates) % 8)
        self._octets = np.frombuffer(bytes(templates), np.uint8).copy()
        self._doubles = self._octets.view(np.float64)
        self._words = self._octets.view(np.uint32)
        self._places = np.array(places, dtype=np.int64).reshape(-1, 6)
        self._stamps = np.array(stamps, dtype=np.int64)
        # One encoding now compiles ``_write_step`` (or loads it from numba's cache), so
        # that the first step of a real-time loop does not.
        self(new_arrays(len(actuators)), 0)

    @staticmethod
    def _template(topic, actuators):
        """Return a topic's payload to fill and ``[(offset, [(attribute, actuator)])]``."""
        n = len(actuators)
        if topic.role == ACTUATOR_STATES:  # actuator by actuator, as named
            values = [(row.attribute, i) for i in range(n) for row in topic.outputs]
            names = [f'{name}/{row.name}' for name in actuators.names for row in topic.outputs]
            payload, fields = joint_state_template(names, (len(values), 0, 0))
            return payload, [(fields[0][0], values)]
        i = actuators.index.get(topic.actuator, 0) if topic.actuator else None
        joints = range(n) if i is None else [i]
        if topic.msg_type == JOINT_STATE:
            by_field = {row.field: row.attribute for row in topic.outputs}
            attributes = [by_field[name] for name in _JOINT_FIELDS if name in by_field]
            payload, fields = joint_state_template(
                [actuators.names[j] for j in joints],
                [len(joints) if name in by_field else 0 for name in _JOINT_FIELDS])
            return payload, [(offset, [(attribute, j) for j in joints])
                             for (offset, _), attribute in zip(fields, attributes)]
        (row,) = topic.outputs
        payload = encode_float64(0.0) if topic.msg_type == FLOAT64 else encode_bool(False)
        return payload, [(4, [(row.attribute, i or 0)])]

    def __call__(self, state: Tuple[np.ndarray, np.ndarray], stamp_ns: int) -> Dict[str, bytes]:
        """Return every topic's payload for ``state``, stamped ``stamp_ns`` [ns] (ROS time).

        :raises ValueError: a stamp whose seconds do not fit the message's int32.
        """
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        if not -2 ** 31 <= sec < 2 ** 31:
            raise ValueError(f'stamp: {stamp_ns} ns is out of the int32 seconds of a header')
        floats, flags = state
        _write_step(self._doubles, self._octets, self._words, floats, flags, self._places,
                    self._stamps, sec & 0xFFFFFFFF, nanosec)
        data = self._octets.tobytes()
        return {role: data[start:end] for role, start, end in self._bounds}


def _how(msg_type, kind):
    """Return how a state array of ``kind`` (``StateSource``) goes into ``msg_type``."""
    if msg_type == BOOL:
        return _BOOL_BYTE
    return {StateSource.FLOAT: _DOUBLE, StateSource.FLAG: _FLAG_DOUBLE,
            StateSource.BOOL: _BOOL_DOUBLE, StateSource.MEASURED: _MEASURED_DOUBLE}[kind]


@numba.njit(cache=True)
def _write_step(doubles, octets, words, floats, flags, places, stamps, sec,
                nanosec):  # pragma: no cover (compiled)
    """Write every place's value and every stamp into the payload buffer (its 3 views)."""
    for k in range(places.shape[0]):
        slot, how, row, i = places[k, 0], places[k, 1], places[k, 2], places[k, 3]
        if how == _DOUBLE:
            doubles[slot] = floats[row, i]
        elif how == _MEASURED_DOUBLE:
            doubles[slot] = floats[places[k, 4], i] if flags[places[k, 5], i] else floats[row, i]
        elif how == _FLAG_DOUBLE:
            doubles[slot] = flags[row, i]
        elif how == _BOOL_DOUBLE:
            doubles[slot] = 1.0 if flags[row, i] else 0.0
        else:
            octets[slot] = 1 if flags[row, i] else 0
    for k in range(stamps.shape[0]):
        words[stamps[k]] = sec
        words[stamps[k] + 1] = nanosec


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
