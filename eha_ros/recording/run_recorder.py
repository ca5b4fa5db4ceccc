"""The run recorder: the ``eha`` node's recorder hook, writing one run file (MCAP).

:class:`RunRecorder` implements the hook described in ``eha_ros.ros.node`` (``on_start``,
``on_input``, ``on_step``, ``on_step_failed``, ``on_steps_done``, ``on_diagnostics``,
``on_parameters``, ``close``, ``diagnostic_status``) and writes the run-file format of
``eha_ros.recording.run_file`` (``docs/run_file.md``) with
``eha_ros.recording.mcap_writer.BagWriter``. It never looks at a topic name: the node hands
every message with its role (``command``, an output topic's role from
``eha_ros.outputs``...) and its step.

What a run keeps after SIGINT, SIGKILL, a full disk or a file moved away is described
in docs/recording.md.
"""

from collections import deque
import dataclasses
import json
import os
import threading
import time
from typing import Dict, Mapping

from .bag_directory import bag_parts, BagDirectoryWriter
from .cdr import (encode_float64, encode_parameter_event, encode_step_table,
                  encode_uint8_multi_array)
from .input_messages import clean_payload
from .mcap_reader import finish_truncated_bag
from .mcap_writer import BagFileGoneError, BagWriter
from .output_messages import FleetEncoder, run_output_topics
from .run_format import (
    describe_topics, EVENT_KINDS, GAP_NAME, IDENTITY_PARAMETERS, INPUT_LOSSES_NAME,
    INPUT_SOURCE_BASE, METADATA_NAME, OUTPUT_SOURCE_BASE, RECORD_TOPIC_LOSSES_NAME,
    RELOCATED_NAME, RUN_KEY, run_topics,
    RunInfo, SOURCE_END, SOURCE_FAILED, SOURCE_MARK, SOURCE_PARAMETERS, SOURCE_RESUMED,
    TABLE_PERIOD_S, undecodable_role)
from .status_levels import ERROR, OK, WARN
from .. import __version__
from ..model.actuators import Actuators
from ..model.fleet import write_state
from ..model.layout import new_arrays

__all__ = ['MAX_QUEUED', 'RESUME_FREE_BYTES', 'RESUME_RETRY_S', 'RunRecorder',
           'UNREAD', 'WRITER_PERIOD_S', 'bag_custom_data', 'record_simulation',
           'run_file_path', 'run_metadata']

WRITER_PERIOD_S = 0.05
# Messages the writer may fall behind by (about 25 s of a 1 kHz run) before dropping.
MAX_QUEUED = 200_000
_WRITE_BATCH = 256
_NS = 10 ** 9
_TABLE_PERIOD_NS = int(TABLE_PERIOD_S * _NS)
_BAG_INFO_KEYS = ('format', 'source', 'version', 'node', 'model', 'preset', 'rate_hz',
                  'dt_s', 'substeps', 'sim_time')
# Attempts at moving the run to a new file in a row before giving up (each one a new name).
_RELOCATE_ATTEMPTS = 3
# Wall time between two tries of opening a new part after a failed write (a full disk),
# and the free space a try needs (so that a nearly full disk does not make a new part
# for every chunk that fails).
RESUME_RETRY_S = 1.0
RESUME_FREE_BYTES = 256 * 1024
# The writer behind by more than this share of ``max_queued``: the status is WARN.
_BEHIND_WARN_SHARE = 0.1
_RESUME = object()  # queued at a resume: what was queued before it belongs to the gap
UNREAD = object()  # on_input's clean: the payload not decoded by the caller


def run_metadata(info: RunInfo) -> Dict[str, Dict[str, str]]:
    """
    Return the run file's own metadata record ``{'eha_ros': {key: text}}`` for ``info``.

    ``format`` and ``run``, the identity as JSON (``RunInfo.to_json``). The ``rosbag2``
    record is the bag writer's (see :func:`bag_custom_data`).
    """
    return {METADATA_NAME: {'format': str(info.format), RUN_KEY: info.to_json()}}


def bag_custom_data(info: RunInfo) -> Dict[str, str]:
    """Return a few identity fields as strings, for ``ros2 bag info``'s ``custom_data``.

    A view for rosbag2's tools; eha_ros itself reads the ``run`` JSON.
    """
    return {key: str(getattr(info, key)) for key in _BAG_INFO_KEYS}


class RunRecorder:
    """
    Record one run to ``path``.

    Cost and threading. The hook runs in the node's executor thread at 1 kHz, so a call only
    appends ``(channel, bytes, log time)`` to a queue (and a step-table row where one is
    due); a writer thread drains the queue every ``WRITER_PERIOD_S`` into the bag. Only the
    thread that writes the bag ever closes it: when the queue overflows (``max_queued``),
    the executor thread stops queueing and flags it, and the writer thread closes the file at
    its next batch; every counter is written by one thread only. Writing
    inline would be cheaper in total CPU but puts the bag's chunk commit (compression and
    write, about 4 ms every 0.5 s, measured) inside a model tick; the thread moves it out
    (``bench/recording_cost.py``). ``eha_sim --mcap`` records offline with
    ``threaded=False``.

    A write that fails in a bag directory (a full disk) does not end the recording: the
    open part is given up as its last commit left it, what was queued is dropped and
    counted, and every ``RESUME_RETRY_S`` the writer tries to open a new part (when the
    disk has ``RESUME_FREE_BYTES`` free). Once it
    can, the next hook call begins the recording again there: a step-table row
    ``(SOURCE_RESUMED, gap, steps done)`` and a metadata record ``eha_ros_gap_<gap>``
    say where, and the step table counts the messages again from that part on
    (docs/run_file.md, "Gaps"). A single-file run (``eha_sim --mcap``) stops instead.

    Inputs: a payload that a strict reader decodes as the input's type goes on the input's
    channel (``input_messages.clean_payload``: a plain ``Float64``, or a ``JointState`` or
    ``Float64MultiArray``, without the padding a serializer may append after it); any
    other (a wrong length, another encapsulation) on the input's ``undecodable`` channel,
    wrapped as the bytes of a ``std_msgs/msg/UInt8MultiArray``, so that strict
    readers decode every message of the file and the bytes are kept as received.

    :param path: a bag directory (``eha_node``: split parts as ``ros2 bag record``
        writes them, ``bag_directory.BagDirectoryWriter``) or, ending in ``.mcap``, one
        file (``eha_sim --mcap``); created at ``on_start``.
    :param max_duration_s: a bag directory's part length [s] of log time (0: no limit).
    :param max_size_mb: a bag directory's part size [MB] (0: no limit).
    :param threaded: write from a writer thread (the node) or inline (offline runs).
    :param source: ``eha_node`` or ``eha_sim``, stored in the identity.
    :param chunk_seconds: the bag's chunk length (the SIGKILL loss bound).
    :param max_queued: messages the writer thread may fall behind by before the
        recording stops (``MAX_QUEUED``).
    """

    def __init__(self, path, *, threaded: bool = True, source: str = 'eha_node',
                 chunk_seconds: float = 0.5, max_queued: int = MAX_QUEUED,
                 max_duration_s: float = 0.0, max_size_mb: float = 0.0) -> None:
        """Prepare; nothing is opened before ``on_start``."""
        self.path = os.fspath(path)
        self._directory = not self.path.endswith('.mcap')
        self._limits = {'max_duration_ns': int(max_duration_s * 1e9),
                        'max_size_bytes': int(max_size_mb * 1e6)}
        self.error = None  # text of the failure that stopped the recording
        self.written = 0  # messages handed to the bag (writer side only)
        self._threaded = threaded
        self._source = source
        self._chunk_seconds = chunk_seconds
        self._max_queued = max_queued
        self._bag = None
        self._node = ''
        self._queue = deque()
        self._thread = None
        self._stop = threading.Event()
        self._overflow = None  # set by the caller's thread; the writer acts on it
        # Each counter has one writing thread: the caller's (the node's executor) or the
        # writer's; ``dropped`` adds them.
        self._dropped_by_caller = 0
        self._dropped_by_writer = 0
        self._rows = []
        self._counts = {}
        self._channels = {}  # role -> channel
        self._output_sources = {}  # output role -> step-table source
        self._inputs = {}  # input role -> (message type, step-table source)
        self._last_output_step = {}  # output role -> its last step
        self._last_step = 0
        self._last_time_ns = 0
        self._next_table_ns = 0  # steady clock [ns]
        self._next_table_log_ns = None  # log time [ns]: set at the first message
        self._failed_row = None  # the open run of failed steps in ``_rows``: [6, count, first]
        self._started = False
        self._closed = False
        self.notes = []  # problems met after the failure (closing or repairing the file)
        # (old path, new path, what happened, step) per move to a new file (writer side).
        self.relocations = []
        # Gaps (a failed write, then a new part). Writer side: how many began and how many
        # have a new part to go on in, the reason of the last, the tries; the gaps as
        # (reason, first part after it); whether what is queued is still the gap's.
        self._gaps_begun = self._gaps_resumable = 0
        self._gap_reason = None
        self._next_resume_s = 0.0
        self.gaps = []
        self._awaiting_resume = False
        self._lost_in_gaps_by_writer = 0
        self.lost_parts = []  # (part, step noticed) of closed parts found missing
        # Caller side: the gaps it has begun the recording again after, the steps done
        # when it noticed the last one, what it dropped, the last input losses recorded.
        self._gaps_restarted = 0
        self._gap_first_step = None
        self._lost_in_gaps_by_caller = 0
        self._input_losses = None
        # The recorded extras (``record_topics``): topic -> channel; what the thread that
        # hands them (the node's executor) counted: recorded, dropped, lost in a gap; the
        # last loss totals.
        self._extra_channels = {}
        self.extras_recorded = 0
        self._dropped_by_extras = 0
        self._extra_losses = None

    @property
    def dropped(self) -> int:
        """Messages not recorded because of a failure."""
        return self._dropped_by_caller + self._dropped_by_writer + self._dropped_by_extras

    @property
    def lost_in_gaps(self) -> int:
        """Messages not recorded in gaps (a failed write until a new part could be made)."""
        return self._lost_in_gaps_by_caller + self._lost_in_gaps_by_writer

    # -- the hook -----------------------------------------------------------------------

    def on_start(self, info: RunInfo) -> None:
        """Create the file, its topics and the identity metadata."""
        self._node = info.node
        inputs = info.input_topic_table()
        topics = run_topics(self._node, info.topics, info.output_topic_table(), inputs)
        info = dataclasses.replace(info, source=self._source,
                                   topics={role: topic for role, (topic, _) in topics.items()})
        for index, entry in enumerate(info.output_topics):
            self._output_sources[entry['role']] = OUTPUT_SOURCE_BASE + index
        for index, topic in enumerate(inputs):
            self._inputs[topic.role] = (topic.msg_type, INPUT_SOURCE_BASE + 2 * index)
        try:
            options = {'chunk_seconds': self._chunk_seconds, 'metadata': run_metadata(info),
                       'rosbag2_custom_data': bag_custom_data(info)}
            if self._directory:
                self._bag = BagDirectoryWriter(self.path, **options, **self._limits)
            else:
                self._bag = BagWriter(self.path, **options)
            for role, (topic, msg_type) in topics.items():
                channel = self._bag.add_topic(topic, msg_type)
                self._channels[role] = channel
                self._counts[channel] = 0
            for extra in info.record_topics:
                self._extra_channels[extra['topic']] = self._bag.add_topic(extra['topic'],
                                                                           extra['type'])
        except (OSError, LookupError, ValueError) as error:
            self._fail(error)
            return
        self._started = True
        self._next_table_ns = time.monotonic_ns() + _TABLE_PERIOD_NS
        if self._threaded:
            self._thread = threading.Thread(target=self._write_loop, name='eha_recorder',
                                            daemon=True)
            self._thread.start()

    def on_input(self, role: str, data: bytes, receive_time_ns: int, step: int,
                 age_ns: int = 0, clean=UNREAD) -> None:
        """Record an input as received (``role``: its input topic's); step = steps done.

        ``receive_time_ns``: when the node took it (the message's log time); ``age_ns``:
        how long before that it arrived (its publish time is the log time less the age).
        A payload that a strict reader would not decode as the input's type goes, as its
        bytes, on the role's ``undecodable`` channel. ``clean``: what a caller that has
        decoded the payload found (``InputResult.clean`` of ``apply_input``: the payload
        to record, None for undecodable); ``UNREAD``: the recorder reads it
        (``input_messages.clean_payload``).
        """
        if not self._recording(1, step):
            return
        msg_type, source = self._inputs[role]
        if clean is UNREAD:
            clean = clean_payload(msg_type, data)
        if clean is not None:
            sequence = self._emit(self._channels[role], clean, receive_time_ns,
                                  receive_time_ns - age_ns)
            self._rows.append((source, sequence, step))
        else:
            sequence = self._emit(self._channels[undecodable_role(role)],
                                  encode_uint8_multi_array(data), receive_time_ns,
                                  receive_time_ns - age_ns)
            self._rows.append((source + 1, sequence, step))
        self._last_step = max(self._last_step, step)

    def on_record_message(self, topic: str, data: bytes, receive_time_ns: int,
                          age_ns: int = 0) -> None:
        """Record a message of the recorded extra ``topic`` as received (no step-table row).

        Called from another thread than the other hooks (the node's executor): it only
        appends to the writer's queue (one ``deque.append``) and counts in its own
        counters. ``receive_time_ns`` is the log time, ``receive_time_ns - age_ns`` the
        publish time, as for an input.
        """
        channel = self._extra_channels[topic]
        if not (self._started and self.error is None and self._overflow is None):
            self._dropped_by_extras += 1
            return
        item = (channel, data, receive_time_ns, receive_time_ns - age_ns)
        if not self._threaded:
            self._write(*item)
        elif len(self._queue) >= self._max_queued:
            self._overflow = 'the writer fell %d messages behind' % self._max_queued
            self._dropped_by_extras += 1
            return
        else:
            self._queue.append(item)
        self.extras_recorded += 1

    def on_record_losses(self, totals: Mapping[str, int], time_ns: int, step: int) -> None:
        """Record the recorded extras' losses: ``{'<topic>/<kind>': total since start}``.

        As :meth:`on_input_losses`, in the record ``eha_ros_record_topic_losses``.
        """
        record = {'totals': json.dumps({str(key): int(value) for key, value
                                        in sorted(totals.items())}),
                  'step': int(step), 'time_ns': int(time_ns)}
        self._extra_losses = record
        if self._recording(1, step):
            self._emit_metadata(RECORD_TOPIC_LOSSES_NAME, record)

    def on_step_failed(self, step: int, time_ns: int) -> None:
        """Record that the model refused step ``step`` (it counts as done, without state).

        Consecutive failed steps share one row ``(6, count, first)``.
        """
        if not self._recording(0, step - 1):
            return
        run = self._failed_row
        if run is not None and run[1] + run[2] == step:
            run[1] += 1
        else:
            self._failed_row = [SOURCE_FAILED, 1, step]
            self._rows.append(self._failed_row)
        if step > self._last_step:
            self._last_step = step

    def on_steps_done(self, steps: int, time_ns: int) -> None:
        """Take the node's step count after a tick: every mark says how many steps ran.

        Published or not, failed or not: a run with nothing published still has its
        marks, and the end row is the number of steps the node ran.
        """
        if not self._recording(0, steps):
            return
        if steps > self._last_step:
            self._last_step = steps
        if time_ns > self._last_time_ns:
            self._last_time_ns = time_ns
        due_log = self._next_table_log_ns
        if (due_log is not None and time_ns >= due_log) or \
                time.monotonic_ns() >= self._next_table_ns:
            self._write_table(SOURCE_MARK)

    def on_step(self, step: int, time_ns: int, payloads: Mapping[str, bytes]) -> None:
        """Record step ``step``'s published outputs ``{role: cdr bytes}`` at ``time_ns``.

        Only the output topics of the run's identity are recorded (a node publishes more:
        ``output_messages.run_output_topics``). A topic whose previous message was not of
        step ``step - 1`` gets a step-table row.
        """
        sources = self._output_sources
        recorded = [(role, data) for role, data in payloads.items() if role in sources]
        if not self._recording(len(recorded), step - 1):
            return
        rows, last = self._rows, self._last_output_step
        for role, data in recorded:
            sequence = self._emit(self._channels[role], data, time_ns)
            if last.get(role, -1) != step - 1:
                rows.append((sources[role], sequence, step))
            last[role] = step
        if step > self._last_step:
            self._last_step = step
        if time_ns >= self._next_table_log_ns or time.monotonic_ns() >= self._next_table_ns:
            self._write_table(SOURCE_MARK)

    def on_diagnostics(self, data: bytes, time_ns: int, step: int) -> None:
        """Record a published ``/diagnostics`` message."""
        if self._recording(1, step):
            self._emit(self._channels['diagnostics'], data, time_ns)

    def on_parameters(self, changes: Mapping[str, object], time_ns: int, step: int) -> None:
        """Record applied parameter changes as a ParameterEvent and its row."""
        if not self._recording(1, step):
            return
        sec, nanosec = divmod(time_ns, _NS)
        data = encode_parameter_event(sec, nanosec, self._node,
                                      changed=sorted(changes.items()))
        sequence = self._emit(self._channels['parameter_events'], data, time_ns)
        self._rows.append((SOURCE_PARAMETERS, sequence, step))
        self._last_step = max(self._last_step, step)

    def on_event(self, kind: str, time_ns: int, step: int) -> None:
        """Record a reset or lifecycle transition (``EVENT_KINDS``) with ``step`` steps done."""
        if self._recording(0, step):
            self._rows.append((EVENT_KINDS[kind], int(time_ns), step))
            self._last_step = max(self._last_step, step)

    def on_input_losses(self, totals: Mapping[str, int], time_ns: int, step: int) -> None:
        """Record the node's input losses: ``{'<role>/<kind>': total since start}``.

        Called when a total changed and once before :meth:`close`. The totals go in the
        metadata record ``eha_ros_input_losses`` (committed at once by the writer, and
        repeated in every later part), the last one read counts.
        """
        record = {'totals': json.dumps({str(key): int(value) for key, value
                                        in sorted(totals.items())}),
                  'step': int(step), 'time_ns': int(time_ns)}
        self._input_losses = record
        if self._recording(1, step):
            self._emit_metadata(INPUT_LOSSES_NAME, record)

    def close(self) -> None:
        """Write everything still queued, the end row, the summary and index; close.

        In a gap (no part could be made since a write failed) a last try is made; if
        it fails too the bag is closed as it is (the run ends at its last commit).
        """
        if self._closed:
            return
        self._closed = True
        ended = self._recording(0)
        if ended:
            self._write_table(SOURCE_END)
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
        # From here on only this thread touches the bag.
        self._fail_if_overflowed()
        self._write_queued()
        if not ended and self.error is None and self._gaps_begun > self._gaps_restarted:
            self._next_resume_s = 0.0
            self._try_resume()
            if self._recording(0):
                self._write_table(SOURCE_END)
                self._write_queued()
        for _ in range(_RELOCATE_ATTEMPTS):
            if self._bag is None or self.error is not None:
                break
            try:
                self._bag.close()
                break
            except BagFileGoneError as gone:
                self._relocate(gone.reason)  # then close the new file
            except OSError as error:
                self._fail(error)

    def diagnostic_status(self) -> dict:
        """Return the ``<node>: logging`` status: OK with file and counts, or ERROR."""
        try:
            size = sum(os.path.getsize(part) for part in bag_parts(self.path))
        except (OSError, ValueError):
            size = 0  # not created (the failure says why)
        queued = len(self._queue)
        values = [('file', os.path.abspath(self._file())), ('messages_written', self.written),
                  ('bytes', size), ('queued', queued),
                  ('messages_dropped', self.dropped), ('messages_lost_in_gaps', self.lost_in_gaps),
                  ('gaps', self._gaps_begun)]
        extra_losses = {}
        if self._extra_channels:
            values.append(('record_topics_messages', self.extras_recorded))
            if self._extra_losses is not None:
                extra_losses = {key: count for key, count
                                in json.loads(self._extra_losses['totals']).items() if count}
            values.append(('record_topics_lost', ', '.join(
                f'{key} {count}' for key, count in extra_losses.items()) or 'none'))
        error = self.error
        if error is None and self._overflow is not None:
            error = self._overflow  # the writer stops the recording at its next batch
        if self._directory:
            values.append(('bag', os.path.abspath(self.path)))
        relocations = list(self.relocations)
        if relocations:
            values.append(('file_lost', os.path.abspath(relocations[0][0])))
        lost_parts = list(self.lost_parts)
        if lost_parts:
            values.append(('parts_lost', ', '.join(part for part, _ in lost_parts)))
        gaps = list(self.gaps)
        if error is not None:
            level, message = ERROR, 'not recording to %s: %s' % (self.path, error)
            if self.notes:
                message += '; ' + '; '.join(self.notes)
        elif self._gaps_begun > self._gaps_restarted:
            level, message = ERROR, (
                f'not recording since step {self._gap_first_step}: {self._gap_reason}; a new '
                f'part is tried every {RESUME_RETRY_S:g} s, the recording resumes there (the '
                'steps between are a gap of the run)')
        elif lost_parts:
            part, step = lost_parts[-1]
            level, message = ERROR, (
                f'part {part} of the run {self.path} was deleted (noticed at step {step}): '
                'the run in the bag is no longer complete')
        elif gaps:
            reason, part = gaps[-1]
            level, message = ERROR, (
                f'the recording has {len(gaps)} gap(s): the last after {reason}; it resumed '
                f'in {part}')
        elif relocations:
            old, new, what, step = relocations[-1]
            level, message = ERROR, (
                f'the run file {old} {what} (noticed at step {step}); recording continues '
                f'in {new}, which holds the whole run')
        elif extra_losses:
            level, message = WARN, (
                f'recording to {self.path}; recorded topics lost '
                f'{sum(extra_losses.values())} message(s): '
                + ', '.join(f'{key} {count}' for key, count in extra_losses.items()))
        elif queued > _BEHIND_WARN_SHARE * self._max_queued:
            level, message = WARN, (f'the writer is {queued} messages behind (it stops '
                                    f'the recording at {self._max_queued})')
        else:
            level, message = OK, 'recording to ' + self.path
        return {'level': level, 'name': self._node + ': logging', 'message': message,
                'hardware_id': self._node,
                'values': [(key, str(value)) for key, value in values]}

    # -- writing ------------------------------------------------------------------------

    def _recording(self, messages, done=None):
        """Return whether messages are still recorded; if not, count ``messages`` dropped.

        In a gap (the caller's side): once the writer has a new part, the recording
        begins again there (:meth:`_restart`) with ``done`` steps done (the call's own
        count: what it records is first used by, or is, step ``done + 1``); until then
        the messages are lost in it.
        """
        if not (self._started and self.error is None and self._overflow is None):
            self._dropped_by_caller += messages
            return False
        if self._gaps_begun == self._gaps_restarted:
            return True
        if done is not None and done > self._last_step:
            self._last_step = done
        if not self._threaded and self._gaps_resumable == self._gaps_restarted:
            self._try_resume()  # inline: the caller is the writer
        if self._gaps_resumable > self._gaps_restarted:
            self._restart()
            return True
        if self._gap_first_step is None:
            self._gap_first_step = self._last_step
        self._lost_in_gaps_by_caller += messages
        return False

    def _restart(self):
        """Begin the recording again after a gap: count every channel's messages anew.

        The first message is a step table with the row ``(SOURCE_RESUMED, gap, steps
        done)`` and a mark; every output topic then gets a run-start row, and the last
        input losses are recorded again.
        """
        self._gaps_restarted = self._gaps_resumable
        self._gap_first_step = None
        if self._threaded:
            self._queue.append(_RESUME)
        else:
            self._awaiting_resume = False
        self._counts = dict.fromkeys(self._counts, 0)
        self._last_output_step = {}
        self._failed_row = None
        self._rows = [(SOURCE_RESUMED, self._gaps_restarted, self._last_step)]
        self._write_table(SOURCE_MARK)
        if self._input_losses is not None:
            self._emit_metadata(INPUT_LOSSES_NAME, self._input_losses)
        if self._extra_losses is not None:
            self._emit_metadata(RECORD_TOPIC_LOSSES_NAME, self._extra_losses)

    def _emit_metadata(self, name, record):
        """Queue (or write) a metadata record for the bag (committed at once)."""
        if not self._threaded:
            self._write(None, (name, record), None)
        elif self._overflow is None and len(self._queue) < self._max_queued:
            self._queue.append((None, (name, record), None))
        else:
            self._dropped_by_caller += 1

    def _emit(self, channel, data, log_time_ns, publish_time_ns=None):
        """Queue (or write) one message; return its 1-based sequence on its channel.

        ``publish_time_ns`` defaults to the log time.
        """
        sequence = self._counts[channel] + 1
        self._counts[channel] = sequence
        if log_time_ns > self._last_time_ns:
            self._last_time_ns = log_time_ns
        if self._next_table_log_ns is None:
            self._next_table_log_ns = log_time_ns + _TABLE_PERIOD_NS
        if not self._threaded:
            self._write(channel, data, log_time_ns, publish_time_ns)
        elif self._overflow is not None:
            self._dropped_by_caller += 1
        elif len(self._queue) >= self._max_queued:
            # The caller's thread never touches the bag: it stops queueing and leaves
            # closing the file to the writer thread.
            self._overflow = 'the writer fell %d messages behind' % self._max_queued
            self._dropped_by_caller += 1
        else:
            self._queue.append((channel, data, log_time_ns, publish_time_ns))
        return sequence

    def _write_table(self, source):
        """Queue the rows so far and a mark (or end) row as one step-table message."""
        self._rows.append((source, 0, self._last_step))
        rows, self._rows = self._rows, []
        self._failed_row = None
        self._next_table_ns = time.monotonic_ns() + _TABLE_PERIOD_NS
        self._next_table_log_ns = self._last_time_ns + _TABLE_PERIOD_NS
        self._emit(self._channels['steps'], encode_step_table(rows), self._last_time_ns)

    def _write(self, channel, data, log_time_ns, publish_time_ns=None):
        """Write one message (or, channel None, a metadata record) to the bag.

        In the writer thread, or inline. A write that fails in a bag directory begins a
        gap (:meth:`_suspend`); elsewhere it stops the recording.
        """
        if self.error is not None:
            self._dropped_by_writer += 1
            return
        if self._gaps_begun > self._gaps_resumable or self._awaiting_resume:
            self._lost_in_gaps_by_writer += 1
            return
        try:
            if channel is None:
                self._bag.add_metadata(*data)
            else:
                self._bag.write(channel, data, log_time_ns, publish_time_ns)
        except BagFileGoneError as gone:
            self.written += 1  # it is in the bag: the next commit writes it
            if self._relocate(gone.reason):
                self._flush()
            return
        except OSError as error:
            if self._directory:
                self._suspend(error)
            else:
                self._dropped_by_writer += 1
                self._fail(error)
            return
        if channel is not None:
            self.written += 1
        if self._directory and len(self._bag.lost_parts) > len(self.lost_parts):
            self.lost_parts.extend((part, self._last_step) for part
                                   in self._bag.lost_parts[len(self.lost_parts):])

    def _suspend(self, error):
        """Begin a gap after the failed write ``error``: give the open part up.

        What the part held uncommitted, the message that failed and everything queued
        are lost in the gap (counted); the writer tries a new part every
        ``RESUME_RETRY_S``.
        """
        self._gap_reason = str(error)
        self._gaps_begun += 1
        self._lost_in_gaps_by_writer += 1
        queue = self._queue
        while queue:
            try:
                item = queue.popleft()
            except IndexError:
                break
            if item is not _RESUME:
                self._lost_in_gaps_by_writer += 1
        try:
            uncommitted = self._bag.suspend()
            self.written -= min(self.written, uncommitted)
            self._lost_in_gaps_by_writer += uncommitted
        except (OSError, ValueError) as repair_error:
            self.notes.append('repairing the part given up failed (tried again at the '
                              'resume): %s' % repair_error)
        self._next_resume_s = time.monotonic() + RESUME_RETRY_S

    def _try_resume(self):
        """In a gap: open a new part if the time for a try has come (writer side)."""
        if self._gaps_begun == self._gaps_resumable or self.error is not None:
            return
        now = time.monotonic()
        if now < self._next_resume_s:
            return
        self._next_resume_s = now + RESUME_RETRY_S
        gap = self._gaps_begun
        previous = os.path.basename(self._bag.part_path)
        try:
            space = os.statvfs(self.path if os.path.isdir(self.path)
                               else os.path.dirname(os.path.abspath(self.path)))
            if space.f_bavail * space.f_frsize < RESUME_FREE_BYTES:
                return
            part = self._bag.resume({f'{GAP_NAME}_{gap}': {
                'reason': self._gap_reason, 'previous_part': previous}})
        except OSError:
            return  # still full: the next try in RESUME_RETRY_S
        self.gaps.append((self._gap_reason, part))
        self._awaiting_resume = self._threaded
        self._gaps_resumable = gap

    def _flush(self):
        """Commit what the bag holds (after a move to a new file)."""
        for _ in range(_RELOCATE_ATTEMPTS):
            try:
                self._bag.flush()
                return
            except BagFileGoneError as gone:
                if not self._relocate(gone.reason):
                    return
            except OSError as error:
                self._fail(error)
                return

    def _relocate(self, what):
        """Go on in a new file, a copy of the one that ``what`` ('was deleted'...).

        Runs in the thread that writes the bag. Returns False (the recording stopped,
        the reason in ``error``) if no new file can be made.
        """
        old = self._file()
        try:
            if self._directory:
                new = self._bag.relocate()  # the next part, its directory made again
            else:
                os.makedirs(os.path.dirname(os.path.abspath(old)), exist_ok=True)
                new = _free_path(old)
                self._bag.relocate(new)
                self.path = new
        except OSError as error:
            self._fail(OSError(f'the run file {old} {what}, and no new file could be made: '
                               f'{error}'))
            return False
        self.relocations.append((old, new, what, self._last_step))
        try:
            self._bag.add_metadata(RELOCATED_NAME, {
                'previous_path': os.path.abspath(old), 'reason': what,
                'step': self._last_step})
        except BagFileGoneError:
            pass  # gone again already: the next commit moves it once more
        except OSError as error:
            self._fail(error)
            return False
        return True

    def _file(self):
        """Return the file being written: the bag's open part, or the single file."""
        if self._directory and self._bag is not None:
            return self._bag.part_path
        return self.path

    def _write_queued(self):
        queue, write = self._queue, self._write
        while queue:
            if self._fail_if_overflowed():
                return
            for _ in range(_WRITE_BATCH):
                try:
                    item = queue.popleft()
                except IndexError:
                    return
                if item is _RESUME:
                    self._awaiting_resume = False  # what follows is the new part's
                else:
                    write(*item)
            time.sleep(0)  # let the executor thread in between two batches

    def _write_loop(self):
        while not self._stop.wait(WRITER_PERIOD_S):
            self._fail_if_overflowed()
            self._try_resume()
            self._write_queued()

    def _fail_if_overflowed(self):
        """In the writing thread: stop for good if the caller reported an overflow."""
        if self._overflow is None or self.error is not None:
            return self._overflow is not None
        self._fail(OSError(self._overflow))
        return True

    def _fail(self, error):
        """Stop recording for good; keep the file as its last complete commit.

        Runs in the thread that writes the bag (the writer thread, the caller before it
        started or after it ended): the bag is never closed under a running write.
        """
        if self.error is not None:
            return
        self.error = str(error)
        queue = self._queue
        while queue:
            try:
                queue.popleft()
            except IndexError:
                break
            self._dropped_by_writer += 1
        bag, self._bag = self._bag, None
        if bag is None:
            return
        try:
            bag.close()
        except OSError as close_error:
            bag.abandon()
            self.notes.append('closing the file failed: %s' % close_error)
        try:
            finish_truncated_bag(bag.part_path if self._directory else self.path)
        except (OSError, ValueError) as repair_error:
            self.notes.append('the file could not be repaired: %s' % repair_error)


def record_simulation(path, result, *, preset: str, params=None, node: str = '/eha',
                      parameters=None, max_duration_s: float = 0.0) -> RunRecorder:
    """
    Write an offline run (``eha_sim --mcap``) in the run-file format.

    As the node would have recorded it under sim time from t = 0: each input when it
    changes (receive time = the start of the step that first uses it), every step's
    outputs (published at the end of the step, stamped with that time). ``result`` is an
    ``eha_ros.sim.simulation.SimulationResult``, ``params`` its ``EhaParameters``; or a
    run of several actuators, ``eha_ros.sim.fleet_simulation.FleetResult`` (it has
    ``names``), with ``parameters`` the node's full flat values
    (``Actuators.parameter_values``: ``preset`` and every ``<actuator>.<parameter>``):
    then each actuator's ``<actuator>/command`` and ``<actuator>/load_torque`` inputs.
    The outputs are those a node records (``output_messages.run_output_topics``).
    ``max_duration_s`` > 0: a bag directory of parts that long (``RunRecorder``).

    :returns: the :class:`RunRecorder` (closed); its ``error`` is None on success.
    """
    dt = result.dt
    names = getattr(result, 'names', None)
    if names is None:
        actuators = Actuators(['eha'])
        parameters = {'joint_name': 'eha', **params.as_dict()}
    else:
        actuators = Actuators(names)
        parameters = {'actuators': list(names),
                      **{name: value for name, value in parameters.items()
                         if name not in IDENTITY_PARAMETERS}}
    topics = run_output_topics(actuators)
    info = RunInfo(node=node, version=__version__, model=result.model, preset=preset,
                   rate_hz=1.0 / dt, dt_s=dt, substeps=result.substeps, sim_time=True,
                   parameters={'publish_divider': 1, **parameters},
                   output_topics=describe_topics(topics), actuators=list(actuators.names))
    encode = FleetEncoder(actuators, topics)
    attributes = sorted({row.attribute for topic in topics for row in topic.outputs})
    # One column per actuator, also for a one-actuator result (arrays of shape (steps,)).
    inputs = [(actuators.topic(i, relative), values.reshape(result.steps, -1)[:, i])
              for i in range(len(actuators))
              for relative, values in (('command', result.command),
                                       ('load_torque', result.load_torque))]
    columns = {name: getattr(result, name).reshape(result.steps, -1) for name in attributes}
    state = new_arrays(len(actuators))
    recorder = RunRecorder(path, threaded=False, source='eha_sim',
                           max_duration_s=max_duration_s)
    recorder.on_start(info)
    previous = {}
    for k in range(result.steps):  # row k: step k + 1, from k*dt to (k+1)*dt
        start_ns = round(k * dt * _NS)
        for role, values in inputs:
            value = float(values[k])
            if previous.get(role) != value:
                previous[role] = value
                recorder.on_input(role, encode_float64(value), start_ns, k)
        end_ns = round((k + 1) * dt * _NS)
        for name, values in columns.items():
            write_state(*state, name, values[k])
        recorder.on_step(k + 1, end_ns, encode(state, end_ns))
        if recorder.error is not None:
            break
    recorder.close()
    return recorder


def _free_path(path):
    """Return ``<path without .mcap>_2.mcap`` (``_3``...), the first that does not exist."""
    base = path[:-len('.mcap')] if path.endswith('.mcap') else path
    number = 2
    while os.path.lexists('%s_%d.mcap' % (base, number)):
        number += 1
    return '%s_%d.mcap' % (base, number)


def run_file_path(directory, node, start_time_s=None, extension='.mcap'):
    """
    Return a new name in ``directory`` for a run of ``node`` starting now.

    ``<node>_<YYYY_MM_DD-HH_MM_SS><extension>`` in local time, as rosbag2 names its bags,
    the node's fully qualified name with ``/`` as ``_`` (``left_tab_eha_...``), so two
    actuators recording to one directory never collide; ``_2``, ``_3``... if that name
    exists (two runs in one second). ``extension`` ``''`` names a bag directory.
    """
    stamp = time.strftime('%Y_%m_%d-%H_%M_%S', time.localtime(start_time_s))
    base = os.path.join(directory, node.strip('/').replace('/', '_') + '_' + stamp)
    path, number = base + extension, 1
    while os.path.lexists(path):
        number += 1
        path = '%s_%d%s' % (base, number, extension)
    return path
