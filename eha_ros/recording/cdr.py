"""The CDR codec of the messages eha_ros publishes and records, the run file's step table's too.

The payloads are what a ROS 2 (Fast DDS) publisher puts on the wire: the XCDR1
encapsulation header ``00 01 00 00`` (little endian, no options) followed by the
plain CDR body, where every primitive is aligned to its own size (8 for 64-bit
values) counted from the start of the body. Unlike
``rclpy.serialization.serialize_message``, which can leave up to 8 uninitialised
padding bytes at the end, these functions return exactly the serialized bytes, so
strict readers such as ``rosbags`` accept them.

No rclpy import: the module is plain :mod:`struct` with precompiled ``Struct``
objects, fast enough to record several messages per 1 kHz tick, and numpy (with one
compiled check) to decode a recorded topic's messages at once. The step table's layout
is described in docs/run_file.md.
"""

from numbers import Integral, Real
import struct
from typing import List, Sequence, Tuple

import numba
import numpy as np

__all__ = [
    'CdrDecodeError',
    'CdrReader',
    'joint_state_template',
    'PARAMETER_NOT_SET',
    'PARAMETER_BOOL',
    'PARAMETER_INTEGER',
    'PARAMETER_DOUBLE',
    'PARAMETER_STRING',
    'PARAMETER_BYTE_ARRAY',
    'PARAMETER_BOOL_ARRAY',
    'PARAMETER_INTEGER_ARRAY',
    'PARAMETER_DOUBLE_ARRAY',
    'PARAMETER_STRING_ARRAY',
    'decode_bool',
    'decode_clock',
    'decode_float64',
    'decode_float64_multi_array',
    'decode_float64_multi_array_end',
    'decode_joint_state_end',
    'decode_joint_state_fields',
    'decode_joint_states',
    'decode_parameter_event',
    'decode_step_table',
    'decode_uint8_multi_array',
    'encode_bool',
    'encode_diagnostic_array',
    'encode_float64',
    'encode_float64_multi_array',
    'encode_imu',
    'encode_joint_state',
    'encode_odometry',
    'encode_parameter_event',
    'encode_step_table',
    'encode_time',
    'encode_uint8_multi_array',
    'is_plain_float64',
    'plain_float64_values',
    'parameter_type',
    'STEP_COLUMNS',
    'step_table_rows',
    'strict_length',
]

# rcl_interfaces/msg/ParameterType constants.
PARAMETER_NOT_SET = 0
PARAMETER_BOOL = 1
PARAMETER_INTEGER = 2
PARAMETER_DOUBLE = 3
PARAMETER_STRING = 4
PARAMETER_BYTE_ARRAY = 5
PARAMETER_BOOL_ARRAY = 6
PARAMETER_INTEGER_ARRAY = 7
PARAMETER_DOUBLE_ARRAY = 8
PARAMETER_STRING_ARRAY = 9

_HEADER_LE = b'\x00\x01\x00\x00'
# Encapsulation identifiers (first two header bytes) the decoders accept.
_CDR_LE_ID = b'\x00\x01'
_CDR_BE_ID = b'\x00\x00'
_ZEROS = bytes(8)
# A little-endian MultiArray payload's first 8 bytes when its layout has no dimensions.
_EMPTY_LAYOUT = _HEADER_LE + bytes(4)

_U32 = struct.Struct('<I')
_U8 = struct.Struct('<B')
_I32 = struct.Struct('<i')
_I64 = struct.Struct('<q')
_BOOL_BODY = struct.Struct('<?')
_TIME = struct.Struct('<iI')
_TIME_BE = struct.Struct('>iI')
_FLOAT64_MESSAGE = struct.Struct('<4sd')
_BOOL_MESSAGE = struct.Struct('<4s?')
_FLOAT64_LE = struct.Struct('<d')
_FLOAT64_BE = struct.Struct('>d')

# Precompiled packers for runs of n float64 / int64 values, built on first use.
_DOUBLE_RUNS = {}
_INT64_RUNS = {}


class CdrDecodeError(ValueError):
    """A CDR payload is too short or has an unsupported encapsulation header."""


def _double_run(count):
    packer = _DOUBLE_RUNS.get(count)
    if packer is None:
        packer = _DOUBLE_RUNS[count] = struct.Struct('<%dd' % count)
    return packer


def _int64_run(count):
    packer = _INT64_RUNS.get(count)
    if packer is None:
        packer = _INT64_RUNS[count] = struct.Struct('<%dq' % count)
    return packer


def _put_string(body, text):
    """Append a CDR string (uint32 length including the NUL, bytes, NUL)."""
    data = text.encode()
    body += _ZEROS[:-len(body) % 4]
    body += _U32.pack(len(data) + 1)
    body += data
    body += b'\x00'


def _put_strings(body, texts):
    body += _ZEROS[:-len(body) % 4]
    body += _U32.pack(len(texts))
    for text in texts:
        _put_string(body, text)


def _put_doubles(body, values):
    """Append a float64 sequence; the alignment pad only precedes actual elements.

    Return the offset in ``body`` of the first element.
    """
    count = len(values)
    body += _ZEROS[:-len(body) % 4]
    body += _U32.pack(count)
    if count:
        body += _ZEROS[:-len(body) % 8]
        body += _double_run(count).pack(*values)
    return len(body) - 8 * count


def _put_int64s(body, values):
    count = len(values)
    body += _ZEROS[:-len(body) % 4]
    body += _U32.pack(count)
    if count:
        body += _ZEROS[:-len(body) % 8]
        body += _int64_run(count).pack(*values)


def _put_octets(body, data):
    body += _ZEROS[:-len(body) % 4]
    body += _U32.pack(len(data))
    body += data


def _put_header(body, sec, nanosec, frame_id):
    body += _TIME.pack(sec, nanosec)
    _put_string(body, frame_id)


def encode_float64(value):
    """Encode ``std_msgs/msg/Float64`` (12 bytes)."""
    return _FLOAT64_MESSAGE.pack(_HEADER_LE, value)


def is_plain_float64(data: bytes) -> bool:
    """Return whether ``data`` is exactly a little-endian ``std_msgs/msg/Float64`` payload.

    The 4-byte XCDR1 header ``00 01 00 00`` and 8 bytes: what every reader, strict or
    not, decodes. Anything else (another length, encapsulation or options) is not.
    """
    return len(data) == 12 and bytes(data[:4]) == _HEADER_LE


def plain_float64_values(payloads: Sequence[bytes]) -> Tuple[np.ndarray, np.ndarray]:
    """Return ``(plain, values)``: :func:`is_plain_float64` of each payload, and its value.

    At once for many payloads (one ``bytes.join`` and a few numpy calls instead of a
    Python call per payload); ``values`` is 0.0 where ``plain`` is False.
    """
    count = len(payloads)
    plain, values = np.zeros(count, np.bool_), np.zeros(count)
    sized = np.flatnonzero(np.fromiter(map(len, payloads), np.int64, count) == 12)
    if len(sized):
        table = np.frombuffer(b''.join([payloads[k] for k in sized.tolist()]),
                              np.uint8).reshape(-1, 12)
        headed = (table[:, :4] == np.frombuffer(_HEADER_LE, np.uint8)).all(axis=1)
        plain[sized] = headed
        values[sized[headed]] = table[headed, 4:].copy().view('<f8')[:, 0]
    return plain, values


def encode_uint8_multi_array(data: bytes) -> bytes:
    """Encode ``std_msgs/msg/UInt8MultiArray`` with no dimensions and ``data`` as its bytes."""
    return _HEADER_LE + _U32.pack(0) + _U32.pack(0) + _U32.pack(len(data)) + bytes(data)


def encode_bool(value):
    """Encode ``std_msgs/msg/Bool`` (5 bytes)."""
    return _BOOL_MESSAGE.pack(_HEADER_LE, value)


def encode_joint_state(sec, nanosec, frame_id, names, positions, velocities, efforts):
    """
    Encode ``sensor_msgs/msg/JointState``.

    :param sec: header stamp seconds (int32).
    :param nanosec: header stamp nanoseconds (uint32).
    :param frame_id: header frame id.
    :param names: joint names (sequence of str).
    :param positions: joint positions (sequence of float, may be empty).
    :param velocities: joint velocities (sequence of float, may be empty).
    :param efforts: joint efforts (sequence of float, may be empty).
    :returns: the CDR payload, encapsulation header included.
    """
    return _HEADER_LE + _joint_state_body(sec, nanosec, frame_id, names, positions,
                                          velocities, efforts)[0]


def _joint_state_body(sec, nanosec, frame_id, names, positions, velocities, efforts):
    """Return a JointState's CDR body and the body offsets of its three double runs."""
    body = bytearray()
    _put_header(body, sec, nanosec, frame_id)
    _put_strings(body, names)
    offsets = tuple(_put_doubles(body, values) for values in (positions, velocities, efforts))
    return body, offsets


def joint_state_template(names, sizes):
    """Return ``(payload, fields)``: a ``JointState`` of ``names`` to fill in, stamp 0.

    ``sizes``: the elements of position, velocity and effort (each 0 or more), all 0.0 in
    ``payload`` (encapsulation header included, the same bytes as
    ``encode_joint_state``); ``fields``: ``(payload offset, count)`` of each non-empty
    double run, in field order. The stamp (int32 sec, uint32 nanosec) is at offset 4;
    every double's offset is 4 more than a multiple of 8 (aligned in the CDR body).
    """
    body, offsets = _joint_state_body(0, 0, '', names, *[(0.0,) * n for n in sizes])
    return _HEADER_LE + body, [(4 + offset, n) for offset, n in zip(offsets, sizes) if n]


def _status_fields(status):
    if isinstance(status, dict):
        return (status['level'], status['name'], status.get('message', ''),
                status.get('hardware_id', ''), status.get('values', ()))
    return status


def encode_diagnostic_array(sec, nanosec, statuses, frame_id=''):
    """
    Encode ``diagnostic_msgs/msg/DiagnosticArray``.

    :param sec: header stamp seconds.
    :param nanosec: header stamp nanoseconds.
    :param statuses: one entry per ``DiagnosticStatus``, either a tuple
        ``(level, name, message, hardware_id, values)`` or a dict with those keys
        (``message``, ``hardware_id`` and ``values`` optional). ``level`` is the byte
        0 OK, 1 WARN, 2 ERROR, 3 STALE; ``values`` is a sequence of ``(key, value)``
        string pairs or a dict.
    :param frame_id: header frame id.
    :returns: the CDR payload, encapsulation header included.
    """
    body = bytearray()
    _put_header(body, sec, nanosec, frame_id)
    body += _ZEROS[:-len(body) % 4]
    body += _U32.pack(len(statuses))
    for status in statuses:
        level, name, message, hardware_id, values = _status_fields(status)
        body += _U8.pack(level)
        _put_string(body, name)
        _put_string(body, message)
        _put_string(body, hardware_id)
        if isinstance(values, dict):
            values = values.items()
        else:
            values = tuple(values)
        body += _ZEROS[:-len(body) % 4]
        body += _U32.pack(len(values))
        for key, value in values:
            _put_string(body, key)
            _put_string(body, value)
    return _HEADER_LE + body


def _is_bool(value):
    return isinstance(value, bool)


def _is_integer(value):
    return isinstance(value, Integral) and not isinstance(value, bool)


def _is_double(value):
    return isinstance(value, Real) and not isinstance(value, Integral)


def _is_string(value):
    return isinstance(value, str)


def _is_byte(value):
    return isinstance(value, bytes) and len(value) == 1


_ARRAY_TYPES = (
    (_is_byte, PARAMETER_BYTE_ARRAY),
    (_is_bool, PARAMETER_BOOL_ARRAY),
    (_is_integer, PARAMETER_INTEGER_ARRAY),
    (_is_double, PARAMETER_DOUBLE_ARRAY),
    (_is_string, PARAMETER_STRING_ARRAY),
)


def parameter_type(value):
    """
    Infer the ``rcl_interfaces/msg/ParameterType`` of a Python value as rclpy does.

    ``None`` is NOT_SET; bool, int, float and str are the scalars; ``bytes`` or a
    list of 1-byte ``bytes`` is BYTE_ARRAY; a list or tuple of bool, int, float or str
    is the matching array type. As in rclpy, an empty list is BYTE_ARRAY.

    :raises TypeError: for any other value.
    """
    if value is None:
        return PARAMETER_NOT_SET
    if _is_bool(value):
        return PARAMETER_BOOL
    if _is_integer(value):
        return PARAMETER_INTEGER
    if _is_double(value):
        return PARAMETER_DOUBLE
    if _is_string(value):
        return PARAMETER_STRING
    if isinstance(value, (bytes, bytearray)):
        return PARAMETER_BYTE_ARRAY
    if isinstance(value, (list, tuple)):
        for is_element, array_type in _ARRAY_TYPES:
            if all(is_element(element) for element in value):
                return array_type
    raise TypeError('no ROS parameter type for %r' % (value,))


def _put_parameter_value(body, value):
    """Append ``rcl_interfaces/msg/ParameterValue``: the inferred type's field is set."""
    kind = parameter_type(value)
    body += _U8.pack(kind)
    body += _BOOL_BODY.pack(kind == PARAMETER_BOOL and value)
    body += _ZEROS[:-len(body) % 8]
    body += _I64.pack(value if kind == PARAMETER_INTEGER else 0)
    body += _FLOAT64_LE.pack(value if kind == PARAMETER_DOUBLE else 0.0)
    _put_string(body, value if kind == PARAMETER_STRING else '')
    if kind == PARAMETER_BYTE_ARRAY:
        _put_octets(body, b''.join(value) if isinstance(value, (list, tuple)) else value)
    else:
        _put_octets(body, b'')
    _put_octets(body, bytes(value) if kind == PARAMETER_BOOL_ARRAY else b'')
    _put_int64s(body, value if kind == PARAMETER_INTEGER_ARRAY else ())
    _put_doubles(body, value if kind == PARAMETER_DOUBLE_ARRAY else ())
    _put_strings(body, value if kind == PARAMETER_STRING_ARRAY else ())


def _put_parameters(body, parameters):
    body += _ZEROS[:-len(body) % 4]
    body += _U32.pack(len(parameters))
    for name, value in parameters:
        _put_string(body, name)
        _put_parameter_value(body, value)


def encode_parameter_event(sec, nanosec, node, new=(), changed=(), deleted=()):
    """
    Encode ``rcl_interfaces/msg/ParameterEvent``.

    :param sec: stamp seconds.
    :param nanosec: stamp nanoseconds.
    :param node: fully qualified name of the node whose parameters these are.
    :param new: ``(name, value)`` pairs of new parameters; the type is inferred with
        :func:`parameter_type`.
    :param changed: ``(name, value)`` pairs of changed parameters.
    :param deleted: ``(name, value)`` pairs of deleted parameters (value usually None).
    :returns: the CDR payload, encapsulation header included.
    """
    body = bytearray(_TIME.pack(sec, nanosec))
    _put_string(body, node)
    _put_parameters(body, tuple(new))
    _put_parameters(body, tuple(changed))
    _put_parameters(body, tuple(deleted))
    return _HEADER_LE + body


def _body_unpacker(data, little_endian, big_endian, type_name):
    identifier = bytes(data[:2])
    if identifier == _CDR_LE_ID:
        unpacker = little_endian
    elif identifier == _CDR_BE_ID:
        unpacker = big_endian
    else:
        raise CdrDecodeError('%s: unsupported CDR encapsulation %s'
                             % (type_name, bytes(data[:4]).hex()))
    if len(data) < 4 + unpacker.size:
        raise CdrDecodeError('%s: %d bytes is too short' % (type_name, len(data)))
    return unpacker


class CdrReader:
    """Read CDR fields in order from a little-endian payload (alignment from the body)."""

    def __init__(self, data):
        """Start after the 4-byte encapsulation header; big-endian CDR is refused."""
        if bytes(data[:2]) != b'\x00\x01':
            raise CdrDecodeError('unsupported CDR encapsulation %s' % bytes(data[:4]).hex())
        self.data = data
        self.offset = 4
        # Where the serializer's size count stands: rmw_fastrtps sizes a message as if an
        # empty sequence of 64-bit values were followed by their alignment, and rclpy's
        # serialize_message writes that size (uninitialised bytes at the end).
        self.sized = 4

    def _take(self, unpacker, size):
        """Unpack ``unpacker`` (a ``struct.Struct``) at the next ``size``-aligned offset."""
        offset = self.offset + -(self.offset - 4) % size
        try:
            value = unpacker.unpack_from(self.data, offset)
        except struct.error:
            raise CdrDecodeError('payload too short') from None
        self.offset = offset + unpacker.size
        self.sized += -(self.sized - 4) % size + unpacker.size
        return value

    def u8(self):
        """Read an uint8."""
        return self._take(_U8, 1)[0]

    def u32(self):
        """Read an uint32."""
        return self._take(_U32, 4)[0]

    def i32(self):
        """Read an int32."""
        return self._take(_I32, 4)[0]

    def i64(self):
        """Read an int64."""
        return self._take(_I64, 8)[0]

    def f64(self):
        """Read a float64."""
        return self._take(_FLOAT64_LE, 8)[0]

    def string(self):
        """Read a CDR string: uint32 length (NUL included), the bytes, the NUL."""
        size = self.u32()
        end = self.offset + size
        if size < 1 or end > len(self.data):
            raise CdrDecodeError('bad string length %d' % size)
        text = _text(self.data, self.offset, end - 1)
        self.offset = end
        self.sized += size
        return text

    def sequence(self, code):
        """Read a sequence of float64 (``code`` ``'d'``) or int64 (``'q'``): a tuple."""
        count = self.u32()
        if not count:
            self.sized += -(self.sized - 4) % 8
            return ()
        if 8 * count > len(self.data) - self.offset:  # before a Struct of that size is kept
            raise CdrDecodeError('payload too short')
        return self._take((_double_run if code == 'd' else _int64_run)(count), 8)

    def strings(self):
        """Read a sequence of strings, each as :meth:`string` reads it, in one loop."""
        count = self.u32()
        data, offset = self.data, self.offset
        # Each string is 4-aligned, and the size count stays a multiple of 4 from the
        # offset (only an empty sequence of 64-bit values moves it, by 4): both move alike.
        moved = self.sized - offset
        length, unpack = len(data), _U32.unpack_from
        texts = []
        for _ in range(count):
            offset += -offset % 4
            if offset + 4 > length:
                raise CdrDecodeError('payload too short')
            size = unpack(data, offset)[0]
            start = offset + 4
            offset = start + size
            if size < 1 or offset > length:
                raise CdrDecodeError('bad string length %d' % size)
            texts.append(_text(data, start, offset - 1))
        self.offset, self.sized = offset, offset + moved
        return texts

    def skip_layout(self):
        """Read past a ``std_msgs/MultiArrayLayout`` (its dimensions and data_offset)."""
        for _ in range(self.u32()):
            self.string()
            self.u32()
            self.u32()
        self.u32()  # data_offset

    def check_end(self):
        """Refuse a payload longer than the message read and a serializer's padding.

        The padding: 3 bytes of alignment at the end, or the size rmw_fastrtps counts
        (``sized``: with the alignment of each empty sequence of 64-bit values), what
        rclpy's ``serialize_message`` writes.
        """
        if self.strict_end() is None:
            raise CdrDecodeError('%d bytes after the message' % (len(self.data) - self.offset))

    def strict_end(self):
        """Return the offset read when what follows is at most that padding, else None.

        What a strict reader reads of the payload (:meth:`check_end`).
        """
        return self.offset if len(self.data) <= max(self.offset + 3, self.sized) else None

    def octets(self):
        """Read a sequence of octets as bytes."""
        count = self.u32()
        end = self.offset + count
        if end > len(self.data):
            raise CdrDecodeError('bad octet sequence length %d' % count)
        value = bytes(self.data[self.offset:end])
        self.offset = end
        self.sized += count
        return value


def decode_joint_state_fields(data, strict=False):
    """Return ``(stamp_ns, names, positions, velocities, efforts)`` of a ``JointState``.

    Any number of joints; the last four are tuples (a field left empty is empty).

    :param strict: also refuse a payload with more than its alignment padding after it.
    :raises CdrDecodeError: if the payload is not such a message.
    """
    reader = CdrReader(data)
    fields = _read_joint_state(reader)
    if strict:
        reader.check_end()
    return fields


def decode_joint_state_end(data):
    """Return ``(fields, end)``: :func:`decode_joint_state_fields` and the strict length.

    ``end``: the length a strict reader reads (:func:`strict_length`), None when more
    than a serializer's padding follows the message (a reader that is not strict still
    decodes the fields). One reading for both.

    :raises CdrDecodeError: if the payload is not a ``JointState``.
    """
    reader = CdrReader(data)
    fields = _read_joint_state(reader)
    return fields, reader.strict_end()


def _text(data, start, end):
    """Return ``data[start:end]`` decoded as UTF-8 (a ``CdrDecodeError`` if it is not)."""
    try:
        return str(data[start:end], 'utf-8')
    except UnicodeDecodeError:
        raise CdrDecodeError('a string that is not UTF-8') from None


def _read_joint_state(reader):
    sec, nanosec = reader.i32(), reader.u32()
    reader.string()
    names = tuple(reader.strings())
    values = tuple(reader.sequence('d') for _ in range(3))
    return (sec * 1_000_000_000 + nanosec, names) + values


def _read_float64_multi_array(reader):
    reader.skip_layout()
    return reader.sequence('d')


def strict_length(data, msg_type: str) -> int:
    """Return the length of the ``JointState`` or ``Float64MultiArray`` payload ``data`` holds.

    What a strict reader reads: the message without the padding a serializer may append
    after it (``CdrReader.check_end``). ``msg_type``: ``sensor_msgs/msg/JointState`` or
    ``std_msgs/msg/Float64MultiArray``.

    :raises CdrDecodeError: if the payload is not such a message, or has more bytes after
        it than that padding.
    """
    reader = CdrReader(data)
    if msg_type == 'sensor_msgs/msg/JointState':
        _read_joint_state(reader)
    else:
        _read_float64_multi_array(reader)
    reader.check_end()
    return reader.offset


@numba.njit(cache=True)
def _rows_match_first(table, columns):  # pragma: no cover (compiled)
    """Return whether every row of ``table`` has the first row's values in ``columns``."""
    for row in range(1, table.shape[0]):
        for column in columns:
            if table[row, column] != table[0, column]:
                return False
    return True


def decode_joint_states(payloads, offsets):
    """Decode many ``JointState`` payloads of one layout at once, or return None.

    ``payloads`` holds the messages one after another, message i at
    ``offsets[i]:offsets[i + 1]`` (``mcap_messages.TopicMessages``). When every message
    has the first one's length and, but for its stamp and values, its very bytes (the
    same names and field sizes: what a node publishing a fixed set of joints sends),
    returns ``(stamp_ns, names, positions, velocities, efforts)``: an int64 array, the
    names, and a float64 array of shape (messages, joints or 0) per field. Otherwise
    (or with no message) None: decode them one by one (``decode_joint_state_fields``).

    :raises CdrDecodeError: if the first payload is not a ``JointState``.
    """
    lengths = np.diff(offsets)
    if not len(lengths) or np.any(lengths != lengths[0]):
        return None
    first = payloads[offsets[0]:offsets[1]]
    reader = CdrReader(first)
    reader.i32(), reader.u32()
    reader.string()
    names = tuple(reader.strings())
    fields = []
    for _ in range(3):
        count = reader.u32()
        if count:
            reader.offset += -(reader.offset - 4) % 8
        fields.append((reader.offset, count))
        reader.offset += 8 * count
    if reader.offset > len(first):
        raise CdrDecodeError('payload too short')
    size, count, base = int(lengths[0]), len(lengths), int(offsets[0])

    def column(dtype, offset, width=1):  # a field of every message, as a strided view
        return np.ndarray((count, width), dtype, payloads, base + offset, (size, 8))

    # Every byte but the stamp's and the values' must be the first message's. Every field
    # starts 4-aligned, so the fixed bytes are compared as 32-bit words where they can be.
    variable = [(4, 12)] + [(offset, offset + 8 * n) for offset, n in fields if n]
    fixed = np.ones(size, np.bool_)
    for start, end in variable:
        fixed[start:end] = False
    if size % 4 == 0:
        table = np.ndarray((count, size // 4), '<u4', payloads, base, (size, 4))
        fixed = fixed[::4]
    else:
        table = np.frombuffer(payloads, np.uint8, count * size, base).reshape(count, size)
    if not _rows_match_first(table, np.flatnonzero(fixed)):
        return None
    stamp_ns = (column('<i4', 4)[:, 0].astype(np.int64) * 1_000_000_000
                + column('<u4', 8)[:, 0])
    values = [column('<f8', offset, n).copy() for offset, n in fields]
    return (stamp_ns, names) + tuple(values)


def decode_float64_multi_array(data, strict=False):
    """Return the ``data`` of a ``std_msgs/msg/Float64MultiArray`` payload (a tuple).

    :param strict: also refuse a payload with more than its alignment padding after it.
    :raises CdrDecodeError: if the payload is not such a message.
    """
    values, end = decode_float64_multi_array_end(data)
    if strict and end is None:
        raise CdrDecodeError('bytes after the message')
    return values


def decode_float64_multi_array_end(data):
    """Return ``(values, end)``: :func:`decode_float64_multi_array` and the strict length.

    ``end`` as :func:`decode_joint_state_end` has it.

    :raises CdrDecodeError: if the payload is not a ``Float64MultiArray``.
    """
    if data[:8] == _EMPTY_LAYOUT and len(data) >= 16:  # what every sender sends: unpack it
        count = _U32.unpack_from(data, 12)[0]
        end = 20 + 8 * count if count else 16
        if end <= len(data):
            # The size count of an empty sequence of doubles holds its alignment (20).
            strict = end if len(data) <= max(end + 3, end if count else 20) else None
            return (_double_run(count).unpack_from(data, 20) if count else ()), strict
    reader = CdrReader(data)  # dimensions, or a payload to refuse: field by field
    values = _read_float64_multi_array(reader)
    return values, reader.strict_end()


def encode_float64_multi_array(values, label=None):
    """Encode ``std_msgs/msg/Float64MultiArray`` with ``values`` as data.

    No dimensions, or with ``label`` one: that label, size and stride ``len(values)``.
    """
    if label is None:
        body = bytearray(_U32.pack(0))
    else:
        body = bytearray(_U32.pack(1))
        _put_string(body, label)
        body += _ZEROS[:-len(body) % 4]
        body += struct.pack('<II', len(values), len(values))
    body += _U32.pack(0)  # data_offset
    _put_doubles(body, values)
    return _HEADER_LE + body


def encode_time(sec, nanosec):
    """Encode ``builtin_interfaces/msg/Time``, which ``rosgraph_msgs/msg/Clock`` is."""
    return _HEADER_LE + _TIME.pack(sec, nanosec)


def _fixed_doubles(sec, nanosec, frames, values):
    """Return a header (stamp, ``frames[0]``), the other strings, then ``values`` (doubles)."""
    body = bytearray()
    _put_header(body, sec, nanosec, frames[0])
    for frame in frames[1:]:
        _put_string(body, frame)
    body += _ZEROS[:-len(body) % 8]
    body += _double_run(len(values)).pack(*values)
    return _HEADER_LE + body


_NO_COVARIANCE_3 = (0.0,) * 9
_NO_COVARIANCE_6 = (0.0,) * 36


def encode_imu(sec, nanosec, frame_id, orientation, angular_velocity, linear_acceleration):
    """Encode ``sensor_msgs/msg/Imu``, every covariance zero (unset).

    ``orientation`` (x, y, z, w); ``angular_velocity`` and ``linear_acceleration`` (x, y, z).
    """
    return _fixed_doubles(sec, nanosec, (frame_id,), (
        *orientation, *_NO_COVARIANCE_3, *angular_velocity, *_NO_COVARIANCE_3,
        *linear_acceleration, *_NO_COVARIANCE_3))


def encode_odometry(sec, nanosec, frame_id, child_frame_id, position, orientation, linear,
                    angular):
    """Encode ``nav_msgs/msg/Odometry``, both covariances zero (unset).

    ``position``, ``linear`` and ``angular`` (x, y, z); ``orientation`` (x, y, z, w).
    """
    return _fixed_doubles(sec, nanosec, (frame_id, child_frame_id), (
        *position, *orientation, *_NO_COVARIANCE_6, *linear, *angular, *_NO_COVARIANCE_6))


def decode_float64(data):
    """Decode a ``std_msgs/msg/Float64`` payload (trailing DDS padding is ignored)."""
    unpacker = _body_unpacker(data, _FLOAT64_LE, _FLOAT64_BE, 'std_msgs/msg/Float64')
    return unpacker.unpack_from(data, 4)[0]


def decode_clock(data):
    """Return the time [ns] of a ``rosgraph_msgs/msg/Clock`` payload, either byte order."""
    unpacker = _body_unpacker(data, _TIME, _TIME_BE, 'rosgraph_msgs/msg/Clock')
    sec, nanosec = unpacker.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def decode_bool(data):
    """Decode a ``std_msgs/msg/Bool`` payload (trailing DDS padding is ignored)."""
    _body_unpacker(data, _BOOL_BODY, _BOOL_BODY, 'std_msgs/msg/Bool')
    return data[4] != 0


# -- the run file's step table (std_msgs/msg/UInt64MultiArray), UInt8MultiArray and
#    ParameterEvent decoding --------------------------------------------------------------

# The step table's column label: rows of (source, sequence, step), see docs/run_file.md.
STEP_COLUMNS = 'source,sequence,step'


def _label(text):
    data = text.encode() + b'\x00'
    return _U32.pack(len(data)) + data + bytes(-len(data) % 4)


_ROW_LABEL = _label('row')
_COLUMN_LABEL = _label(STEP_COLUMNS)
_TABLE_START = _HEADER_LE + _U32.pack(2) + _ROW_LABEL


def _table_middle(count):
    """Return the bytes of a step table of ``count`` rows between its row count and data."""
    middle = _U32.pack(3 * count) + _COLUMN_LABEL + struct.pack('<IIII', 3, 3, 0, 3 * count)
    return middle + bytes(-(len(_TABLE_START) + 4 + len(middle) - 4) % 8 if count else 0)


def encode_step_table(rows):
    """Encode a ``std_msgs/msg/UInt64MultiArray`` step table from ``(source, seq, step)``."""
    count = len(rows)
    body = bytearray(_U32.pack(2))
    body += _ROW_LABEL
    body += struct.pack('<II', count, 3 * count)
    body += _COLUMN_LABEL
    body += struct.pack('<III', 3, 3, 0)  # size, stride; then data_offset
    body += _U32.pack(3 * count)
    if count:
        body += bytes(-len(body) % 8)
        body += struct.pack('<%dQ' % (3 * count), *(value for row in rows for value in row))
    return _HEADER_LE + bytes(body)


def decode_step_table(data) -> List[Tuple[int, int, int]]:
    """Decode a step table to a list of ``(source, sequence, step)`` rows."""
    return [tuple(row) for row in step_table_rows(data).tolist()]


def step_table_rows(data) -> np.ndarray:
    """Decode a step table to a uint64 array of rows ``(source, sequence, step)``."""
    if data[:len(_TABLE_START)] == _TABLE_START:  # as encode_step_table writes it
        count = _U32.unpack_from(data, len(_TABLE_START))[0]
        start = len(_TABLE_START) + 8 + len(_COLUMN_LABEL) + 16
        start += -(start - 4) % 8 if count else 0
        if data[len(_TABLE_START) + 4:start] == _table_middle(count) and \
                len(data) >= start + 24 * count:
            return np.frombuffer(data, '<u8', 3 * count, start).reshape(-1, 3)
    reader = CdrReader(data)
    dims = [(reader.string(), reader.u32(), reader.u32()) for _ in range(reader.u32())]
    reader.u32()  # data_offset
    count = reader.u32()
    if count:
        reader.offset += -(reader.offset - 4) % 8
    if len(dims) != 2 or dims[1][0] != STEP_COLUMNS or count != 3 * dims[0][1]:
        raise CdrDecodeError('not an eha_ros step table: layout %r' % (dims,))
    if reader.offset + 8 * count > len(data):
        raise CdrDecodeError('payload too short')
    return np.frombuffer(data, '<u8', count, reader.offset).reshape(-1, 3)


def decode_uint8_multi_array(data: bytes) -> bytes:
    """Return the ``data`` bytes of a ``std_msgs/msg/UInt8MultiArray`` payload."""
    reader = CdrReader(data)
    reader.skip_layout()
    return reader.octets()


def _parameter_value(reader):
    kind = reader.u8()
    value = bool(reader.u8())
    integer = reader.i64()
    double = reader.f64()
    string = reader.string()
    byte_array = reader.octets()
    bool_array = [bool(b) for b in reader.octets()]
    integers = list(reader.sequence('q'))
    doubles = list(reader.sequence('d'))
    strings = reader.strings()
    return {1: value, 2: integer, 3: double, 4: string, 5: byte_array, 6: bool_array,
            7: integers, 8: doubles, 9: strings}.get(kind)


def _parameters(reader):
    return {reader.string(): _parameter_value(reader) for _ in range(reader.u32())}


def decode_parameter_event(data):
    """Return ``(stamp_ns, node, new, changed, deleted)``, the last three ``{name: value}``."""
    reader = CdrReader(data)
    sec, nanosec = reader.i32(), reader.u32()
    node = reader.string()
    new, changed, deleted = _parameters(reader), _parameters(reader), _parameters(reader)
    return sec * 1_000_000_000 + nanosec, node, new, changed, deleted
