"""plain_value: the simple case of apply_input, as replay holds it without apply_input."""

import math
import struct

from eha_ros.actuators import Actuators
from eha_ros.recording.cdr import encode_float64
from eha_ros.recording.input_messages import apply_input, input_topics, plain_value
import numpy as np
import pytest

PAYLOADS = [
    encode_float64(0.125), encode_float64(-3e300), encode_float64(0.0),
    encode_float64(math.nan), encode_float64(math.inf), encode_float64(-math.inf),
    b'\x00\x00\x00\x00' + struct.pack('>d', 0.5),  # big endian: decodable, not plain
    encode_float64(0.25) + bytes(4),  # DDS padding: decodable, not plain
    encode_float64(0.25)[:10],  # cut short
    b'\x00\x01\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00',  # a MultiArray
]


@pytest.mark.parametrize('data', PAYLOADS)
def test_plain_value_is_what_apply_input_writes_when_it_is_not_none(data):
    actuators = Actuators(['left', 'right', 'rudder'])
    for topic in input_topics(actuators):
        values = np.full(len(actuators), 7.0)
        result = apply_input(topic, data, actuators.index, values)
        value = plain_value(topic, data)
        if value is None:
            continue  # replay asks apply_input
        assert result.accepted == 1 and not result.rejected, topic
        assert result.actuators == (topic.actuator,)
        expected = np.full(len(actuators), 7.0)
        expected[topic.actuator] = value
        assert values.tobytes() == expected.tobytes()


def test_plain_value_covers_the_plain_finite_float64_inputs_only():
    actuators = Actuators(['eha'])
    kinds = {topic.role: topic for topic in input_topics(actuators)}
    command, joint_commands = kinds['command'], kinds['joint_commands']
    assert [plain_value(command, data) for data in PAYLOADS] == [
        0.125, -3e300, 0.0, None, None, None, None, None, None, None]
    assert all(plain_value(joint_commands, data) is None for data in PAYLOADS)
