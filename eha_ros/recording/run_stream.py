"""A run read in windows of steps, with bounded memory: :func:`iter_run`.

``eha_replay`` reads a run of hours this way: a few chunks at a time, each window of
steps handed on and let go before the next (docs/run_file.md, "Reading a run back",
says why a window boundary changes nothing). The files, the identity and the decoding of
a window's messages into a :class:`Run` are ``eha_ros.recording.run_file``'s.
"""

from typing import Iterator, Optional

import numpy as np

from .cdr import step_table_rows
from .mcap_messages import McapReadError, McapStream, TopicMessages
from .run_file import (decode_errors, load_run, merge_metadata, open_part, read_info,
                       read_run, run_parts, run_segments, run_topic_names, RunEnd)
from .run_format import (EVENT_SOURCES, FORMAT_3_INPUT_SOURCES, INPUT_SOURCE_BASE, METADATA_NAME,
                         OUTPUT_SOURCE_BASE, Run, RUN_KEY, RunFileError, SOURCE_END,
                         SOURCE_MARK, SOURCE_PARAMETERS, undecodable_role)

__all__ = ['iter_run']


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
    order), so the steps up to its mark are known completely. ``complete``, ``closed``,
    ``node_steps``, ``relocated`` and what the node did not do as asked (``input_losses``,
    ``skipped_steps``, ``gaps``) are known only when the file is read to its end: the last
    window holds them (the others say ``complete`` and ``closed`` False). The windows
    stop at the first recording gap (``Run.gaps``). A file of format 1 is read at once
    (one window).

    :raises RunFileError: as :func:`read_run`.
    """
    identity, segments = run_segments(run_parts(path))
    record = identity.get(METADATA_NAME, {})
    if RUN_KEY not in record and record.get('format') == '1':
        yield read_run(path)
        return
    info = read_info(path, identity)
    windows, end = _Windows(path, info, window_steps), RunEnd(info)
    complete = True
    for part in segments[0][0]:
        with open_part(part) as stream:
            reader = McapStream(stream)
            try:
                with decode_errors(path):
                    for messages, order in reader:
                        end.messages(messages)
                        yield from windows.add(messages, order)
            except McapReadError as error:
                raise RunFileError('%s is not a readable MCAP file: %s'
                                   % (part, error)) from None
            merge_metadata(end.metadata, reader.metadata)
        complete = complete and reader.complete
    if len(segments) > 1:
        end.scan_gaps(path, segments[1:], windows.mark)
    with decode_errors(path):
        run = windows.window(final=True, complete=complete)
    yield end.finish(run)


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
        self.topics = run_topic_names(info)
        self.steps_topic = self.topics['steps']
        self.buffers = {}
        self.sources = {}  # {step-table source: topic of its messages}
        if info.format < 4:
            inputs = {source: undecodable_role(role) if raw else role
                      for source, (role, raw) in FORMAT_3_INPUT_SOURCES.items()}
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
        # What acts between two steps: waits with the inputs for the window of its step.
        self.input_sources = np.array(sorted([*inputs, *EVENT_SOURCES]), np.int64)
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
        run = load_run(self.path, self.info, self.topics, messages, complete and final, used,
                       first_step=self.first)
        if not final:
            run.closed = False
        self.first = mark
        return run
