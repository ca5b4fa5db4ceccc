"""The eha_ros run file: one MCAP file per run, what it holds and how to read it back.

A run file is a rosbag2-compatible MCAP file (``eha_ros.recording.mcap_bag``: profile ``ros2``,
``ros2msg`` schemas, ``cdr`` messages, ``offered_qos_profiles`` and ``topic_type_hash``
on every channel), so ``ros2 bag``, Foxglove, ``rosbags`` and the ``mcap`` readers open
it. ``eha_node`` writes one per run (``eha_ros.recording.run_recorder``), ``eha_sim --mcap`` writes
the same format offline, and ``eha_replay`` re-runs it (``eha_ros.recording.replay``). ``NS`` below
is the node's namespace (``/`` by default), ``NODE`` its fully qualified name (``/eha``).

Topics (log time = receive time for inputs, publish time for outputs, both ROS time
[ns], i.e. sim time under ``use_sim_time``):

===============================  ====================================  ===================
topic                            type                                  content
===============================  ====================================  ===================
NS/command, NS/load_torque       std_msgs/msg/Float64                  every input exactly
                                                                       as received (raw
                                                                       CDR), accepted or
                                                                       rejected
NS/joint_states                  sensor_msgs/msg/JointState            every published
NS/friction/torque,              std_msgs/msg/Float64                  output, as
NS/servo/current,                                                      published
NS/valve/spool_position,
NS/valve/pressure
NS/friction/stuck,               std_msgs/msg/Bool
NS/friction/aiding
/diagnostics                     diagnostic_msgs/msg/DiagnosticArray   as published (1 Hz)
/parameter_events                rcl_interfaces/msg/ParameterEvent     message 1: every
                                                                       parameter at start
                                                                       (``new_parameters``);
                                                                       then one per applied
                                                                       change
                                                                       (``changed_parameters``)
NODE/record/steps                std_msgs/msg/UInt64MultiArray         the step table below
===============================  ====================================  ===================

Metadata records: ``eha_ros`` (``format`` = 1, ``source`` = eha_node | eha_sim,
``version`` of the package, ``node``, ``model``, ``preset``, ``rate_hz``, ``dt_s`` (the
model step, exact ``repr``), ``substeps``, ``sim_time``, ``topics``: JSON ``{role:
topic}`` of the names actually used, so remapped topics are found) and ``rosbag2``
(``serialized_metadata``: the bag information YAML rosbag2 writes, with ``ros_distro``
and the ``eha_ros`` record as ``custom_data``).

Step table (``NODE/record/steps``): it says at which model step each input and each
parameter change took effect and which step each output belongs to. Steps are counted
from 1; step ``n`` takes the model from ``n - 1`` to ``n`` steps (model time ``n*dt``).
Each message is a table of rows of three ``uint64``: ``layout.dim[0]`` is labelled
``row`` (size = number of rows), ``layout.dim[1]`` is labelled with the column names
``source,sequence,step`` (size 3), ``data_offset`` 0, ``data`` the rows one after the
other. ``sequence`` is the 1-based index of a message on its topic in the file.

======  ====================  ========================================================
source  meaning               sequence, step
======  ====================  ========================================================
0       command received      that ``NS/command`` message; ``step`` = steps done when
                              it was received: it is first used by step ``step + 1``
                              (if it is finite; a rejected input changes nothing)
1       load received         the same for ``NS/load_torque``
2       parameters applied    that ``/parameter_events`` message; ``step`` = steps done
                              when applied: step ``step + 1`` is the first to use it
                              (sequence 1, step 0: the start parameters)
3       output run            that ``NS/joint_states`` message carries step ``step``,
                              the following ones consecutive steps until the next
                              row 3; the k-th message of every other ``NS/...`` output
                              topic belongs to the step of the k-th ``joint_states``
4       mark                  sequence 0; every step up to ``step`` is fully described
                              by the rows so far (a killed recorder's file is replayed
                              up to its last mark)
5       end                   as 4, written once when the recorder closed cleanly
======  ====================  ========================================================

A table is written every ``TABLE_PERIOD_S`` (0.1 s) of wall time or of log time,
whichever comes first, and at close; each ends with a mark (the last with the end row).
It is compact: one message per 0.1 s, one row per input and parameter change, and for
the outputs one row only where the run of consecutive steps breaks (the first output,
``publish_divider`` > 1, a failed step); catch-up steps (several steps run in one tick,
their outputs sharing one log time) cost nothing. Standard types only, so Foxglove and
``ros2 bag`` show it as it is (plot ``/eha/record/steps.data[2]``...).

How ``eha_replay`` uses it: it runs steps 1 to the last mark; before step ``n`` it applies,
in file order, every parameter change and every accepted input whose row says
``step = n - 1`` (the last command and the last load win, as in the node), then steps the
model and compares the step's recorded outputs, if any, with the model state.

:func:`read_run` loads a run file into a :class:`Run` (numpy arrays) for replay.
"""

from dataclasses import dataclass, field
import json
import math
import struct

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Footer, Message, Metadata
from mcap.stream_reader import StreamReader
import numpy as np

from .cdr import CdrDecodeError, decode_bool, decode_float64

__all__ = [
    'BOOL_OUTPUTS', 'DIAGNOSTICS_TOPIC', 'FLOAT_OUTPUTS', 'FORMAT_VERSION', 'InputStream',
    'METADATA_NAME', 'PARAMETER_EVENTS_TOPIC', 'QUANTITIES', 'Run', 'RunFileError',
    'SOURCE_COMMAND',
    'SOURCE_END', 'SOURCE_LOAD', 'SOURCE_MARK', 'SOURCE_OUTPUTS', 'SOURCE_PARAMETERS',
    'STEP_COLUMNS', 'TABLE_PERIOD_S', 'decode_joint_state', 'decode_parameter_event',
    'decode_step_table', 'encode_step_table', 'read_run', 'run_topics', 'steps_topic',
]

FORMAT_VERSION = 1
METADATA_NAME = 'eha_ros'
PARAMETER_EVENTS_TOPIC = '/parameter_events'
DIAGNOSTICS_TOPIC = '/diagnostics'
TABLE_PERIOD_S = 0.1
STEP_COLUMNS = 'source,sequence,step'
SOURCE_COMMAND, SOURCE_LOAD, SOURCE_PARAMETERS, SOURCE_OUTPUTS, SOURCE_MARK, SOURCE_END = (
    range(6))

# Relative output topics and the ActuatorState field each carries.
FLOAT_OUTPUTS = (('friction/torque', 'friction_torque'), ('servo/current', 'current'),
                 ('valve/spool_position', 'spool_position'), ('valve/pressure', 'pressure'))
BOOL_OUTPUTS = (('friction/stuck', 'stuck'), ('friction/aiding', 'aiding'))
# The quantities a run records per output step, in report order.
QUANTITIES = ('angle', 'velocity', 'motor_torque', 'friction_torque', 'stuck', 'aiding',
              'current', 'spool_position', 'pressure')

_FLOAT64 = 'std_msgs/msg/Float64'
_BOOL = 'std_msgs/msg/Bool'


class RunFileError(ValueError):
    """A file is missing, not an MCAP run file, or corrupt; the message says which."""


def _resolve(namespace, relative):
    return namespace.rstrip('/') + '/' + relative


def steps_topic(node):
    """Return the step table's topic for the node ``node`` (fully qualified name)."""
    return node.rstrip('/') + '/record/steps'


def run_topics(node, names=None):
    """
    Return ``{role: (topic, type)}`` of every topic of a run of node ``node``.

    Roles: ``command``, ``load_torque``, ``joint_states``, the ActuatorState field of each
    output of ``FLOAT_OUTPUTS`` and ``BOOL_OUTPUTS`` (``friction_torque`` ...),
    ``diagnostics``, ``parameter_events`` and ``steps``. Topic names are the node's
    default names resolved in its namespace, unless ``names`` (``{role: topic}``, the
    node's actual, possibly remapped, names) says otherwise.
    """
    namespace = node.rsplit('/', 1)[0] or '/'
    topics = {
        'command': (_resolve(namespace, 'command'), _FLOAT64),
        'load_torque': (_resolve(namespace, 'load_torque'), _FLOAT64),
        'joint_states': (_resolve(namespace, 'joint_states'), 'sensor_msgs/msg/JointState'),
    }
    for relative, quantity in FLOAT_OUTPUTS:
        topics[quantity] = (_resolve(namespace, relative), _FLOAT64)
    for relative, quantity in BOOL_OUTPUTS:
        topics[quantity] = (_resolve(namespace, relative), _BOOL)
    topics['diagnostics'] = (DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
    topics['parameter_events'] = (PARAMETER_EVENTS_TOPIC, 'rcl_interfaces/msg/ParameterEvent')
    topics['steps'] = (steps_topic(node), 'std_msgs/msg/UInt64MultiArray')
    for role, topic in (names or {}).items():
        if role in topics:
            topics[role] = (topic, topics[role][1])
    return topics


# -- CDR of the step table, JointState and ParameterEvent ---------------------------------

_HEADER_LE = b'\x00\x01\x00\x00'
_MCAP_MAGIC = b'\x89MCAP0\r\n'
_U32 = struct.Struct('<I')


def _label(text):
    data = text.encode() + b'\x00'
    return _U32.pack(len(data)) + data + bytes(-len(data) % 4)


_ROW_LABEL = _label('row')
_COLUMN_LABEL = _label(STEP_COLUMNS)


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


class _CdrReader:
    """Read CDR fields in order from a little-endian payload (alignment from the body)."""

    def __init__(self, data):
        if bytes(data[:2]) != b'\x00\x01':
            raise CdrDecodeError('unsupported CDR encapsulation %s' % bytes(data[:4]).hex())
        self.data = data
        self.offset = 4

    def _take(self, fmt, size):
        self.offset += -(self.offset - 4) % size
        try:
            value = struct.unpack_from(fmt, self.data, self.offset)
        except struct.error:
            raise CdrDecodeError('payload too short') from None
        self.offset += struct.calcsize(fmt)
        return value

    def u8(self):
        return self._take('<B', 1)[0]

    def u32(self):
        return self._take('<I', 4)[0]

    def i32(self):
        return self._take('<i', 4)[0]

    def i64(self):
        return self._take('<q', 8)[0]

    def f64(self):
        return self._take('<d', 8)[0]

    def string(self):
        size = self.u32()
        end = self.offset + size
        if size < 1 or end > len(self.data):
            raise CdrDecodeError('bad string length %d' % size)
        text = bytes(self.data[self.offset:end - 1]).decode()
        self.offset = end
        return text

    def sequence(self, fmt, size):
        count = self.u32()
        if not count:
            return ()
        return self._take('<%d%s' % (count, fmt), size)

    def strings(self):
        return [self.string() for _ in range(self.u32())]

    def octets(self):
        count = self.u32()
        end = self.offset + count
        if end > len(self.data):
            raise CdrDecodeError('bad octet sequence length %d' % count)
        value = bytes(self.data[self.offset:end])
        self.offset = end
        return value


def decode_step_table(data):
    """Decode a step table to a list of ``(source, sequence, step)`` rows."""
    reader = _CdrReader(data)
    dims = [(reader.string(), reader.u32(), reader.u32()) for _ in range(reader.u32())]
    reader.u32()  # data_offset
    values = reader.sequence('Q', 8)
    if len(dims) != 2 or dims[1][0] != STEP_COLUMNS or len(values) != 3 * dims[0][1]:
        raise CdrDecodeError('not an eha_ros step table: layout %r' % (dims,))
    return [tuple(values[i:i + 3]) for i in range(0, len(values), 3)]


def decode_joint_state(data):
    """Return ``(stamp_ns, position, velocity, effort)`` of a one-joint JointState."""
    reader = _CdrReader(data)
    sec, nanosec = reader.i32(), reader.u32()
    reader.string()
    reader.strings()
    values = [reader.sequence('d', 8) for _ in range(3)]
    if any(len(v) != 1 for v in values):
        raise CdrDecodeError('JointState without exactly one position, velocity, effort')
    return (sec * 1_000_000_000 + nanosec,) + tuple(v[0] for v in values)


def _parameter_value(reader):
    kind = reader.u8()
    value = bool(reader.u8())
    integer = reader.i64()
    double = reader.f64()
    string = reader.string()
    byte_array = reader.octets()
    bool_array = [bool(b) for b in reader.octets()]
    integers = list(reader.sequence('q', 8))
    doubles = list(reader.sequence('d', 8))
    strings = reader.strings()
    return {1: value, 2: integer, 3: double, 4: string, 5: byte_array, 6: bool_array,
            7: integers, 8: doubles, 9: strings}.get(kind)


def _parameters(reader):
    return {reader.string(): _parameter_value(reader) for _ in range(reader.u32())}


def decode_parameter_event(data):
    """Return ``(stamp_ns, node, new, changed, deleted)``, the last three ``{name: value}``."""
    reader = _CdrReader(data)
    sec, nanosec = reader.i32(), reader.u32()
    node = reader.string()
    new, changed, deleted = _parameters(reader), _parameters(reader), _parameters(reader)
    return sec * 1_000_000_000 + nanosec, node, new, changed, deleted


# -- reading a run ------------------------------------------------------------------------

@dataclass
class InputStream:
    """One input topic: per message its receive time [ns], steps done then, raw CDR."""

    receive_time_ns: list = field(default_factory=list)
    steps_done: list = field(default_factory=list)
    data: list = field(default_factory=list)

    def values(self):
        """Return (value or None when rejected) per message, decoded as the node does."""
        decoded = []
        for data in self.data:
            try:
                value = decode_float64(data)
            except CdrDecodeError:
                value = None
            decoded.append(value if value is not None and math.isfinite(value) else None)
        return decoded


@dataclass
class Run:
    """A run file loaded for replay.

    ``info``: the ``eha_ros`` metadata (values parsed: numbers, bools); ``parameters``:
    every parameter at start; ``parameter_changes``: ``(steps_done, time_ns, {name:
    value})`` in order, each first used by step ``steps_done + 1``; ``inputs``:
    ``{'command': InputStream, 'load_torque': InputStream}`` (only the messages whose
    step is known); ``output_steps``: the step of each output (int64 array);
    ``outputs``: ``{quantity: array}`` for ``QUANTITIES`` (one element per output
    step), plus ``output_time_ns`` (log time) and ``stamp_ns`` (JointState stamp);
    ``steps``: the last step the file describes completely; ``complete``: the file had
    its index (False: read by scanning a cut file); ``closed``: the recorder closed it
    cleanly (its end row is present); ``topics``: ``{role: topic}`` (``run_topics``).
    """

    path: str
    info: dict
    parameters: dict
    parameter_changes: list
    inputs: dict
    output_steps: np.ndarray
    outputs: dict
    steps: int
    complete: bool
    closed: bool
    topics: dict


_INFO_TYPES = {'format': int, 'rate_hz': float, 'dt_s': float, 'substeps': int,
               'sim_time': lambda text: text == 'True', 'topics': json.loads}


def _read_file(path):
    """Return (metadata, {topic: [(log_time, data)]}, complete) of an MCAP file.

    The file is read record by record (chunk CRCs checked), so a file cut short gives
    every whole record before the cut; ``complete`` says whether its footer was reached.
    """
    try:
        stream = open(path, 'rb')
    except OSError as error:
        raise RunFileError('cannot open %s: %s' % (path, error.strerror)) from None
    topics, messages, metadata, complete = {}, {}, {}, False
    with stream:
        if stream.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
            raise RunFileError('%s is not a readable MCAP file: no MCAP magic' % path)
        stream.seek(0)
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Message):
                    messages[topics[record.channel_id]].append((record.log_time, record.data))
                elif isinstance(record, Channel):
                    topics[record.id] = record.topic
                    messages.setdefault(record.topic, [])
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    complete = True
        except (EndOfFile, struct.error):
            pass  # cut short: a record, or the length of one, ends before the file does
        except (McapError, KeyError, ValueError, OSError) as error:
            raise RunFileError('%s is not a readable MCAP file: %s'
                               % (path, ' '.join(str(error).split()) or type(error).__name__)
                               ) from None
    return metadata, messages, complete


def read_run(path):
    """
    Load the run file ``path`` into a :class:`Run`.

    A file cut short (no index: a copy interrupted, a disk full) is read as far as its
    records are whole; a file whose recorder was killed holds its last committed chunk.
    Either way the run is the steps up to the last mark of the step table.

    :raises RunFileError: if the file cannot be read, is not MCAP, or is not a run file.
    """
    metadata, messages, complete = _read_file(path)
    info_text = metadata.get(METADATA_NAME)
    if info_text is None:
        raise RunFileError('%s is not an eha_ros run file (no %r metadata record)'
                           % (path, METADATA_NAME))
    info = {key: _INFO_TYPES.get(key, str)(value) for key, value in info_text.items()}
    if info.get('format') != FORMAT_VERSION:
        raise RunFileError('%s: run file format %r, this eha_ros reads %d'
                           % (path, info.get('format'), FORMAT_VERSION))
    topics = {role: topic for role, (topic, _) in run_topics(
        info['node'], info.get('topics')).items()}
    try:
        return _load(path, info, topics, messages, complete)
    except CdrDecodeError as error:
        raise RunFileError('%s: a message does not decode: %s' % (path, error)) from None


def _load(path, info, topics, messages, complete):
    rows = [row for _, data in messages.get(topics['steps'], ())
            for row in decode_step_table(data)]
    closed = any(row[0] == SOURCE_END for row in rows)
    marks = [row[2] for row in rows if row[0] in (SOURCE_MARK, SOURCE_END)]
    steps = marks[-1] if marks else 0

    events = messages.get(topics['parameter_events'], [])
    parameters, changes = None, []
    inputs = {'command': InputStream(), 'load_torque': InputStream()}
    sources = {SOURCE_COMMAND: 'command', SOURCE_LOAD: 'load_torque'}
    run_starts = []
    for source, sequence, step in rows:
        if source in sources:
            role = sources[source]
            received = messages.get(topics[role], [])
            if sequence > len(received) or step >= steps:
                continue  # not in the file, or used only by steps after the last mark
            stream = inputs[role]
            stream.receive_time_ns.append(received[sequence - 1][0])
            stream.steps_done.append(step)
            stream.data.append(received[sequence - 1][1])
        elif source == SOURCE_PARAMETERS and sequence <= len(events) and step < steps:
            time_ns, data = events[sequence - 1]
            _, _, new, changed, _ = decode_parameter_event(data)
            if sequence == 1:
                parameters = new
            else:
                changes.append((step, time_ns, changed))
        elif source == SOURCE_OUTPUTS:
            run_starts.append((sequence, step))
    if parameters is None and events:
        parameters = decode_parameter_event(events[0][1])[2]
    if parameters is None:
        raise RunFileError('%s holds no start parameters' % path)

    joint_states = messages.get(topics['joint_states'], [])
    output_steps = np.zeros(len(joint_states), dtype=np.int64)
    for (sequence, step), following in zip(run_starts, run_starts[1:] + [(None, None)]):
        end = len(joint_states) if following[0] is None else following[0] - 1
        output_steps[sequence - 1:end] = np.arange(step, step + max(0, end - sequence + 1))
    channels = [joint_states] + [messages.get(topics[quantity], [])
                                 for _, quantity in FLOAT_OUTPUTS + BOOL_OUTPUTS]
    count = min(len(c) for c in channels)
    if run_starts:
        count = min(count, int(np.searchsorted(output_steps[:count], steps, side='right')))
    else:
        count = 0
    output_steps = output_steps[:count]
    decoded = [decode_joint_state(data) for _, data in joint_states[:count]]
    outputs = {
        'output_time_ns': np.array([t for t, _ in joint_states[:count]], dtype=np.int64),
        'stamp_ns': np.array([d[0] for d in decoded], dtype=np.int64),
        'angle': np.array([d[1] for d in decoded], dtype=float),
        'velocity': np.array([d[2] for d in decoded], dtype=float),
        'motor_torque': np.array([d[3] for d in decoded], dtype=float),
    }
    for _, quantity in FLOAT_OUTPUTS:
        outputs[quantity] = np.array(
            [decode_float64(data) for _, data in messages[topics[quantity]][:count]],
            dtype=float)
    for _, quantity in BOOL_OUTPUTS:
        outputs[quantity] = np.array(
            [decode_bool(data) for _, data in messages[topics[quantity]][:count]],
            dtype=bool)
    return Run(path=path, info=info, parameters=parameters, parameter_changes=changes,
               inputs=inputs, output_steps=output_steps, outputs=outputs, steps=steps,
               complete=complete, closed=closed, topics=topics)
