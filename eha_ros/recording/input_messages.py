"""The node's input topics and how one input message sets the actuators' commands and loads.

One table, :func:`input_topics`, lists every input topic of a node's actuators, and one
function, :func:`apply_input`, turns a message of one of them (raw CDR, as received)
into new commands Com [rad] or loads TLD [N*m]. The node applies every message it takes
with it, and replay applies every recorded message with it, so a run replays exactly.

==============  ==========================  =========================================
topic           type                        sets
==============  ==========================  =========================================
joint_commands  sensor_msgs/JointState      ``position`` of the actuators it names
                                            (any subset; topic_based_ros2_control)
commands        std_msgs/Float64MultiArray  every actuator's command, in ``actuators``
                                            order (forward_command_controller)
joint_loads     sensor_msgs/JointState      ``effort`` = load of the actuators it names
load_torques    std_msgs/Float64MultiArray  every actuator's load, in ``actuators``
                                            order
command,        std_msgs/Float64            one actuator's command or load
load_torque                                 (``<actuator>/command`` in a node of
                                            several)
==============  ==========================  =========================================

What is rejected, and counted: an undecodable payload, a ``Float64MultiArray`` of the wrong
length, a ``JointState`` whose ``position`` (``effort``) does not give one value per name
(empty: the message carries no command), wholly; an unknown name and a NaN or infinite
value, alone: the other names and values of the same message still apply. The node refuses
a message larger than :func:`max_payload_size` before any of this. No rclpy.
"""

import difflib
import math
from typing import Dict, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from .cdr import (CdrDecodeError, decode_float64, decode_float64_multi_array_end,
                  decode_joint_state_end, is_plain_float64, plain_float64_values,
                  strict_length)
from ..model.actuators import Actuators

__all__ = ['apply_input', 'clean_payload', 'COMMAND', 'InputResult', 'InputTopic',
           'input_topics', 'LOAD', 'max_payload_size', 'plain_values']

COMMAND, LOAD = 'command', 'load'
FLOAT64 = 'std_msgs/msg/Float64'
FLOAT64_ARRAY = 'std_msgs/msg/Float64MultiArray'
JOINT_STATE = 'sensor_msgs/msg/JointState'


class InputTopic(NamedTuple):
    """One input topic.

    ``role``: its key in the recorder and the run file (the relative topic name);
    ``topic``: relative name; ``msg_type``; ``quantity``: ``command`` or ``load``;
    ``actuator``: the actuator index of a one-actuator topic, -1 for the topics of all.
    """

    role: str
    topic: str
    msg_type: str
    quantity: str
    actuator: int = -1


class InputResult(NamedTuple):
    """What a message did: ``accepted`` and ``rejected`` values, ``reason`` of a rejection.

    ``actuators``: the indices of the actuators whose value it set; ``malformed``: the
    payload is not a message of the topic's type (rejected whole); ``clean``: what a
    recorder keeps of it, :func:`clean_payload` from the same reading (None: not a
    message a strict reader decodes as the topic's type).
    """

    accepted: int
    rejected: int
    reason: str = ''
    actuators: Tuple[int, ...] = ()
    malformed: bool = False
    clean: Optional[bytes] = None


def input_topics(actuators: Actuators) -> Tuple[InputTopic, ...]:
    """Return every input topic of a node of ``actuators``, the topics of all first."""
    topics = [InputTopic('joint_commands', 'joint_commands', JOINT_STATE, COMMAND),
              InputTopic('commands', 'commands', FLOAT64_ARRAY, COMMAND),
              InputTopic('joint_loads', 'joint_loads', JOINT_STATE, LOAD),
              InputTopic('load_torques', 'load_torques', FLOAT64_ARRAY, LOAD)]
    for i in range(len(actuators)):
        for relative, quantity in (('command', COMMAND), ('load_torque', LOAD)):
            name = actuators.topic(i, relative)
            topics.append(InputTopic(name, name, FLOAT64, quantity, i))
    return tuple(topics)


# The largest input message a node takes (``max_payload_size``): a JointState of up to
# this many names per actuator (or MIN_JOINT_STATE_NAMES, whichever is more: a sender's
# joint list may hold other joints too), each name and the frame id of up to
# MAX_NAME_BYTES; a Float64MultiArray of one value per actuator with a layout of up to
# MAX_LAYOUT_DIMENSIONS dimensions. Every bound holds the CDR alignment and a serializer's
# trailing padding.
NAMES_PER_ACTUATOR = 4
MIN_JOINT_STATE_NAMES = 64
MAX_NAME_BYTES = 256
MAX_LAYOUT_DIMENSIONS = 8
_STRING = 4 + MAX_NAME_BYTES + 1 + 3  # length, bytes, NUL, alignment
_DOUBLES = 4 + 4  # count and alignment of a sequence of doubles
_PADDING = 8  # what a serializer may append (cdr.CdrReader.check_end)


def max_payload_size(topic: InputTopic, actuators: int) -> int:
    """Return the largest payload [bytes] a node of ``actuators`` actuators takes on ``topic``.

    A larger message is refused before it is decoded or recorded (the node counts it as
    ``oversized``), so that its cost does not grow with its size beyond the transport's.
    """
    if topic.msg_type == FLOAT64:
        return 4 + 8 + _PADDING
    if topic.msg_type == FLOAT64_ARRAY:
        layout = 4 + MAX_LAYOUT_DIMENSIONS * (_STRING + 8) + 4
        return 4 + layout + _DOUBLES + 8 * actuators + _PADDING
    names = max(MIN_JOINT_STATE_NAMES, NAMES_PER_ACTUATOR * actuators)
    return 4 + 8 + _STRING + 4 + names * _STRING + 3 * (_DOUBLES + 8 * names) + _PADDING


def clean_payload(msg_type: str, data: bytes) -> Optional[bytes]:
    """Return the payload a strict reader decodes as a ``msg_type`` message, or None.

    A plain little-endian ``Float64`` (``cdr.is_plain_float64``) as it is; a ``JointState``
    or ``Float64MultiArray`` without what a serializer may append after it beyond 3 bytes
    of alignment (``cdr.strict_length``: rclpy's ``serialize_message`` leaves up to 8
    bytes after an empty sequence of doubles, which ``rosbags`` refuses). The values
    decoded are the same either way; None when the payload is not such a message.
    (:func:`apply_input` finds the same, as ``InputResult.clean``, from its own reading.)
    """
    if msg_type == FLOAT64:
        return data if is_plain_float64(data) else None
    try:
        length = strict_length(data, msg_type)
    except CdrDecodeError:
        return None
    return _clean(data, length)


def _clean(data, end):
    """Return ``data`` cut at the strict length ``end`` beyond its alignment (None: None)."""
    if end is None:
        return None
    return data if len(data) - end <= 3 else bytes(data[:end])


def _not_finite(value):
    return f'{value!r} is not finite'


# The unknown names a rejection names (each cut to NAME_SHOWN characters), the others
# counted: the reason stays short and cheap whatever a message holds.
NAMES_SHOWN = 3
NAME_SHOWN = 64


def _unknown_names(unknown, index):
    """Return the reason for ``unknown`` names: the first few, with the actuator meant."""
    named = []
    for name in unknown[:NAMES_SHOWN]:
        meant = difflib.get_close_matches(name[:NAME_SHOWN], index, n=1)
        shown = repr(name) if len(name) <= NAME_SHOWN else repr(name[:NAME_SHOWN]) + '...'
        named.append(shown + (f' (did you mean {meant[0]!r}?)' if meant else ''))
    more = len(unknown) - NAMES_SHOWN
    return 'unknown actuator(s) ' + ', '.join(named) + (f' and {more} more' if more > 0 else '')


def apply_input(topic: InputTopic, data: bytes, index: Dict[str, int],
                values, explain: bool = True) -> InputResult:
    """Apply one message of ``topic`` to ``values`` (the commands or the loads, in place).

    :param index: ``{actuator name: index}`` (``Actuators.index``).
    :param values: the array (or list) of the quantity ``topic.quantity``, one per
        actuator; only accepted values are written.
    :param explain: give the ``reason`` of a rejection for unknown names in full (with
        the actuator a name was meant for: string matching, the dearest part); False
        (a caller that will not show it): only their count.
    """
    if topic.msg_type == FLOAT64:
        clean = data if is_plain_float64(data) else None
        try:
            value = decode_float64(data)
        except CdrDecodeError as error:
            return InputResult(0, 1, str(error), malformed=True)
        if not math.isfinite(value):
            return InputResult(0, 1, _not_finite(value), clean=clean)
        values[topic.actuator] = value
        return InputResult(1, 0, '', (topic.actuator,), clean=clean)
    try:
        if topic.msg_type == FLOAT64_ARRAY:
            array, end = decode_float64_multi_array_end(data)
        else:
            (_, names, position, _, effort), end = decode_joint_state_end(data)
    except CdrDecodeError as error:
        return InputResult(0, 1, str(error), malformed=True)
    clean = _clean(data, end)
    if topic.msg_type == FLOAT64_ARRAY:
        if len(array) != len(values):
            return InputResult(0, 1, f'{len(array)} values for {len(values)} actuators',
                               clean=clean)
        pairs = list(enumerate(array))
    else:
        given = position if topic.quantity == COMMAND else effort
        if len(given) != len(names) or not names:
            field = 'position' if topic.quantity == COMMAND else 'effort'
            return InputResult(0, 1, f'{len(given)} {field} values for {len(names)} names',
                               clean=clean)
        pairs = [(index[name], value) for name, value in zip(names, given) if name in index]
        if len(pairs) < len(names):
            unknown = [name for name in names if name not in index]
            written = _write(pairs, values)
            reason = (_unknown_names(unknown, index) if explain
                      else f'{len(unknown)} unknown actuator name(s)')
            return InputResult(len(written), len(names) - len(written), reason, written,
                               clean=clean)
    written = _write(pairs, values)
    if len(written) < len(pairs):
        bad = next(value for _, value in pairs if not math.isfinite(value))
        return InputResult(len(written), len(pairs) - len(written), _not_finite(bad), written,
                           clean=clean)
    return InputResult(len(written), 0, '', written, clean=clean)


def plain_values(topic: InputTopic, payloads: Sequence[bytes]) -> Tuple[np.ndarray, np.ndarray]:
    """Return ``(plain, values)``: which of ``topic``'s messages are the simple case, and how.

    The simple case: a plain (``cdr.is_plain_float64``), finite ``Float64`` on a
    one-actuator topic, which ``apply_input`` writes to ``topic.actuator`` and accepts.
    For the others (``plain`` False, ``values`` 0.0) ask ``apply_input``.
    """
    if topic.msg_type != FLOAT64:
        return np.zeros(len(payloads), np.bool_), np.zeros(len(payloads))
    plain, values = plain_float64_values(payloads)
    plain &= np.isfinite(values)
    values[~plain] = 0.0
    return plain, values


def _write(pairs, values):
    """Write the finite ``(index, value)`` pairs into ``values``; return their indices."""
    written = []
    for i, value in pairs:
        if math.isfinite(value):
            values[i] = value
            written.append(i)
    return tuple(written)
