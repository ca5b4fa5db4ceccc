"""The run recorder: the ``eha`` node's recorder hook, writing one run file (MCAP).

:class:`RunRecorder` implements the hook described in ``eha_ros.ros.node`` (``on_start``,
``on_input``, ``on_output``, ``on_parameters``, ``close``, ``diagnostic_status``) and
writes the run-file format of ``eha_ros.recording.run_file`` with
``eha_ros.recording.mcap_bag.BagWriter``.

Cost and threading. The hook runs in the node's executor thread at 1 kHz, so a call only
appends ``(channel, bytes, log time)`` to a queue (and a step-table row where one is
due); a writer thread drains the queue every ``WRITER_PERIOD_S`` into the bag. Writing
inline would be cheaper in total CPU but puts the bag's chunk commit (compression and
write, about 4 ms every 0.5 s, measured) inside a model tick; the thread moves it out
(``bench/recording_cost.py``). ``eha_sim --mcap`` records offline with
``threaded=False``.

Nothing lost, bounded loss. ``close`` (the node calls it on SIGINT/SIGTERM) writes every
queued message, the last step table with its end row, and closes the bag with its
summary and index. After SIGKILL the file is the bag's last commit: at most the queue
(``WRITER_PERIOD_S``) plus the open chunk (``chunk_seconds``, 0.5 s) are lost.

Failures never reach the node: a file that cannot be created (unwritable ``record_dir``)
or a write that fails (a full disk, ENOSPC) stops the recording, keeps the file as the
last complete commit (repaired with ``finish_truncated_bag`` if the failed write tore
it), and ``diagnostic_status`` reports level ERROR naming the problem; while healthy it
reports OK with the file, messages written and bytes.
"""

from collections import deque
import json
import os
import threading
import time

from .cdr import encode_bool, encode_float64, encode_joint_state, encode_parameter_event
from .mcap_bag import BagWriter, finish_truncated_bag
from .run_file import (
    BOOL_OUTPUTS, encode_step_table, FLOAT_OUTPUTS, FORMAT_VERSION, METADATA_NAME, run_topics,
    SOURCE_COMMAND, SOURCE_END, SOURCE_LOAD, SOURCE_MARK, SOURCE_OUTPUTS, SOURCE_PARAMETERS,
    TABLE_PERIOD_S)
from .. import __version__
from ..ros.diagnostics import ERROR, OK

__all__ = ['MAX_QUEUED', 'RunRecorder', 'WRITER_PERIOD_S', 'record_simulation', 'run_file_path',
           'run_metadata']

WRITER_PERIOD_S = 0.05
# Messages the writer may fall behind by (about 25 s of a 1 kHz run) before dropping.
MAX_QUEUED = 200_000
_WRITE_BATCH = 256
_NS = 10 ** 9
_TABLE_PERIOD_NS = int(TABLE_PERIOD_S * _NS)
_INFO_KEYS = ('node', 'model', 'preset', 'rate_hz', 'dt_s', 'substeps', 'sim_time')


def run_metadata(info, source):
    """
    Return the run file's metadata records ``{name: {key: text}}`` for ``info``.

    ``eha_ros``: the run's identity (see ``eha_ros.recording.run_file``); ``rosbag2``: the
    ``serialized_metadata`` rosbag2 writes, with the identity as ``custom_data``.
    """
    identity = {'format': str(FORMAT_VERSION), 'source': source, 'version': __version__}
    identity.update((key, repr(info[key]) if isinstance(info[key], float) else str(info[key]))
                    for key in _INFO_KEYS)
    identity['topics'] = json.dumps({role: topic for role, (topic, _) in run_topics(
        info['node'], info.get('topics')).items()})
    custom = ''.join('\n    %s: %s' % (key, json.dumps(value))
                     for key, value in identity.items())
    bag_info = ('rosbag2_bagfile_information:\n'
                '  version: 9\n'
                '  storage_identifier: mcap\n'
                '  relative_file_paths: []\n'
                '  files: []\n'
                '  custom_data:' + custom + '\n'
                '  ros_distro: jazzy\n')
    return {METADATA_NAME: identity, 'rosbag2': {'serialized_metadata': bag_info}}


class RunRecorder:
    """
    Record one run to the MCAP file ``path`` (see the module documentation).

    :param path: the ``.mcap`` file; created at ``on_start``.
    :param threaded: write from a writer thread (the node) or inline (offline runs).
    :param source: ``eha_node`` or ``eha_sim``, stored in the ``eha_ros`` metadata.
    :param chunk_seconds: the bag's chunk length (the SIGKILL loss bound).
    """

    def __init__(self, path, *, threaded=True, source='eha_node', chunk_seconds=0.5):
        """Prepare; nothing is opened before ``on_start``."""
        self.path = os.fspath(path)
        self.error = None  # text of the failure that stopped the recording
        self.written = 0  # messages handed to the bag
        self.dropped = 0  # messages not recorded because of a failure
        self._threaded = threaded
        self._source = source
        self._chunk_seconds = chunk_seconds
        self._bag = None
        self._node = ''
        self._queue = deque()
        self._thread = None
        self._stop = threading.Event()
        self._rows = []
        self._counts = {}
        self._last_output_step = None
        self._last_step = 0
        self._last_time_ns = 0
        self._next_table_ns = 0  # steady clock [ns]
        self._next_table_log_ns = 0  # log time [ns]: set at the start event
        self._start_event = None
        self._events_topic = None  # set at on_start, when the file could be created
        self._closed = False

    # -- the hook -----------------------------------------------------------------------

    def on_start(self, info):
        """Create the file, its topics and metadata; record the start parameters."""
        self._node = info['node']
        topics = run_topics(self._node, info.get('topics'))
        self._roles = {}
        try:
            self._bag = BagWriter(self.path, chunk_seconds=self._chunk_seconds,
                                  metadata=run_metadata(info, self._source))
            for role, (topic, msg_type) in topics.items():
                channel = self._bag.add_topic(topic, msg_type)
                self._roles[topic] = (role, channel)
                self._counts[channel] = 0
        except (OSError, LookupError, ValueError) as error:
            self._fail(error)
            return
        self._steps_channel = self._roles[topics['steps'][0]][1]
        self._events_topic = topics['parameter_events'][0]
        self._events_channel = self._roles[self._events_topic][1]
        self._joint_states_channel = self._roles[topics['joint_states'][0]][1]
        self._input_sources = {topics['command'][0]: SOURCE_COMMAND,
                               topics['load_torque'][0]: SOURCE_LOAD}
        self._start_event = sorted(info['parameters'].items())
        if info.get('time_ns'):
            self._record_start(info['time_ns'])
        self._next_table_ns = time.monotonic_ns() + _TABLE_PERIOD_NS
        if self._threaded:
            self._thread = threading.Thread(target=self._write_loop, name='eha_recorder',
                                            daemon=True)
            self._thread.start()

    def on_input(self, topic, data, receive_time_ns, step):
        """Record an input as received; its row says which step first uses it."""
        channel = self._recording_channel(topic, receive_time_ns)
        if channel is None:
            return
        sequence = self._emit(channel, data, receive_time_ns)
        self._rows.append((self._input_sources.get(topic, SOURCE_COMMAND), sequence, step))
        self._last_step = max(self._last_step, step)

    def on_output(self, topic, data, time_ns, step):
        """Record a published output; a new run of output steps gets a row."""
        channel = self._recording_channel(topic, time_ns)
        if channel is None:
            return
        sequence = self._emit(channel, data, time_ns)
        if channel != self._joint_states_channel:
            return
        if self._last_output_step is None or step != self._last_output_step + 1:
            self._rows.append((SOURCE_OUTPUTS, sequence, step))
        self._last_output_step = step
        self._last_step = max(self._last_step, step)
        if time_ns >= self._next_table_log_ns or time.monotonic_ns() >= self._next_table_ns:
            self._write_table(SOURCE_MARK)

    def on_parameters(self, changes, time_ns, step):
        """Record applied parameter changes as a ParameterEvent and its row."""
        if self._recording_channel(self._events_topic, time_ns) is None:
            return
        sec, nanosec = divmod(time_ns, _NS)
        data = encode_parameter_event(sec, nanosec, self._node,
                                      changed=sorted(changes.items()))
        sequence = self._emit(self._events_channel, data, time_ns)
        self._rows.append((SOURCE_PARAMETERS, sequence, step))
        self._last_step = max(self._last_step, step)

    def close(self):
        """Write everything still queued, the end row, the summary and index; close."""
        if self._closed:
            return
        self._closed = True
        if self._bag is not None and self.error is None:
            if self._start_event is not None:
                self._record_start(self._last_time_ns)
            self._write_table(SOURCE_END)
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
        self._write_queued()
        if self._bag is not None and self.error is None:
            try:
                self._bag.close()
            except OSError as error:
                self._fail(error)

    def diagnostic_status(self):
        """Return the ``<node>: logging`` status: OK with file and counts, or ERROR."""
        try:
            size = os.path.getsize(self.path)
        except OSError:
            size = 0
        values = [('file', os.path.abspath(self.path)), ('messages_written', self.written),
                  ('bytes', size), ('queued', len(self._queue)),
                  ('messages_dropped', self.dropped)]
        if self.error is not None:
            level, message = ERROR, 'not recording to %s: %s' % (self.path, self.error)
        else:
            level, message = OK, 'recording to ' + self.path
        return {'level': level, 'name': self._node + ': logging', 'message': message,
                'hardware_id': self._node,
                'values': [(key, str(value)) for key, value in values]}

    # -- writing ------------------------------------------------------------------------

    def _recording_channel(self, topic, time_ns):
        """Return the channel of ``topic``, or None (the message counted as dropped).

        The first message of the run also writes the start parameters, at its time.
        """
        if self._start_event is not None:
            self._record_start(time_ns)
        role = self._roles.get(topic)
        if role is None or self.error is not None:
            self.dropped += 1
            return None
        return role[1]

    def _record_start(self, time_ns):
        """Write the start parameters as message 1 of /parameter_events (step 0)."""
        parameters, self._start_event = self._start_event, None
        self._next_table_log_ns = time_ns + _TABLE_PERIOD_NS
        sec, nanosec = divmod(time_ns, _NS)
        data = encode_parameter_event(sec, nanosec, self._node, new=parameters)
        sequence = self._emit(self._events_channel, data, time_ns)
        self._rows.append((SOURCE_PARAMETERS, sequence, 0))

    def _emit(self, channel, data, log_time_ns):
        """Queue (or write) one message; return its 1-based sequence on its channel."""
        sequence = self._counts[channel] + 1
        self._counts[channel] = sequence
        if log_time_ns > self._last_time_ns:
            self._last_time_ns = log_time_ns
        if self._threaded:
            if len(self._queue) >= MAX_QUEUED:
                self._fail(OSError('the writer fell %d messages behind' % MAX_QUEUED))
                self.dropped += 1
            else:
                self._queue.append((channel, data, log_time_ns))
        else:
            self._write(channel, data, log_time_ns)
        return sequence

    def _write_table(self, source):
        """Queue the rows so far and a mark (or end) row as one step-table message."""
        self._rows.append((source, 0, self._last_step))
        rows, self._rows = self._rows, []
        self._next_table_ns = time.monotonic_ns() + _TABLE_PERIOD_NS
        self._next_table_log_ns = self._last_time_ns + _TABLE_PERIOD_NS
        self._emit(self._steps_channel, encode_step_table(rows), self._last_time_ns)

    def _write(self, channel, data, log_time_ns):
        if self.error is not None:
            self.dropped += 1
            return
        try:
            self._bag.write(channel, data, log_time_ns)
        except OSError as error:
            self.dropped += 1
            self._fail(error)
            return
        self.written += 1

    def _write_queued(self):
        queue, write = self._queue, self._write
        while queue:
            for _ in range(_WRITE_BATCH):
                try:
                    item = queue.popleft()
                except IndexError:  # empty, or cleared by a failure
                    return
                write(*item)
            time.sleep(0)  # let the executor thread in between two batches

    def _write_loop(self):
        while not self._stop.wait(WRITER_PERIOD_S):
            self._write_queued()

    def _fail(self, error):
        """Stop recording for good; keep the file as its last complete commit."""
        if self.error is not None:
            return
        self.error = str(error)
        self.dropped += len(self._queue)
        self._queue.clear()
        bag, self._bag = self._bag, None
        if bag is None:
            return
        try:
            bag.close()
        except OSError:
            pass
        try:
            finish_truncated_bag(self.path)
        except (OSError, ValueError):
            pass


def record_simulation(path, result, *, preset, params, node='/eha'):
    """
    Write an offline run (``eha_sim --mcap``) in the run-file format.

    As the node would have recorded it under sim time from t = 0: each input when it
    changes (receive time = the start of the step that first uses it), every step's
    outputs (published at the end of the step, stamped with that time), the start
    parameters. ``result`` is an ``eha_ros.sim.simulation.SimulationResult``, ``params``
    its ``EhaParameters``.

    :returns: the :class:`RunRecorder` (closed); its ``error`` is None on success.
    """
    dt = result.dt
    info = {'node': node, 'model': result.model, 'preset': preset, 'rate_hz': 1.0 / dt,
            'dt_s': dt, 'substeps': result.substeps, 'sim_time': True,
            'parameters': {'model': result.model, 'preset': preset, 'rate': 1.0 / dt,
                           'publish_divider': 1, 'joint_name': 'eha', **params.as_dict(),
                           'use_sim_time': True}}
    topics = {role: topic for role, (topic, _) in run_topics(node).items()}
    floats = [(topics[field], getattr(result, field)) for _, field in FLOAT_OUTPUTS]
    bools = [(topics[field], getattr(result, field)) for _, field in BOOL_OUTPUTS]
    recorder = RunRecorder(path, threaded=False, source='eha_sim')
    recorder.on_start(info)
    previous = {}
    for k in range(result.steps):  # row k: step k + 1, from k*dt to (k+1)*dt
        start_ns = round(k * dt * _NS)
        for role, values in (('command', result.command), ('load_torque', result.load_torque)):
            value = float(values[k])
            if previous.get(role) != value:
                previous[role] = value
                recorder.on_input(topics[role], encode_float64(value), start_ns, k)
        end_ns = round((k + 1) * dt * _NS)
        sec, nanosec = divmod(end_ns, _NS)
        recorder.on_output(topics['joint_states'], encode_joint_state(
            sec, nanosec, '', ['eha'], (float(result.angle[k]),),
            (float(result.velocity[k]),), (float(result.motor_torque[k]),)), end_ns, k + 1)
        for topic, values in floats:
            recorder.on_output(topic, encode_float64(float(values[k])), end_ns, k + 1)
        for topic, values in bools:
            recorder.on_output(topic, encode_bool(bool(values[k])), end_ns, k + 1)
        if recorder.error is not None:
            break
    recorder.close()
    return recorder


def run_file_path(directory, node, start_time_s=None):
    """
    Return a new file name in ``directory`` for a run of ``node`` starting now.

    ``<node>_<YYYY_MM_DD-HH_MM_SS>.mcap`` in local time, as rosbag2 names its bags, the
    node's fully qualified name with ``/`` as ``_`` (``left_tab_eha_...``), so two
    actuators recording to one directory never collide; ``_2``, ``_3``... if a file of
    that name exists (two runs in one second).
    """
    stamp = time.strftime('%Y_%m_%d-%H_%M_%S', time.localtime(start_time_s))
    base = os.path.join(directory, node.strip('/').replace('/', '_') + '_' + stamp)
    path, number = base + '.mcap', 1
    while os.path.exists(path):
        number += 1
        path = '%s_%d.mcap' % (base, number)
    return path
