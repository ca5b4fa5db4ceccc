"""The eha_ros run file: its format's names and constants, and its readers.

A run file is a rosbag2-compatible MCAP file (a bag directory of split parts or one
file) that ``eha_node`` (``eha_ros.recording.run_recorder``) and ``eha_sim --mcap``
write and ``eha_replay`` re-runs (``eha_ros.sim.replay``). :func:`read_run` loads one
into a :class:`Run` (numpy arrays), :func:`iter_run` in windows of steps; files of
formats 1 to :data:`FORMAT_VERSION` are read, others refused with a
:class:`RunFileError`. The format is described in docs/run_file.md.
"""

import contextlib
from dataclasses import asdict, dataclass, field
import json
import math
import os
from typing import Dict, Iterator, List, Optional, Tuple

import numpy as np

from .bag_directory import bag_parts, BagDirectoryError, METADATA_FILE
from .cdr import (CdrDecodeError, decode_float64, decode_parameter_event,
                  decode_step_table, decode_uint8_multi_array, step_table_rows)
from .input_messages import input_topics, InputTopic
from .mcap_messages import McapReadError, McapStream, read_messages, TopicMessages
from ..model.actuators import Actuators
from ..model.outputs import Output, output_key, OUTPUT_TOPICS, OutputTopic

__all__ = [
    'DIAGNOSTICS_TOPIC', 'FORMAT_VERSION', 'IDENTITY_PARAMETERS', 'INPUT_SOURCE_BASE',
    'InputStream',
    'METADATA_NAME', 'OUTPUT_SOURCE_BASE', 'PARAMETER_EVENTS_TOPIC', 'RELOCATED_NAME', 'Run',
    'RunFileError', 'RunInfo', 'SOURCE_COMMAND', 'SOURCE_COMMAND_UNDECODABLE', 'SOURCE_END',
    'SOURCE_FAILED', 'SOURCE_LOAD', 'SOURCE_LOAD_UNDECODABLE', 'SOURCE_MARK',
    'SOURCE_PARAMETERS', 'TABLE_PERIOD_S', 'describe_topics', 'iter_run',
    'output_keys', 'read_info', 'read_run', 'read_run_info', 'run_parts', 'run_topics',
    'steps_topic', 'undecodable_role',
]

FORMAT_VERSION = 4
METADATA_NAME = 'eha_ros'
# Written when the recorder moved the run to a new file (the old one left its path).
RELOCATED_NAME = 'eha_ros_relocated'
RUN_KEY = 'run'  # the key of the identity JSON in the metadata record
PARAMETER_EVENTS_TOPIC = '/parameter_events'
DIAGNOSTICS_TOPIC = '/diagnostics'
TABLE_PERIOD_S = 0.1
SOURCE_COMMAND, SOURCE_LOAD, SOURCE_PARAMETERS = 0, 1, 2
SOURCE_MARK, SOURCE_END = 4, 5  # 3 is format 1's "output run" (aligned by position)
# Format 3: ``(6, count, first)``: steps first .. first + count - 1 failed (no state).
SOURCE_FAILED = 6
# Format 3: an input recorded on its ``undecodable`` channel (not a plain Float64 payload).
SOURCE_COMMAND_UNDECODABLE, SOURCE_LOAD_UNDECODABLE = 7, 8
# Format 4: input topic i of ``RunInfo.input_topic_table()`` has its rows under source
# INPUT_SOURCE_BASE + 2*i, and INPUT_SOURCE_BASE + 2*i + 1 for its undecodable channel.
INPUT_SOURCE_BASE = 1 << 20
# Format 3 and before: the two inputs of the one actuator, and their raw channels.
_FORMAT_3_INPUT_SOURCES = {
    SOURCE_COMMAND: ('command', False), SOURCE_LOAD: ('load_torque', False),
    SOURCE_COMMAND_UNDECODABLE: ('command', True), SOURCE_LOAD_UNDECODABLE: ('load_torque', True)}
_FORMAT_3_INPUTS = (InputTopic('command', 'command', 'std_msgs/msg/Float64', 'command', 0),
                    InputTopic('load_torque', 'load_torque', 'std_msgs/msg/Float64', 'load', 0))
# Output topic i of ``RunInfo.output_topics`` has its rows under source 16 + i.
OUTPUT_SOURCE_BASE = 16
# Node parameters the identity states as its own fields, so ``parameters`` omits them.
IDENTITY_PARAMETERS = {'model': 'model', 'preset': 'preset', 'rate': 'rate_hz',
                       'use_sim_time': 'sim_time'}

_UINT8_ARRAY = 'std_msgs/msg/UInt8MultiArray'
_JOINT_STATE = 'sensor_msgs/msg/JointState'


class RunFileError(ValueError):
    """A file is missing, not an MCAP run file, or corrupt; the message says which."""


def _resolve(namespace, relative):
    return namespace.rstrip('/') + '/' + relative


def steps_topic(node: str) -> str:
    """Return the step table's topic for the node ``node`` (fully qualified name)."""
    return node.rstrip('/') + '/record/steps'


def undecodable_role(role: str) -> str:
    """Return the role of the raw channel of input ``role`` (its undecodable payloads)."""
    return role + '_undecodable'


def run_topics(node: str, names: Optional[Dict[str, str]] = None,
               output_topics=OUTPUT_TOPICS,
               inputs: Tuple[InputTopic, ...] = ()) -> Dict[str, Tuple[str, str]]:
    """
    Return ``{role: (topic, type)}`` of every topic of a run of node ``node``.

    Roles: each input topic's of ``inputs`` (default ``command`` and ``load_torque``),
    their raw channels (``undecodable_role``: the input's topic + ``/undecodable``), the
    role of each output topic (``joint_states``, ``friction_torque`` ...), ``diagnostics``,
    ``parameter_events`` and ``steps``. Topic names are the node's default names resolved
    in its namespace, unless ``names`` (``{role: topic}``, the node's actual, possibly
    remapped, names) says otherwise.
    """
    namespace = node.rsplit('/', 1)[0] or '/'
    inputs = inputs or _FORMAT_3_INPUTS
    topics = {topic.role: (_resolve(namespace, topic.topic), topic.msg_type)
              for topic in inputs}
    for topic in output_topics:
        topics[topic.role] = (_resolve(namespace, topic.topic), topic.msg_type)
    topics['diagnostics'] = (DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
    topics['parameter_events'] = (PARAMETER_EVENTS_TOPIC, 'rcl_interfaces/msg/ParameterEvent')
    topics['steps'] = (steps_topic(node), 'std_msgs/msg/UInt64MultiArray')
    names = names or {}
    for role, topic in names.items():
        if role in topics:
            topics[role] = (topic, topics[role][1])
    for topic in inputs:
        raw_role = undecodable_role(topic.role)
        topics[raw_role] = (names.get(raw_role, topics[topic.role][0] + '/undecodable'),
                            _UINT8_ARRAY)
    return topics


def describe_topics(output_topics) -> List[dict]:
    """Return the ``RunInfo.output_topics`` entries of ``outputs.OutputTopic`` rows."""
    return [{'role': t.role, 'topic': t.topic, 'type': t.msg_type, 'actuator': t.actuator,
             'outputs': [{'name': o.name, 'unit': o.unit, 'attribute': o.attribute,
                          'field': o.field} for o in t.outputs]} for t in output_topics]


@dataclass
class RunInfo:
    """What identifies a run, stored once as JSON in the file's ``eha_ros`` metadata.

    ``node`` (fully qualified name), ``version`` (of eha_ros), ``model``, ``preset``,
    ``rate_hz`` (model steps per second), ``dt_s`` (the model step the model used, as
    the float it was), ``substeps`` (second-order sub-steps per step), ``sim_time``
    (the node followed ``/clock``), ``start_time_ns`` (ROS time when recording began; 0
    under sim time before the first ``/clock``), ``topics`` (``{role: topic}`` of every
    topic actually used, so remapped names are found), ``output_topics`` (the output
    topics in step-table order: role, type, actuator and the quantities each carries,
    from ``eha_ros.outputs``), ``parameters`` (every parameter at start except those
    stated above: ``IDENTITY_PARAMETERS``), ``actuators`` (the node's actuator names in
    order; empty before format 4: one actuator, ``joint_name``), ``source`` (``eha_node``
    or ``eha_sim``) and ``format`` (:data:`FORMAT_VERSION`).
    """

    node: str
    version: str
    model: str
    preset: str
    rate_hz: float
    dt_s: float
    substeps: int
    sim_time: bool
    parameters: Dict[str, object]
    start_time_ns: int = 0
    topics: Dict[str, str] = field(default_factory=dict)
    output_topics: List[dict] = field(default_factory=lambda: describe_topics(OUTPUT_TOPICS))
    actuators: List[str] = field(default_factory=list)
    source: str = 'eha_node'
    format: int = FORMAT_VERSION  # noqa: A003  (the JSON key)

    def to_json(self) -> str:
        """Return the identity as the JSON text the file stores."""
        return json.dumps(asdict(self), sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> 'RunInfo':
        """Read the identity back, checking every field's type.

        :raises ValueError: if the text is not JSON or a field is missing or mistyped.
        """
        data = json.loads(text)
        if not isinstance(data, dict):
            raise ValueError('the identity is not a JSON object')
        types = {'node': str, 'version': str, 'model': str, 'preset': str,
                 'rate_hz': (int, float), 'dt_s': (int, float), 'substeps': int,
                 'sim_time': bool, 'parameters': dict, 'start_time_ns': int,
                 'topics': dict, 'output_topics': list, 'source': str, 'format': int}
        for key, kind in types.items():
            if not isinstance(data.get(key), kind) or (
                    kind is int and isinstance(data.get(key), bool)):
                raise ValueError(f'identity field {key!r}: missing or not a '
                                 f'{getattr(kind, "__name__", "number")}')
        known = {key: data[key] for key in types}
        actuators = data.get('actuators', [])
        if not (isinstance(actuators, list) and all(isinstance(a, str) for a in actuators)):
            raise ValueError("identity field 'actuators': not a list of names")
        known['actuators'] = actuators
        known['rate_hz'], known['dt_s'] = float(known['rate_hz']), float(known['dt_s'])
        return cls(**known)

    def all_parameters(self) -> Dict[str, object]:
        """Return every parameter at start, the identity's own fields included."""
        return {**{name: getattr(self, key) for name, key in IDENTITY_PARAMETERS.items()},
                **self.parameters}

    def actuator_set(self) -> Actuators:
        """Return the run's ``Actuators`` (before format 4: the one ``joint_name``)."""
        return Actuators(self.actuators or [self.parameters.get('joint_name', 'eha')])

    def input_topic_table(self) -> Tuple[InputTopic, ...]:
        """Return the run's input topics (before format 4: ``command``, ``load_torque``)."""
        if self.format < 4:
            return _FORMAT_3_INPUTS
        return input_topics(self.actuator_set())

    def output_topic_table(self) -> Tuple[OutputTopic, ...]:
        """Return the file's output topics as ``eha_ros.outputs.OutputTopic`` rows.

        ``topic`` is the node's relative name (``topics`` holds the names it used).
        """
        defaults = {topic.role: topic.topic for topic in OUTPUT_TOPICS}  # before format 4
        rows = []
        for entry in self.output_topics:
            topic = entry.get('topic', defaults.get(entry['role'], entry['role']))
            outputs = tuple(Output(o['name'], o['unit'], o['attribute'], topic, entry['type'],
                                   o['field']) for o in entry['outputs'])
            rows.append(OutputTopic(entry['role'], topic, entry['type'], outputs,
                                    entry.get('actuator', '')))
        return tuple(rows)


# -- reading a run ------------------------------------------------------------------------

@dataclass
class InputStream:
    """One input role: per message its receive time [ns], steps done then, raw CDR.

    ``data`` is the payload exactly as the node received it; ``undecodable`` says, per
    message, that it was recorded on the role's ``undecodable`` channel (not a plain
    ``Float64`` payload; the node decoded it as it decodes any payload, and most such
    payloads are rejected).
    """

    receive_time_ns: list = field(default_factory=list)
    steps_done: list = field(default_factory=list)
    data: list = field(default_factory=list)
    undecodable: list = field(default_factory=list)

    def values(self) -> list:
        """Return (value or None when rejected) per message of a ``Float64`` input."""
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

    ``info``: the :class:`RunInfo`; ``parameters``: every parameter at start
    (``RunInfo.all_parameters``); ``parameter_changes``: ``(steps_done, time_ns, {name:
    value})`` in order, each first used by step ``steps_done + 1``; ``inputs``:
    ``{'command': InputStream, 'load_torque': InputStream}`` (only the messages whose
    step is known); ``output_steps``: the steps every output topic has a message of
    (int64 array, increasing); ``outputs``: ``{quantity: array}`` for the quantities of
    the file's output topics (one element per output step), plus ``output_time_ns``
    (log time of the first output topic's message) and ``stamp_ns`` (the JointState
    stamp); ``steps``: the last step the file describes completely; ``complete``: the
    file had its index (False: read by scanning a cut file); ``closed``: the recorder
    closed it cleanly (its end row is present); ``topics``: ``{role: topic}``
    (``run_topics``); ``failed_steps``: the steps the node's model refused (int64 array,
    up to ``steps``); ``node_steps``: the steps the node ran in all, when the file knows
    it (format 3, closed), else None; ``relocated``: the ``eha_ros_relocated`` record
    (``previous_path``, ``reason``, ``step``) when the recorder moved the run to this
    file, else None; ``disagreements``: ``{output key: outputs}`` where two topics carrying
    the same quantity of the same step differ (none in a sound file); ``first_step``: the
    steps before the first this holds (0: the run from its start; a window of
    ``iter_run`` holds steps ``first_step + 1`` to ``steps``).

    Output keys are the quantities' names in a one-actuator run, ``<actuator>/<quantity>``
    in a run of several (``outputs.output_key``); ``inputs`` has a stream per input topic
    of the run (``RunInfo.input_topic_table``).
    """

    path: str
    info: RunInfo
    parameters: dict
    parameter_changes: list
    inputs: dict
    output_steps: np.ndarray
    outputs: dict
    steps: int
    complete: bool
    closed: bool
    topics: dict
    failed_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    node_steps: Optional[int] = None
    relocated: Optional[dict] = None
    disagreements: Dict[str, int] = field(default_factory=dict)
    first_step: int = 0


def _read_file(path):
    """Return (metadata, {topic: TopicMessages}, complete) of an MCAP file.

    The file is read record by record (chunk CRCs checked), so a file cut short gives
    every whole record before the cut; ``complete`` says whether its footer was reached.
    """
    with _open(path) as stream:
        try:
            return read_messages(stream)
        except McapReadError as error:
            raise RunFileError('%s is not a readable MCAP file: %s' % (path, error)) from None


def read_info(path, metadata) -> RunInfo:
    """Return the :class:`RunInfo` of a file's metadata records (format 2 or 3).

    :raises RunFileError: if there is none, its format is not one this version reads, or
        it does not parse.
    """
    record = metadata.get(METADATA_NAME)
    if record is None:
        raise RunFileError('%s is not an eha_ros run file (no %r metadata record)'
                           % (path, METADATA_NAME))
    if RUN_KEY not in record:
        if record.get('format') in _JSON_FORMATS:
            raise RunFileError('%s: the run identity does not parse: no %r key'
                               % (path, RUN_KEY))
        raise RunFileError('%s: run file format %s is not supported: this eha_ros reads '
                           'formats %s' % (path, record.get('format', 'unknown'), _READS))
    try:
        info = RunInfo.from_json(record[RUN_KEY])
    except ValueError as error:
        raise RunFileError('%s: the run identity does not parse: %s' % (path, error)) from None
    if str(info.format) not in _JSON_FORMATS:
        raise RunFileError('%s: run file format %d is not supported: this eha_ros reads '
                           'formats %s' % (path, info.format, _READS))
    return info


_READS = '1 to %d' % FORMAT_VERSION
# The formats with the identity as JSON under ``run``.
_JSON_FORMATS = tuple(str(n) for n in range(2, FORMAT_VERSION + 1))
# Format 1 (eha_ros before the outputs table): the identity as text fields, the start
# parameters as /parameter_events message 1, one "output run" row (source 3) for
# joint_states that every other output topic followed by message position.
_FORMAT_1_OUTPUT_RUN = 3


def _format_1(path, record, messages):
    """Return ``(info, rows)`` of a format-1 file, its rows in format 2's terms."""
    try:
        names = json.loads(record['topics'])
        info = RunInfo(
            node=record['node'], version=record.get('version', ''), model=record['model'],
            preset=record['preset'], rate_hz=float(record['rate_hz']),
            dt_s=float(record['dt_s']), substeps=int(record['substeps']),
            sim_time=record['sim_time'] == 'True', parameters={}, topics=names,
            output_topics=describe_topics(
                [topic for topic in OUTPUT_TOPICS if topic.role in names]),
            source=record.get('source', ''), format=1)
    except (KeyError, ValueError, TypeError) as error:
        raise RunFileError('%s: the format 1 run identity does not parse: %s'
                           % (path, error)) from None
    topics = {role: topic for role, (topic, _) in run_topics(info.node, names).items()}
    events = messages.get(topics['parameter_events'], [])
    if not events:
        raise RunFileError('%s holds no start parameters' % path)
    start = decode_parameter_event(events[0][1])[2]
    info.parameters = {name: value for name, value in start.items()
                       if name not in IDENTITY_PARAMETERS}
    rows = []
    for _, data in messages.get(topics['steps'], ()):
        for source, sequence, step in decode_step_table(data):
            if source == _FORMAT_1_OUTPUT_RUN:
                rows.extend((OUTPUT_SOURCE_BASE + i, sequence, step)
                            for i in range(len(info.output_topics)))
            elif not (source == SOURCE_PARAMETERS and sequence == 1):  # the start event
                rows.append((source, sequence, step))
    return info, np.array(rows, dtype=np.int64).reshape(-1, 3)


def run_parts(path) -> List[str]:
    """Return the files that hold the run at ``path``, in order.

    A bag directory: its parts (``bag_directory.bag_parts``). One part of a bag directory:
    the parts up to it (the run as far as that part goes; a part alone does not say
    which step its messages belong to without the messages before it). Any other file:
    itself.

    :raises RunFileError: if the path does not exist or the bag directory is not sound.
    """
    try:
        if os.path.isdir(path):
            return bag_parts(path)
        directory = os.path.dirname(os.path.abspath(path))
        if os.path.exists(os.path.join(directory, METADATA_FILE)):
            parts = bag_parts(directory)
            names = [os.path.basename(part) for part in parts]
            if os.path.basename(path) in names:
                return parts[:names.index(os.path.basename(path)) + 1]
        return [os.fspath(path)]
    except FileNotFoundError as error:
        raise RunFileError('cannot open %s: %s' % (path, error.strerror)) from None
    except (BagDirectoryError, OSError) as error:
        raise RunFileError('%s: %s' % (path, error)) from None


def _read_parts(path):
    """Return ``_read_file``'s (metadata, messages, complete) of every part of a run."""
    metadata, messages, complete = {}, {}, True
    for part in run_parts(path):
        part_metadata, part_messages, part_complete = _read_file(part)
        _merge_metadata(metadata, part_metadata)
        for topic, received in part_messages.items():
            messages.setdefault(topic, []).append(received)
        complete = complete and part_complete
    return metadata, {topic: TopicMessages.join(parts) for topic, parts in messages.items()}, \
        complete


def _merge_metadata(metadata, part_metadata):
    for name, record in part_metadata.items():
        metadata.setdefault(name, record)  # every part repeats the identity
        if name == RELOCATED_NAME:
            metadata[name] = record  # the latest move


@contextlib.contextmanager
def _decode_errors(path):
    """Turn a payload's decoding error (not a file's) into a RunFileError naming ``path``."""
    try:
        yield
    except (RunFileError, McapReadError):
        raise
    except (CdrDecodeError, KeyError, ValueError) as error:
        raise RunFileError('%s: a message does not decode: %s' % (path, error)) from None


def read_run(path) -> Run:
    """
    Load the run at ``path`` (a bag directory, one of its parts, or a file) into a :class:`Run`.

    A file cut short (no index: a copy interrupted, a disk full) is read as far as its
    records are whole; a file whose recorder was killed holds its last committed chunk.
    Either way the run is the steps up to the last mark of the step table. Files of
    format 1 are read too (their outputs aligned with ``joint_states`` by message
    position, as that format defined them).

    :raises RunFileError: if the file cannot be read, is not MCAP, or is not a run file.
    """
    return next(iter_run(path))


def read_run_info(path) -> RunInfo:
    """Return the :class:`RunInfo` of the run at ``path``, reading only its start.

    :raises RunFileError: as :func:`read_run`.
    """
    metadata = _identity(run_parts(path)[0])
    record = metadata.get(METADATA_NAME, {})
    if RUN_KEY not in record and record.get('format') == '1':
        return read_run(path).info  # format 1 keeps part of its identity in messages
    return read_info(path, metadata)


def iter_run(path, window_steps: Optional[int] = None) -> Iterator[Run]:
    """
    Yield the run at ``path`` as consecutive windows of steps, reading it as they go.

    Each window is a :class:`Run` of steps ``first_step + 1`` to ``steps`` (about
    ``window_steps`` of them; default: the whole run in one window): the inputs and
    parameter changes first used by its steps, its failed steps and the outputs of its
    steps. The file is read a few chunks at a time and what a window used is let go, so
    memory is bounded by a window and a batch of chunks, whatever the run's length. A
    window ends at a mark of the step table: every message before a step-table message in
    the file has its rows in that or an earlier step table (the recorder writes in
    order), so the steps up to its mark are known completely. ``complete``, ``closed`` and
    ``node_steps`` are known only when the file is read to its end: the last window
    holds them (the others say ``complete`` and ``closed`` False). A file of format 1 is
    read at once (one window).

    :raises RunFileError: as :func:`read_run`.
    """
    parts = run_parts(path)
    metadata = _identity(parts[0])
    record = metadata.get(METADATA_NAME, {})
    if RUN_KEY not in record and record.get('format') == '1':
        metadata, messages, complete = _read_parts(path)
        with _decode_errors(path):
            info, rows = _format_1(path, metadata[METADATA_NAME], messages)
            yield _load(path, info, _topics(info), messages, complete, rows)
        return
    windows = _Windows(path, read_info(path, metadata), window_steps)
    complete = True
    for part in parts:
        with _open(part) as stream:
            reader = McapStream(stream)
            try:
                with _decode_errors(path):
                    for messages, order in reader:
                        yield from windows.add(messages, order)
            except McapReadError as error:
                raise RunFileError('%s is not a readable MCAP file: %s'
                                   % (part, error)) from None
            _merge_metadata(metadata, reader.metadata)
        complete = complete and reader.complete
    with _decode_errors(path):
        run = windows.window(final=True, complete=complete)
    run.relocated = metadata.get(RELOCATED_NAME)
    yield run


def _open(path):
    try:
        return open(path, 'rb')
    except OSError as error:
        raise RunFileError('cannot open %s: %s' % (path, error.strerror)) from None


def _identity(path):
    """Return the metadata records of ``path`` before its first message (the identity)."""
    with _open(path) as stream:
        reader = McapStream(stream)
        try:
            next(iter(reader), None)
        except McapReadError as error:
            raise RunFileError('%s is not a readable MCAP file: %s' % (path, error)) from None
        return reader.metadata


def _topics(info):
    return {role: topic for role, (topic, _) in run_topics(
        info.node, info.topics, info.output_topic_table(), info.input_topic_table()).items()}


class _Buffer:
    """One topic's messages read and not yet used: those after its first ``base``.

    ``resolved``: the messages (counted from the first) that came before the last step
    table read, whose rows are therefore known.
    """

    def __init__(self):
        self.base = self.count = self.resolved = 0
        self.parts = []

    def add(self, received):
        self.parts.append(received)
        self.count += len(received)

    def messages(self, upto):
        """Return the messages after ``base`` up to message ``upto`` (counted from 1)."""
        joined = TopicMessages.join(self.parts)
        self.parts = [joined]
        return joined.before(upto - self.base)

    def drop(self, upto):
        """Let go of the messages up to message ``upto`` (counted from 1)."""
        if upto > self.base:
            self.parts = [TopicMessages.join(self.parts).since(upto - self.base)]
            self.base = upto


class _Windows:
    """The windows of a run read so far (``iter_run``): messages and rows not yet used."""

    def __init__(self, path, info, window_steps):
        self.path, self.info, self.window_steps = path, info, window_steps
        self.topics = _topics(info)
        self.steps_topic = self.topics['steps']
        self.buffers = {}
        self.sources = {}  # {step-table source: topic of its messages}
        if info.format < 4:
            inputs = {source: undecodable_role(role) if raw else role
                      for source, (role, raw) in _FORMAT_3_INPUT_SOURCES.items()}
        else:
            inputs = {INPUT_SOURCE_BASE + 2 * i + raw:
                      undecodable_role(topic.role) if raw else topic.role
                      for i, topic in enumerate(info.input_topic_table()) for raw in (0, 1)}
        inputs[SOURCE_PARAMETERS] = 'parameter_events'
        self.outputs = {OUTPUT_SOURCE_BASE + i: topic.role
                        for i, topic in enumerate(info.output_topic_table())}
        for source, role in {**inputs, **self.outputs}.items():
            self.sources[source] = self.topics[role]
            self.buffers[self.topics[role]] = _Buffer()
        self.input_sources = np.array(sorted(inputs), np.int64)
        self.carried = {}  # {output source: its run start (sequence, step) in effect}
        self.rows = []  # step-table rows not yet used (arrays of (source, sequence, step))
        self.first = self.mark = 0
        self.closed = False

    def add(self, messages, order):
        """Take one batch of a part; yield the windows it completes."""
        tables = messages.get(self.steps_topic)
        last_table = int(order[self.steps_topic].max()) if tables is not None else None
        for topic, received in messages.items():
            buffer = self.buffers.get(topic)
            if buffer is None:
                continue
            if last_table is not None:  # what came before the last table is resolved
                buffer.resolved = buffer.count + int(np.count_nonzero(order[topic] < last_table))
            buffer.add(received)
        if tables is None:
            return
        for topic, buffer in self.buffers.items():  # nothing in this batch: all resolved
            if topic not in messages:
                buffer.resolved = buffer.count
        rows = np.concatenate([step_table_rows(data) for _, data in tables]).astype(np.int64)
        self.rows.append(rows)
        sources = rows[:, 0]
        marks = rows[(sources == SOURCE_MARK) | (sources == SOURCE_END), 2]
        if len(marks):
            self.mark = max(self.mark, int(marks.max()))
        self.closed = self.closed or bool((sources == SOURCE_END).any())
        if self.window_steps is not None and self.mark - self.first >= self.window_steps:
            yield self.window()

    def window(self, final=False, complete=False) -> Run:
        """Return the window of steps ``first + 1`` to the last mark, and let it go.

        Its rows keep their order (the order the node took the inputs of a role from
        its two channels), their sequences counted from the window's first message.
        """
        rows = np.concatenate(self.rows) if self.rows else np.zeros((0, 3), np.int64)
        sources, mark = rows[:, 0], self.mark
        # Inputs and changes first used after the mark wait for a later window; so does an
        # output run start of a message after the last step table (none in a sound file).
        pending = np.isin(sources, self.input_sources) & (rows[:, 2] >= mark)
        used = rows.copy()
        carried, messages = [], {}
        for source, topic in self.sources.items():
            buffer = self.buffers[topic]
            mine = sources == source
            if source in self.outputs:
                pending |= mine & (rows[:, 1] > buffer.resolved)
                if source in self.carried:  # the run the window's first message continues
                    sequence, step = self.carried[source]
                    carried.append((source, 1, step + buffer.base + 1 - sequence))
                starts = rows[mine & ~pending]
                if len(starts):
                    self.carried[source] = (int(starts[-1, 1]), int(starts[-1, 2]))
                upto = buffer.resolved
            else:
                taken = rows[mine & ~pending, 1]
                upto = int(taken.max()) if len(taken) else buffer.base
            messages[topic] = buffer.messages(upto)
            used[mine, 1] -= buffer.base
            buffer.drop(upto)
        keep = ~pending & (sources != SOURCE_MARK) & (sources != SOURCE_END)
        end = (SOURCE_END if final and self.closed else SOURCE_MARK, 0, mark)
        used = np.concatenate([np.array(carried, np.int64).reshape(-1, 3), used[keep],
                               np.array([end], np.int64)])
        self.rows = [rows[pending]]
        run = _load(self.path, self.info, self.topics, messages, complete and final, used,
                    first_step=self.first)
        if not final:
            run.closed = False
        self.first = mark
        return run


def _message_steps(starts, count):
    """Return the step of each of ``count`` messages from ``[(sequence, step)]`` run starts."""
    steps = np.full(count, -1, dtype=np.int64)
    for (sequence, step), following in zip(starts, starts[1:] + [(None, None)]):
        end = count if following[0] is None else min(count, following[0] - 1)
        if sequence <= end:
            steps[sequence - 1:end] = np.arange(step, step + end - sequence + 1)
    return steps


def _input_streams(info, topics, messages, rows, steps):
    """Return ``{role: InputStream}`` of the input rows of ``rows`` (an (n, 3) array).

    The rows of one role (its topic's and its undecodable channel's) in their order; a
    row whose message is not in the file, or used only by steps after the last mark
    (``steps``), is left out.
    """
    input_table = info.input_topic_table()
    if info.format < 4:
        sources = _FORMAT_3_INPUT_SOURCES
    else:
        sources = {INPUT_SOURCE_BASE + 2 * i + raw: (topic.role, bool(raw))
                   for i, topic in enumerate(input_table) for raw in (0, 1)}
    inputs = {topic.role: InputStream() for topic in input_table}
    by_role = {}
    for source, (role, undecodable) in sources.items():
        by_role.setdefault(role, []).append((source, undecodable))
    for role, channels in by_role.items():
        mine = np.isin(rows[:, 0], [source for source, _ in channels])
        table = rows[mine]
        keep = np.zeros(len(table), dtype=bool)
        times = np.zeros(len(table), dtype=np.int64)
        data = [None] * len(table)
        undecodable_rows = np.zeros(len(table), dtype=bool)
        for source, undecodable in channels:
            received = messages.get(topics[undecodable_role(role) if undecodable else role])
            count = len(received) if received is not None else 0
            at = np.flatnonzero((table[:, 0] == source) & (table[:, 1] <= count)
                                & (table[:, 2] < steps))
            if not len(at):
                continue
            taken = received.take(table[at, 1] - 1)
            keep[at], times[at], undecodable_rows[at] = True, taken.log_time, undecodable
            for k, (_, payload) in zip(at.tolist(), taken):
                data[k] = decode_uint8_multi_array(payload) if undecodable else payload
        stream = inputs[role]
        stream.receive_time_ns = times[keep].tolist()
        stream.steps_done = table[keep, 2].tolist()
        stream.data = [payload for payload, kept in zip(data, keep.tolist()) if kept]
        stream.undecodable = undecodable_rows[keep].tolist()
    return inputs


def _load(path, info, topics, messages, complete, rows, first_step=0):
    from .output_messages import decode_outputs  # it imports this module's decoders
    sources = rows[:, 0]
    ends = sources == SOURCE_END
    closed = bool(ends.any())
    marks = rows[(sources == SOURCE_MARK) | ends, 2]
    steps = int(marks[-1]) if len(marks) else 0
    # From format 3 on every mark holds the node's own step count (published or not,
    # failed or not), so the end row is the number of steps the node ran.
    node_steps = steps if closed and info.format >= 3 else None

    output_topics = info.output_topic_table()
    inputs = _input_streams(info, topics, messages, rows, steps)
    events = messages.get(topics['parameter_events'], [])
    changes = [(step, *events[sequence - 1])
               for _, sequence, step in rows[sources == SOURCE_PARAMETERS].tolist()
               if sequence <= len(events) and step < steps]
    changes = [(step, time_ns, decode_parameter_event(data)[3])
               for step, time_ns, data in changes]
    failed = []
    if info.format >= 3:
        for _, count, step in rows[sources == SOURCE_FAILED].tolist():
            failed.extend(range(step, min(step + count, steps + 1)))
    run_starts = {index: rows[sources == OUTPUT_SOURCE_BASE + index, 1:].tolist()
                  for index in range(len(output_topics))}

    # Each output topic's messages belong to the steps its own rows say; the run's output
    # steps are those every topic has, up to the last mark.
    per_topic = []
    common = None
    for index, topic in enumerate(output_topics):
        received = messages.get(topics[topic.role]) or TopicMessages.join([])
        message_steps = _message_steps(run_starts[index], len(received))
        valid = (message_steps > 0) & (message_steps <= steps)
        per_topic.append((topic, received, message_steps))
        present = _unique(message_steps[valid])[0]
        common = present if common is None else np.intersect1d(common, present,
                                                               assume_unique=True)
    output_steps = np.zeros(0, np.int64) if common is None else common.astype(np.int64)
    outputs, disagreements = {}, {}
    actuators = info.actuator_set()
    flags = {row.name for topic in output_topics for row in topic.outputs if row.is_bool}
    for number, (topic, received, message_steps) in enumerate(per_topic):
        index = _positions(message_steps, output_steps)
        decoded = decode_outputs(topic, received.take(index), actuators.prefixed)
        if number == 0:
            outputs['output_time_ns'] = received.log_time[index]
        for key in decoded or output_keys(topic, actuators):
            values = decoded.get(key, ())
            values = np.asarray(values, dtype=np.int64 if key == 'stamp_ns'
                                else bool if key.rpartition('/')[2] in flags else float)
            if key not in outputs:
                outputs[key] = values
            elif key != 'stamp_ns':
                # The same quantity on two topics (actuator_states and friction/torque):
                # both were encoded from one state, so they must agree bit for bit.
                same = (values == outputs[key]) | (values != values) & (
                    outputs[key] != outputs[key])
                disagreements[key] = disagreements.get(key, 0) + int(np.count_nonzero(~same))
    outputs.setdefault('stamp_ns', np.zeros(0, dtype=np.int64))
    return Run(path=path, info=info, parameters=info.all_parameters(),
               parameter_changes=changes, inputs=inputs, output_steps=output_steps,
               outputs=outputs, steps=steps, complete=complete, closed=closed, topics=topics,
               failed_steps=np.array(sorted(set(failed)), dtype=np.int64),
               node_steps=node_steps, disagreements=disagreements, first_step=first_step)


def output_keys(topic: OutputTopic, actuators: Actuators) -> List[str]:
    """Return the output keys the messages of ``topic`` carry in a run of ``actuators``."""
    if topic.actuator or topic.msg_type != _JOINT_STATE:
        return [output_key(topic.actuator, row.name) for row in topic.outputs]
    return [actuators.key(i, row.name) for i in range(len(actuators)) for row in topic.outputs]


def _unique(values):
    """Return ``np.unique(values, return_index=True)``, at once when they increase."""
    if len(values) < 2 or (values[1:] > values[:-1]).all():  # a sound file's steps
        return values, np.arange(len(values))
    return np.unique(values, return_index=True)


def _positions(message_steps, wanted):
    """Return the index of the message of each step of ``wanted`` (first one of a step)."""
    steps, first = _unique(message_steps)
    return first[np.searchsorted(steps, wanted)]
