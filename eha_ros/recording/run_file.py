"""The eha_ros run file's readers: a run's parts, its identity, the run read at once.

A run (``eha_ros.recording.run_format``: what it holds, docs/run_file.md: the format) is
a bag directory of split parts or one file. :func:`run_parts` finds the files of a run,
:func:`read_info` its identity (:class:`RunInfo`), :func:`read_run` loads it into a
:class:`Run` (numpy arrays) at once and :func:`load_run` turns messages and step-table
rows into one; ``eha_ros.recording.run_stream.iter_run`` reads a run in windows of
steps with them. Files of formats 1 to :data:`FORMAT_VERSION` are read, others refused
with a :class:`RunFileError`. The names of the format are re-exported here for the
programs that read runs.
"""

import contextlib
import json
import os
from typing import Dict, List, Tuple

import numpy as np

from .bag_directory import bag_parts, BagDirectoryError, METADATA_FILE
from .cdr import (CdrDecodeError, CdrReader, decode_parameter_event, decode_step_table,
                  decode_uint8_multi_array, step_table_rows)
from .mcap_messages import McapReadError, McapStream, read_messages, TopicMessages
from .run_format import (
    describe_topics, DIAGNOSTICS_TOPIC, EVENT_SOURCES, FORMAT_3_INPUT_SOURCES, FORMAT_VERSION,
    GAP_NAME, IDENTITY_PARAMETERS, INPUT_LOSSES_NAME, INPUT_SOURCE_BASE, InputStream,
    METADATA_NAME, output_keys, OUTPUT_SOURCE_BASE, PARAMETER_EVENTS_TOPIC,
    RECORD_TOPIC_LOSSES_NAME, RELOCATED_NAME, Run, RUN_KEY, RunFileError, RunInfo,
    SOURCE_COMMAND, SOURCE_COMMAND_UNDECODABLE, SOURCE_END, SOURCE_FAILED, SOURCE_LOAD,
    SOURCE_LOAD_UNDECODABLE, SOURCE_MARK, SOURCE_PARAMETERS, SOURCE_RESUMED, TABLE_PERIOD_S,
    undecodable_role)
from .run_format import run_topics, steps_topic
from ..model.outputs import OUTPUT_TOPICS

__all__ = [
    'DIAGNOSTICS_TOPIC', 'FORMAT_VERSION', 'GAP_NAME', 'IDENTITY_PARAMETERS',
    'INPUT_LOSSES_NAME', 'INPUT_SOURCE_BASE', 'InputStream', 'METADATA_NAME',
    'OUTPUT_SOURCE_BASE', 'PARAMETER_EVENTS_TOPIC', 'RELOCATED_NAME', 'Run', 'RunFileError',
    'RunInfo', 'SOURCE_COMMAND', 'SOURCE_COMMAND_UNDECODABLE', 'SOURCE_END', 'SOURCE_FAILED',
    'SOURCE_LOAD', 'SOURCE_LOAD_UNDECODABLE', 'SOURCE_MARK', 'SOURCE_PARAMETERS',
    'SOURCE_RESUMED', 'TABLE_PERIOD_S', 'RunEnd', 'decode_errors', 'describe_topics',
    'load_run', 'merge_metadata', 'open_part', 'output_keys', 'part_identity', 'read_info',
    'read_run', 'read_run_info', 'run_parts', 'run_segments', 'run_topic_names', 'run_topics',
    'steps_topic', 'undecodable_role',
]


def _read_file(path):
    """Return (metadata, {topic: TopicMessages}, complete) of an MCAP file.

    The file is read record by record (chunk CRCs checked), so a file cut short gives
    every whole record before the cut; ``complete`` says whether its footer was reached.
    """
    with open_part(path) as stream:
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


def _read_parts(parts):
    """Return ``_read_file``'s (metadata, messages, complete) of ``parts``, in order."""
    metadata, messages, complete = {}, {}, True
    for part in parts:
        part_metadata, part_messages, part_complete = _read_file(part)
        merge_metadata(metadata, part_metadata)
        for topic, received in part_messages.items():
            messages.setdefault(topic, []).append(received)
        complete = complete and part_complete
    return metadata, {topic: TopicMessages.join(parts) for topic, parts in messages.items()}, \
        complete


def merge_metadata(metadata, part_metadata):
    """Add a later part's metadata records to ``metadata`` (the run's so far).

    Every part repeats the identity (the first is kept); of a moved run's and of the
    input losses (the inputs' and the recorded extras') the latest record counts.
    """
    for name, record in part_metadata.items():
        metadata.setdefault(name, record)
        if name in (RELOCATED_NAME, INPUT_LOSSES_NAME, RECORD_TOPIC_LOSSES_NAME):
            metadata[name] = record


@contextlib.contextmanager
def decode_errors(path):
    """Turn a payload's decoding error (not a file's) into a RunFileError naming ``path``."""
    try:
        yield
    except (RunFileError, McapReadError):
        raise
    except (CdrDecodeError, KeyError, ValueError) as error:
        raise RunFileError('%s: a message does not decode: %s' % (path, error)) from None


def open_part(path):
    """Open a part to read; a failure is a RunFileError naming it."""
    try:
        return open(path, 'rb')
    except OSError as error:
        raise RunFileError('cannot open %s: %s' % (path, error.strerror)) from None


def part_identity(path):
    """Return the metadata records of ``path`` before its first message (the identity)."""
    with open_part(path) as stream:
        reader = McapStream(stream)
        try:
            next(iter(reader), None)
        except McapReadError as error:
            raise RunFileError('%s is not a readable MCAP file: %s' % (path, error)) from None
        return reader.metadata


def run_topic_names(info) -> Dict[str, str]:
    """Return ``{role: topic}`` of every topic of the run ``info`` describes."""
    return {role: topic for role, (topic, _) in run_topics(
        info.node, info.topics, info.output_topic_table(), info.input_topic_table()).items()}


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
        sources = FORMAT_3_INPUT_SOURCES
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
        ages = np.zeros(len(table), dtype=np.int64)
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
            ages[at] = taken.log_time - taken.publish_time
            for k, (_, payload) in zip(at.tolist(), taken):
                data[k] = decode_uint8_multi_array(payload) if undecodable else payload
        stream = inputs[role]
        stream.receive_time_ns = times[keep].tolist()
        stream.age_ns = ages[keep].tolist()
        stream.steps_done = table[keep, 2].tolist()
        stream.data = [payload for payload, kept in zip(data, keep.tolist()) if kept]
        stream.undecodable = undecodable_rows[keep].tolist()
    return inputs


def load_run(path, info, topics, messages, complete, rows, first_step=0) -> Run:
    """Return the :class:`Run` of ``messages`` (``{topic: TopicMessages}``) and ``rows``.

    ``rows``: the step-table rows that describe them, an (n, 3) array (sequences counted
    from the first of ``messages`` of each topic), ending with a mark or end row; the run
    is the steps up to the last of those (steps ``first_step + 1`` on).
    """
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
    events = []
    if info.format >= 4:
        is_input = sources >= INPUT_SOURCE_BASE
        before = np.cumsum(is_input) - is_input  # the input rows before each row
        for r in np.flatnonzero(np.isin(sources, list(EVENT_SOURCES))).tolist():
            if rows[r, 2] < steps:
                events.append((int(rows[r, 2]), EVENT_SOURCES[int(sources[r])],
                               int(rows[r, 1]), int(before[r])))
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
               node_steps=node_steps, disagreements=disagreements, first_step=first_step,
               events=events)


def _unique(values):
    """Return ``np.unique(values, return_index=True)``, at once when they increase."""
    if len(values) < 2 or (values[1:] > values[:-1]).all():  # a sound file's steps
        return values, np.arange(len(values))
    return np.unique(values, return_index=True)


def _positions(message_steps, wanted):
    """Return the index of the message of each step of ``wanted`` (first one of a step)."""
    steps, first = _unique(message_steps)
    return first[np.searchsorted(steps, wanted)]


def run_segments(parts) -> Tuple[dict, List[Tuple[List[str], Dict[str, dict]]]]:
    """Return ``(identity, segments)`` of a run's ``parts``.

    ``identity``: the first part's metadata records before its first message. A segment
    is the parts recorded without a gap, ``(parts, {gap record name: record})``: the
    first holds no gap record, each later one begins at a part that holds gap records
    no earlier part held (the recorder resumed there after a gap: its step table counts
    the messages again from that part on).
    """
    identity, segments, seen = None, [], set()
    for part in parts:
        metadata = part_identity(part)
        if identity is None:
            identity = metadata
        new = {name: record for name, record in metadata.items()
               if name.startswith(GAP_NAME + '_') and name not in seen}
        seen.update(new)
        if new and segments:
            segments.append(([part], new))
        elif segments:
            segments[-1][0].append(part)
        else:
            segments.append(([part], {}))
    return identity, segments


def _timing_value(data, node, key):
    """Return the value ``key`` of ``node``'s timing status in a ``DiagnosticArray``."""
    reader = CdrReader(data)
    reader.i32()  # the header's stamp and frame_id
    reader.u32()
    reader.string()
    for _ in range(reader.u32()):
        reader.u8()
        name = reader.string()
        reader.string()
        reader.string()
        values = {}
        for _ in range(reader.u32()):
            value_key = reader.string()
            values[value_key] = reader.string()
        if name == node + ': timing':
            return values.get(key)
    return None


class RunEnd:
    """What a reader learns only at the end of a run: the last window's extra facts.

    Fed with every batch of messages (:meth:`messages`) and the metadata of every part
    (``metadata``, merged by :func:`merge_metadata`); :meth:`scan_gaps` reads the
    segments after the first, :meth:`finish` sets the facts on the run's last window.
    """

    def __init__(self, info: RunInfo) -> None:
        """Start for the run ``info``; nothing read yet."""
        self.info = info
        self.topics = run_topic_names(info)
        self.metadata: Dict[str, dict] = {}
        self.last_diagnostics = None
        self.gaps: List[dict] = []
        self.mark = None  # the last mark after the gaps
        self.closed = False
        self.complete = True
        self.record_topics = {extra['topic']: 0 for extra in info.record_topics}

    def messages(self, messages) -> None:
        """Take one batch ``{topic: TopicMessages}``: the node's last timing report.

        The recorded extras' messages are counted.
        """
        received = messages.get(self.topics['diagnostics'])
        if received is not None and len(received):
            self.last_diagnostics = received[len(received) - 1][1]
        for topic in self.record_topics:
            received = messages.get(topic)
            if received is not None:
                self.record_topics[topic] += len(received)

    def scan_gaps(self, path, segments, last_mark) -> None:
        """Read the segments after the first (their step tables only): the gaps."""
        mark = last_mark
        steps = self.topics['steps']
        for parts, records in segments:
            resumed, segment_mark = None, mark
            for part in parts:
                with open_part(part) as stream:
                    reader = McapStream(stream)
                    try:
                        with decode_errors(path):
                            for messages, _ in reader:
                                self.messages(messages)
                                for _, data in messages.get(steps, ()):
                                    rows = step_table_rows(data)
                                    sources = rows[:, 0]
                                    at = np.flatnonzero(sources == SOURCE_RESUMED)
                                    if resumed is None and len(at):
                                        resumed = int(rows[at[0], 2])
                                    ends = (sources == SOURCE_MARK) | (sources == SOURCE_END)
                                    if ends.any():
                                        segment_mark = max(segment_mark, int(rows[ends, 2].max()))
                                    self.closed = self.closed or bool(
                                        (sources == SOURCE_END).any())
                    except McapReadError as error:
                        raise RunFileError('%s is not a readable MCAP file: %s'
                                           % (part, error)) from None
                    merge_metadata(self.metadata, reader.metadata)
                    self.complete = self.complete and reader.complete
            self.gaps.append({
                'first_step': mark + 1, 'last_step': mark if resumed is None else resumed,
                'reason': '; '.join(str(record.get('reason', '')) for _, record in
                                    sorted(records.items()))})
            mark = segment_mark
        self.mark = mark

    def finish(self, run: Run) -> Run:
        """Set the facts known at the end on ``run``, the run's last window."""
        run.relocated = self.metadata.get(RELOCATED_NAME)
        run.input_losses = self._totals(run, INPUT_LOSSES_NAME)
        run.record_topic_losses = self._totals(run, RECORD_TOPIC_LOSSES_NAME)
        run.record_topics = dict(self.record_topics)
        if self.last_diagnostics is not None:
            with decode_errors(run.path):
                skipped = _timing_value(self.last_diagnostics, self.info.node, 'skipped_steps')
            run.skipped_steps = int(skipped) if skipped is not None else 0
        if self.gaps:
            run.gaps = self.gaps
            run.recorded_steps = self.mark
            run.closed = self.closed
            run.complete = run.complete and self.complete
            run.node_steps = self.mark if self.closed and self.info.format >= 3 else None
        return run

    def _totals(self, run, name):
        """Return the non-zero ``totals`` of the loss record ``name`` (empty without it)."""
        losses = self.metadata.get(name)
        if losses is None:
            return {}
        try:
            totals = json.loads(losses.get('totals', '{}'))
            return {str(key): int(value) for key, value in totals.items() if int(value)}
        except (ValueError, TypeError, AttributeError) as error:
            raise RunFileError('%s: the %s record does not parse: %s'
                               % (run.path, name, error)) from None


def _table_rows(messages, topic):
    """Return the rows of every step table of ``messages`` on ``topic``, one array."""
    tables = messages.get(topic)
    if tables is None or not len(tables):
        return np.zeros((0, 3), np.int64)
    return np.concatenate([step_table_rows(data) for _, data in tables]).astype(np.int64)


def read_run(path) -> Run:
    """
    Load the run at ``path`` (a bag directory, one of its parts, or a file) into a :class:`Run`.

    A file cut short (no index: a copy interrupted, a disk full) is read as far as its
    records are whole; a file whose recorder was killed holds its last committed chunk.
    Either way the run is the steps up to the last mark of the step table (before the
    first recording gap, if any). Files of format 1 are read too (their outputs aligned
    with ``joint_states`` by message position, as that format defined them). The whole
    run is in memory at once: ``run_stream.iter_run`` reads it in windows.

    :raises RunFileError: if the file cannot be read, is not MCAP, or is not a run file.
    """
    identity, segments = run_segments(run_parts(path))
    metadata, messages, complete = _read_parts(segments[0][0])
    record = metadata.get(METADATA_NAME, {})
    with decode_errors(path):
        if RUN_KEY not in record and record.get('format') == '1':
            info, rows = _format_1(path, record, messages)
        else:
            info = read_info(path, identity)
        topics = run_topic_names(info)
        if info.format != 1:
            rows = _table_rows(messages, topics['steps'])
        run = load_run(path, info, topics, messages, complete, rows)
    end = RunEnd(info)
    end.metadata = metadata
    end.messages(messages)
    if len(segments) > 1:
        end.scan_gaps(path, segments[1:], run.steps)
    return end.finish(run)


def read_run_info(path) -> RunInfo:
    """Return the :class:`RunInfo` of the run at ``path``, reading only its start.

    :raises RunFileError: as :func:`read_run`.
    """
    metadata = part_identity(run_parts(path)[0])
    record = metadata.get(METADATA_NAME, {})
    if RUN_KEY not in record and record.get('format') == '1':
        return read_run(path).info  # format 1 keeps part of its identity in messages
    return read_info(path, metadata)
