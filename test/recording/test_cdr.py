"""eha_ros.recording.cdr against rclpy's and rosbags' CDR (de)serializers."""

import struct

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from eha_ros.recording import cdr
from mcap_readers import plain
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, MultiArrayDimension

ROSBAGS = get_typestore(Stores.ROS2_JAZZY)

# Byte values stay below 128: rosbags decodes ROS 2 byte (octet) arrays as int8.
PARAMETER_VALUES = [
    None, True, False, -3, 2**40, 2.5, 'sv_gain', b'\x01\x7f', [b'\x07'], [True, False],
    [1, -2, 3], [0.5, 1.5, 2.5], ['a', 'bc', ''], [],
]


def assert_exact_payload(ours, message):
    """Check ``ours`` decodes to ``message`` everywhere and is rclpy's bytes, unpadded."""
    assert ours[:4] == b'\x00\x01\x00\x00'
    assert deserialize_message(ours, type(message)) == message
    # rclpy's payload is the same bytes, except that its padding may be uninitialised and
    # that it can carry extra bytes at the end (96 for the ParameterEvent below).
    reference = serialize_message(message)
    assert len(reference) >= len(ours)
    differing = [i for i in range(len(ours)) if ours[i] != reference[i]]
    assert all(ours[i] == 0 for i in differing), differing
    # rosbags' strict reader accepts at most 3 trailing bytes; ours must parse to its end.
    type_name = message.__class__.__module__.split('.')[0] + '/msg/' + type(message).__name__
    decoded = ROSBAGS.deserialize_cdr(ours, type_name)
    assert ROSBAGS.serialize_cdr(decoded, type_name) == ours
    assert plain(decoded) == plain_rclpy(message)


def plain_rclpy(message):
    """Turn an rclpy message into the dicts/lists form of mcap_readers.plain."""
    if hasattr(message, 'get_fields_and_field_types'):
        return {name: plain_rclpy(getattr(message, name))
                for name in message.get_fields_and_field_types()}
    if isinstance(message, (list, tuple)):
        return [plain_rclpy(item) for item in message]
    return plain(message)


def joint_state(sec, nanosec, frame_id, names, positions, velocities, efforts):
    message = JointState(name=names, position=positions, velocity=velocities, effort=efforts)
    message.header.stamp.sec = sec
    message.header.stamp.nanosec = nanosec
    message.header.frame_id = frame_id
    return message


@pytest.mark.parametrize('value', [0.0, -1.25, 1e300, float('inf')])
def test_float64(value):
    data = cdr.encode_float64(value)
    assert len(data) == 12
    assert_exact_payload(data, Float64(data=value))
    assert cdr.decode_float64(data) == value


@pytest.mark.parametrize('value', [True, False])
def test_bool(value):
    data = cdr.encode_bool(value)
    assert len(data) == 5
    assert_exact_payload(data, Bool(data=value))
    assert cdr.decode_bool(data) is value


def test_decoders_accept_dds_padding_and_big_endian():
    assert cdr.decode_float64(serialize_message(Float64(data=3.5))) == 3.5
    assert cdr.decode_bool(serialize_message(Bool(data=True))) is True
    assert cdr.decode_float64(b'\x00\x00\x00\x00' + struct.pack('>d', 2.0)) == 2.0


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00\x00', b'\x01\x07\x00\x00' + bytes(8)])
def test_decode_rejects_short_or_foreign_payloads(data):
    with pytest.raises(cdr.CdrDecodeError):
        cdr.decode_float64(data)


@pytest.mark.parametrize('names, positions, velocities, efforts, length', [
    (['tab'], [0.0125], [-0.5], [12.0], 84),
    (['left_tab', 'right_tab'], [0.1, -0.1], [0.0, 0.0], [1.0, 2.0], 132),
    (['tab'], [], [0.25], [], 64),
    ([], [], [], [], 44),
])
def test_joint_state(names, positions, velocities, efforts, length):
    data = cdr.encode_joint_state(1700000000, 123456789, 'tab_hinge', names, positions,
                                  velocities, efforts)
    assert len(data) == length
    assert_exact_payload(data, joint_state(1700000000, 123456789, 'tab_hinge', names,
                                           positions, velocities, efforts))


def test_joint_state_unicode_frame_and_names():
    data = cdr.encode_joint_state(-1, 5, 'Ruder\u00e4', ['\u03b4_tab'], [1.0], [], [])
    assert_exact_payload(data, joint_state(-1, 5, 'Ruder\u00e4', ['\u03b4_tab'], [1.0], [], []))


def test_imu_odometry_and_clock():
    imu = Imu()
    imu.header.stamp.sec, imu.header.stamp.nanosec = 12, 345
    imu.header.frame_id = 'base_link'
    o, w, a = imu.orientation, imu.angular_velocity, imu.linear_acceleration
    o.x, o.y, o.z, o.w = 0.1, -0.2, 0.3, 0.9
    w.x, w.y, w.z = 1.5, -2.5, 3.5
    a.x, a.y, a.z = 0.25, -9.81, 1e-300
    assert_exact_payload(cdr.encode_imu(12, 345, 'base_link', (0.1, -0.2, 0.3, 0.9),
                                        (1.5, -2.5, 3.5), (0.25, -9.81, 1e-300)), imu)
    odometry = Odometry()
    odometry.header.stamp.sec, odometry.header.stamp.nanosec = 7, 999999999
    odometry.header.frame_id, odometry.child_frame_id = 'odom', 'base_link_x'
    p = odometry.pose.pose
    p.position.x, p.position.y, p.position.z = 1.0, -2.0, 3.0
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = 0.5, 0.5, -0.5, 0.5
    t = odometry.twist.twist
    t.linear.x, t.linear.y, t.linear.z = 230.0, -1.0, 2.0
    t.angular.x, t.angular.y, t.angular.z = 0.01, -0.02, 0.03
    assert_exact_payload(cdr.encode_odometry(7, 999999999, 'odom', 'base_link_x',
                                             (1.0, -2.0, 3.0), (0.5, 0.5, -0.5, 0.5),
                                             (230.0, -1.0, 2.0), (0.01, -0.02, 0.03)),
                         odometry)
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 2, 1000000
    assert_exact_payload(cdr.encode_time(2, 1000000), clock)


@pytest.mark.parametrize('label, values', [('a,bc,def', [1.0, -2.0, 3.5]), ('x', []),
                                           (None, [0.5])])
def test_float64_multi_array_with_a_labelled_dimension(label, values):
    message = Float64MultiArray(data=values)
    if label is not None:
        message.layout.dim = [MultiArrayDimension(label=label, size=len(values),
                                                  stride=len(values))]
    data = cdr.encode_float64_multi_array(values, label)
    assert_exact_payload(data, message)
    assert cdr.decode_float64_multi_array(data, strict=True) == tuple(values)


def test_diagnostic_array():
    statuses = [
        (0, 'eha_emulator: actuator', 'OK', 'left_tab',
         [('motor_speed_rad_s', '12.5'), ('pressure_bar', '80.1')]),
        {'level': 2, 'name': 'eha_emulator: servo valve', 'message': 'spool stuck',
         'values': {'fault': 'sv_jam'}},
        (1, 'eha_emulator: timing', 'late ticks', '', ()),
    ]
    data = cdr.encode_diagnostic_array(42, 7, statuses, frame_id='base')
    expected = DiagnosticArray(status=[
        DiagnosticStatus(level=b'\x00', name='eha_emulator: actuator', message='OK',
                         hardware_id='left_tab',
                         values=[KeyValue(key='motor_speed_rad_s', value='12.5'),
                                 KeyValue(key='pressure_bar', value='80.1')]),
        DiagnosticStatus(level=b'\x02', name='eha_emulator: servo valve',
                         message='spool stuck', values=[KeyValue(key='fault', value='sv_jam')]),
        DiagnosticStatus(level=b'\x01', name='eha_emulator: timing', message='late ticks'),
    ])
    expected.header.stamp.sec = 42
    expected.header.stamp.nanosec = 7
    expected.header.frame_id = 'base'
    assert_exact_payload(data, expected)
    assert_exact_payload(cdr.encode_diagnostic_array(0, 0, []), DiagnosticArray())


def parameter_value(value):
    """Build the rclpy ParameterValue an rclpy node would publish for ``value``."""
    kind = cdr.parameter_type(value)
    message = ParameterValue(type=kind)
    field = {
        ParameterType.PARAMETER_BOOL: 'bool_value',
        ParameterType.PARAMETER_INTEGER: 'integer_value',
        ParameterType.PARAMETER_DOUBLE: 'double_value',
        ParameterType.PARAMETER_STRING: 'string_value',
        ParameterType.PARAMETER_BOOL_ARRAY: 'bool_array_value',
        ParameterType.PARAMETER_INTEGER_ARRAY: 'integer_array_value',
        ParameterType.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
        ParameterType.PARAMETER_STRING_ARRAY: 'string_array_value',
    }.get(kind)
    if field is not None:
        setattr(message, field, value)
    elif kind == ParameterType.PARAMETER_BYTE_ARRAY:
        octets = b''.join(value) if isinstance(value, list) else value
        message.byte_array_value = [bytes([octet]) for octet in octets]
    return message


def test_parameter_types_follow_rclpy():
    from rclpy.parameter import Parameter as RclpyParameter
    for value in PARAMETER_VALUES:
        if isinstance(value, bytes):
            continue  # rclpy takes only lists of 1-byte bytes for BYTE_ARRAY
        rclpy_type = RclpyParameter.Type.from_parameter_value(value)
        assert cdr.parameter_type(value) == rclpy_type.value, value
    with pytest.raises(TypeError):
        cdr.parameter_type({'not': 'a parameter'})
    with pytest.raises(TypeError):
        cdr.parameter_type([1, 'mixed'])


def test_parameter_event():
    new = [('p%02d' % i, value) for i, value in enumerate(PARAMETER_VALUES)]
    changed = [('sv_gain', 0.004), ('use_sim_time', True)]
    deleted = [('old', None)]
    data = cdr.encode_parameter_event(1700000001, 999999999, '/left_tab/eha_emulator', new,
                                      changed, deleted)
    expected = ParameterEvent(
        node='/left_tab/eha_emulator',
        new_parameters=[Parameter(name=n, value=parameter_value(v)) for n, v in new],
        changed_parameters=[Parameter(name=n, value=parameter_value(v)) for n, v in changed],
        deleted_parameters=[Parameter(name=n, value=parameter_value(v)) for n, v in deleted])
    expected.stamp.sec = 1700000001
    expected.stamp.nanosec = 999999999
    assert_exact_payload(data, expected)
    assert_exact_payload(cdr.encode_parameter_event(0, 0, '/n'), ParameterEvent(node='/n'))


def _joined(payloads):
    offsets = [0]
    for payload in payloads:
        offsets.append(offsets[-1] + len(payload))
    return b''.join(payloads), np.array(offsets, dtype=np.int64)


def test_joint_states_of_one_layout_decode_at_once_as_one_by_one():
    payloads = [cdr.encode_joint_state(k, 10 * k, '', ['left', 'right'], [0.1 * k, -k],
                                       [], [1e-3 * k, 2.0 ** -k]) for k in range(50)]
    stamp_ns, names, *fields = cdr.decode_joint_states(*_joined(payloads))
    assert names == ('left', 'right') and stamp_ns.dtype == np.int64
    for k, payload in enumerate(payloads):
        stamp, _, *one = cdr.decode_joint_state_fields(payload)
        assert stamp_ns[k] == stamp == k * 1_000_000_000 + 10 * k
        for field, values in zip(fields, one):
            assert field[k].tolist() == list(values)
    assert fields[1].shape == (50, 0)


@pytest.mark.parametrize('shift', [1, 2, 3, 4])
@pytest.mark.parametrize('padding', [b'', b'\x00', b'\x00\x00\x00\x07'])
def test_joint_states_decode_at_any_offset_and_with_trailing_bytes(shift, padding):
    # In a chunk's payload buffer a topic's first message starts anywhere; a sender may
    # leave padding after the last field (a payload length not a multiple of 4).
    payloads = [cdr.encode_joint_state(k, k, 'f', ['a'], [k / 3], [-k / 7], [k / 11]) + padding
                for k in range(20)]
    data, offsets = _joined(payloads)
    stamp_ns, names, *fields = cdr.decode_joint_states(b'\xff' * shift + data, offsets + shift)
    assert names == ('a',)
    assert stamp_ns.tolist() == [k * 1_000_000_001 for k in range(20)]
    assert [field[:, 0].tolist() for field in fields] == [
        [k / 3 for k in range(20)], [-k / 7 for k in range(20)], [k / 11 for k in range(20)]]
    # One byte outside the stamp and the values differs: not one layout.
    for at in [0, 3, 12, len(payloads[0]) - len(padding) - 9, len(payloads[0]) - 1]:
        if at >= len(payloads[0]) - len(padding) - 8 and at < len(payloads[0]) - len(padding):
            continue  # the last value's bytes
        changed = list(payloads)
        changed[7] = changed[7][:at] + bytes([changed[7][at] ^ 1]) + changed[7][at + 1:]
        data, offsets = _joined(changed)
        assert cdr.decode_joint_states(b'\xff' * shift + data, offsets + shift) is None, at


def test_joint_states_of_other_layouts_are_left_to_the_one_by_one_decoder():
    same_length = [cdr.encode_joint_state(0, 0, '', ['ab'], [1.0], [], []),
                   cdr.encode_joint_state(0, 0, '', ['cd'], [1.0], [], [])]
    other_length = [same_length[0], cdr.encode_joint_state(0, 0, '', ['abc'], [1.0], [], [])]
    assert cdr.decode_joint_states(*_joined(same_length)) is None  # another name
    assert cdr.decode_joint_states(*_joined(other_length)) is None
    assert cdr.decode_joint_states(b'', np.zeros(1, dtype=np.int64)) is None
    with pytest.raises(cdr.CdrDecodeError):
        cdr.decode_joint_states(*_joined([b'\x00\x01\x00\x00\x01'] * 2))


@pytest.mark.parametrize('values', [[], [0.25], [1.0, -2.5, 3e300], list(range(17))])
@pytest.mark.parametrize('dims', [[], [('actuators', 3, 3)], [('rows', 2, 6), ('cols', 3, 3)]])
def test_float64_multi_array_decodes_what_rclpy_encodes(values, dims):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    message = Float64MultiArray(data=[float(v) for v in values])
    message.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                          for label, size, stride in dims]
    message.layout.data_offset = 5
    data = serialize_message(message)
    assert cdr.decode_float64_multi_array(data) == tuple(float(v) for v in values)
    if not dims:  # our encoder's exact payload, strictly, with DDS padding
        ours = cdr.encode_float64_multi_array(values)
        message.layout.data_offset = 0
        assert deserialize_message(ours, Float64MultiArray) == message
        assert cdr.decode_float64_multi_array(ours + bytes(3), strict=True) == tuple(
            float(v) for v in values)


@pytest.mark.parametrize('data', [
    cdr.encode_float64_multi_array([1.0, 2.0])[:-1],  # a value cut short
    cdr.encode_float64_multi_array([])[:-1],  # the count cut short
    cdr.encode_float64_multi_array([])[:12] + struct.pack('<I', 2 ** 32 - 1),  # count > size
    b'\x00\x00\x00\x00' + cdr.encode_float64_multi_array([1.0])[4:],  # big-endian header
])
def test_float64_multi_array_refuses_short_or_foreign_payloads(data):
    with pytest.raises(cdr.CdrDecodeError):
        cdr.decode_float64_multi_array(data)


def test_float64_multi_array_strict_refuses_bytes_after_the_message():
    data = cdr.encode_float64_multi_array([1.0]) + bytes(4)
    assert cdr.decode_float64_multi_array(data) == (1.0,)
    with pytest.raises(cdr.CdrDecodeError, match='after the message'):
        cdr.decode_float64_multi_array(data, strict=True)
    # An empty data sequence: 4 bytes more are the alignment rmw_fastrtps counts after it.
    empty = cdr.encode_float64_multi_array([])
    assert cdr.decode_float64_multi_array(empty + bytes(4), strict=True) == ()
    with pytest.raises(cdr.CdrDecodeError, match='after the message'):
        cdr.decode_float64_multi_array(empty + bytes(5), strict=True)


def _rclpy_messages():
    from std_msgs.msg import Float64MultiArray
    return [
        JointState(name=['eha'], position=[1.0]),
        JointState(name=['a', 'bb'], position=[1.0, 2.0]),
        JointState(name=['eha'], effort=[-3.0]),
        JointState(name=['eha'], position=[1.0], velocity=[2.0]),
        JointState(name=['eha'], position=[1.0], velocity=[2.0], effort=[3.0]),
        JointState(),
        Float64MultiArray(data=[1.0, 2.0]),
        Float64MultiArray(),
    ]


@pytest.mark.parametrize('index', range(8))
def test_strict_decoding_takes_what_rclpy_serializes(index):
    """The rclpy serializer may append up to 8 bytes: strict decoding takes the message."""
    message = _rclpy_messages()[index]
    msg_type = type(message).__module__.split('.')[0] + '/msg/' + type(message).__name__
    data = serialize_message(message)
    length = cdr.strict_length(data, msg_type)
    assert len(data) - 8 <= length <= len(data)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    read = typestore.deserialize_cdr(data[:length], msg_type)  # rosbags: <= 3 bytes after
    if msg_type.endswith('JointState'):
        fields = cdr.decode_joint_state_fields(data, strict=True)
        assert fields[1] == tuple(read.name) == tuple(message.name)
        for got, field in zip(fields[2:], ('position', 'velocity', 'effort')):
            assert got == tuple(getattr(read, field)) == tuple(getattr(message, field))
    else:
        values = cdr.decode_float64_multi_array(data, strict=True)
        assert values == tuple(read.data) == tuple(message.data)
    with pytest.raises(cdr.CdrDecodeError, match='after the message'):
        cdr.strict_length(data[:length] + bytes(12), msg_type)
