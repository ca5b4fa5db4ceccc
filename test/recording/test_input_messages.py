"""plain_values: the simple case of apply_input, as replay holds it without apply_input."""

import math
import struct

from eha_ros.model.actuators import Actuators
from eha_ros.recording.cdr import encode_float64, is_plain_float64, plain_float64_values
from eha_ros.recording.input_messages import apply_input, input_topics, plain_values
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


def test_plain_float64_values_is_is_plain_float64_of_each_with_its_value():
    plain, values = plain_float64_values(PAYLOADS)
    assert plain.tolist() == [is_plain_float64(data) for data in PAYLOADS]
    assert plain.tolist() == [True] * 6 + [False] * 4
    expected = [struct.unpack_from('<d', data, 4)[0] if is_plain_float64(data) else 0.0
                for data in PAYLOADS]
    assert values.tobytes() == np.array(expected).tobytes()
    assert [len(a) for a in plain_float64_values([])] == [0, 0]


@pytest.mark.parametrize('data', PAYLOADS)
def test_plain_values_is_what_apply_input_writes_where_plain(data):
    actuators = Actuators(['left', 'right', 'rudder'])
    for topic in input_topics(actuators):
        plain, found = plain_values(topic, [data])
        values = np.full(len(actuators), 7.0)
        result = apply_input(topic, data, actuators.index, values)
        if not plain[0]:
            assert found[0] == 0.0
            continue  # replay asks apply_input
        assert result.accepted == 1 and not result.rejected, topic
        assert result.actuators == (topic.actuator,)
        expected = np.full(len(actuators), 7.0)
        expected[topic.actuator] = found[0]
        assert values.tobytes() == expected.tobytes()


def test_plain_values_covers_the_plain_finite_float64_inputs_only():
    actuators = Actuators(['eha'])
    kinds = {topic.role: topic for topic in input_topics(actuators)}
    plain, values = plain_values(kinds['command'], PAYLOADS)
    assert plain.tolist() == [True] * 3 + [False] * 7
    assert values.tolist() == [0.125, -3e300, 0.0] + [0.0] * 7
    for role in ('joint_commands', 'commands', 'joint_loads', 'load_torques'):
        plain, values = plain_values(kinds[role], PAYLOADS)
        assert not plain.any() and not values.any(), role
    assert [len(a) for a in plain_values(kinds['load_torque'], [])] == [0, 0]


@pytest.mark.parametrize('count', [1, 7, 64])
def test_the_size_bound_holds_the_largest_message_of_the_stated_rules_and_no_more(count):
    """Serialized by rclpy: the largest JointState and Float64MultiArray the rules allow."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
    from eha_ros.recording import input_messages as im
    actuators = Actuators([f'a{i}' for i in range(count)])
    topics = {topic.role: topic for topic in input_topics(actuators)}
    names = max(im.MIN_JOINT_STATE_NAMES, im.NAMES_PER_ACTUATOR * count)
    name = 'n' * im.MAX_NAME_BYTES
    largest = JointState(name=[name] * names, position=[1.0] * names,
                         velocity=[1.0] * names, effort=[1.0] * names)
    largest.header.frame_id = name
    bound = im.max_payload_size(topics['joint_commands'], count)
    assert len(serialize_message(largest)) <= bound
    largest.name.append(name)
    largest.position.append(1.0)
    assert len(serialize_message(largest)) > bound
    dims = [MultiArrayDimension(label=name, size=1, stride=1)] * im.MAX_LAYOUT_DIMENSIONS
    array = Float64MultiArray(data=[1.0] * count)
    array.layout.dim = dims
    bound = im.max_payload_size(topics['commands'], count)
    assert len(serialize_message(array)) <= bound
    array.data = [1.0] * (count + 4)
    assert len(serialize_message(array)) > bound
    single = topics[actuators.topic(0, 'command')]
    assert len(serialize_message(Float64(data=1.0))) <= im.max_payload_size(single, count)


def test_a_rejection_names_a_few_unknown_names_shortened_and_counts_the_rest():
    from sensor_msgs.msg import JointState
    from rclpy.serialization import serialize_message
    topic = input_topics(Actuators(['rudder']))[0]  # joint_commands
    names = ['ruder'] + ['x' * 300] * 9 + ['rudder']
    data = serialize_message(JointState(name=names, position=[0.1] * len(names)))
    commands = np.zeros(1)
    result = apply_input(topic, data, {'rudder': 0}, commands)
    assert (result.accepted, result.rejected) == (1, 10) and commands[0] == 0.1
    assert result.reason == ("unknown actuator(s) 'ruder' (did you mean 'rudder'?), "
                             f"'{'x' * 64}'..., '{'x' * 64}'... and 7 more")


def test_a_joint_state_whose_name_is_not_utf8_is_malformed_not_an_exception():
    """A sender's raw bytes: a name of invalid UTF-8 is refused as the payload it is."""
    import struct
    from sensor_msgs.msg import JointState
    from rclpy.serialization import serialize_message
    topic = input_topics(Actuators(['eha']))[0]  # joint_commands
    data = bytearray(serialize_message(JointState(name=['abc'], position=[0.1])))
    at = bytes(data).index(b'abc\x00')
    assert struct.unpack_from('<I', data, at - 4)[0] == 4  # the name's length, NUL included
    data[at:at + 3] = b'\xff\xfe\xfd'
    commands = np.zeros(1)
    result = apply_input(topic, bytes(data), {'eha': 0}, commands)
    assert result.malformed and (result.accepted, result.rejected) == (0, 1)
    assert 'UTF-8' in result.reason and result.clean is None and commands[0] == 0.0
