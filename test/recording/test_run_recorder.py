"""eha_ros.recording.run_recorder and run_file: the run-file format, written and read back.

The CDR of the step table and the decoders are checked against rclpy's own serialization;
the files against the three independent readers; failures (an uncreatable file, a full
disk) against a real unwritable path and a real full filesystem.
"""

import dataclasses
import json
import os
import shutil
import struct
import subprocess
import sys
import time

from eha_ros import __version__, preset
from eha_ros.model.actuators import Actuators
from eha_ros.model.fleet import write_state
from eha_ros.model.layout import new_arrays
from eha_ros.model.outputs import OUTPUT_TOPICS, OUTPUTS
from eha_ros.recording.bag_directory import bag_parts
from eha_ros.recording.cdr import (
    CdrDecodeError, decode_joint_state_fields, decode_parameter_event, decode_step_table,
    encode_float64, encode_step_table, STEP_COLUMNS)
from eha_ros.recording.mcap_writer import BagWriter
from eha_ros.recording.output_messages import FleetEncoder
from eha_ros.recording.run_file import (
    FORMAT_VERSION, OUTPUT_SOURCE_BASE, read_run, RunFileError, RunInfo, SOURCE_END,
    SOURCE_FAILED, SOURCE_MARK)
from eha_ros.recording.run_recorder import run_file_path, RunRecorder
from eha_ros.recording.run_stream import iter_run
from eha_ros.ros.diagnostics import ERROR, OK, WARN
from eha_ros.sim.replay import compare, replay_run
from mcap.reader import make_reader
from mcap_readers import read_with_all_readers
import pytest
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
from rclpy.serialization import deserialize_message, serialize_message
from ros_helpers import node_env, REPO, wait_until
from rosbag2_rules import check_file
from sensor_msgs.msg import JointState
from std_msgs.msg import MultiArrayDimension, MultiArrayLayout, UInt64MultiArray

NODE = '/left_tab/eha'
T0_NS = 1_700_000_000_000_000_000


def info(**changes):
    return dataclasses.replace(RunInfo(
        node=NODE, version=__version__, model='first_order', preset='reversible',
        rate_hz=1000.0, dt_s=0.001, substeps=1, sim_time=False, start_time_ns=T0_NS,
        parameters={'publish_divider': 1, **preset('reversible').as_dict()}), **changes)


class FakeState:
    """Made-up output values of a step, one attribute per row of the outputs table."""

    def __init__(self, step):
        for row in OUTPUTS:
            value = step % 2 == 0 if row.is_bool else step * 1e-3
            setattr(self, row.attribute, value)


_ENCODER = FleetEncoder(Actuators(['eha']), OUTPUT_TOPICS)


def ENCODE(state, stamp_ns):
    """Return the node's payloads of every topic of the table for ``state`` (one actuator)."""
    floats, flags = new_arrays(1)
    for row in OUTPUTS:
        write_state(floats, flags, row.attribute, getattr(state, row.attribute))
    return _ENCODER((floats, flags), stamp_ns)


def feed_steps(recorder, first, count, roles=None):
    """Hand ``count`` steps of outputs to ``recorder`` as the node does (one per tick)."""
    for step in range(first, first + count):
        time_ns = T0_NS + step * 1_000_000
        payloads = ENCODE(FakeState(step), time_ns)
        if roles is not None:
            payloads = {role: payloads[role] for role in roles}
        recorder.on_step(step, time_ns, payloads)


def test_step_table_is_the_cdr_rclpy_writes():
    rows = [(0, 1, 0), (3, 1, 1), (4, 0, 2 ** 64 - 1)]
    message = UInt64MultiArray(
        layout=MultiArrayLayout(dim=[
            MultiArrayDimension(label='row', size=3, stride=9),
            MultiArrayDimension(label=STEP_COLUMNS, size=3, stride=3)], data_offset=0),
        data=[value for row in rows for value in row])
    # Same length and content as rclpy's (whose padding bytes are not initialised).
    data = encode_step_table(rows)
    assert len(data) == len(serialize_message(message))
    assert deserialize_message(data, UInt64MultiArray) == message
    assert decode_step_table(serialize_message(message)) == rows
    empty = deserialize_message(encode_step_table([]), UInt64MultiArray)
    assert empty.layout.dim[0].size == 0 and list(empty.data) == []


def test_step_tables_of_any_length_decode_as_rclpy_reads_them():
    """The decoder's fast path (the recorder's own bytes) and its parser agree."""
    for count in range(6):
        rows = [(source, 2 * source + 1, 2 ** 63 + source) for source in range(count)]
        message = UInt64MultiArray(
            layout=MultiArrayLayout(dim=[
                MultiArrayDimension(label='row', size=count, stride=3 * count),
                MultiArrayDimension(label=STEP_COLUMNS, size=3, stride=3)], data_offset=0),
            data=[value for row in rows for value in row])
        assert decode_step_table(encode_step_table(rows)) == rows
        assert decode_step_table(serialize_message(message)) == rows
        message.layout.dim[1].label = 'other,columns'
        with pytest.raises(CdrDecodeError):
            decode_step_table(serialize_message(message))


def test_decoders_read_rclpy_serialization():
    values = [('b', True), ('i', -7), ('d', 0.25), ('s', 'text'), ('ba', b'\x01\x02'),
              ('bools', [True, False]), ('ints', [1, 2]), ('doubles', [1.5]),
              ('strings', ['a', 'bc'])]
    kinds = {'b': 1, 'i': 2, 'd': 3, 's': 4, 'ba': 5, 'bools': 6, 'ints': 7, 'doubles': 8,
             'strings': 9}
    fields = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
              5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
              8: 'double_array_value', 9: 'string_array_value'}

    def parameter(name, value):
        kind = kinds[name]
        content = [bytes([b]) for b in value] if kind == 5 else value
        return Parameter(name=name, value=ParameterValue(type=kind, **{fields[kind]: content}))

    event = ParameterEvent(node=NODE, new_parameters=[parameter(n, v) for n, v in values],
                           changed_parameters=[parameter('d', 0.5)])
    event.stamp.sec, event.stamp.nanosec = 12, 345
    stamp, node, new, changed, deleted = decode_parameter_event(serialize_message(event))
    assert (stamp, node, changed, deleted) == (12 * 10 ** 9 + 345, NODE, {'d': 0.5}, {})
    assert new == dict(values)
    state = JointState(name=['eha'], position=[0.1], velocity=[-2.0], effort=[3.5])
    state.header.stamp.sec, state.header.stamp.nanosec = 5, 6
    assert decode_joint_state_fields(serialize_message(state)) == (
        5 * 10 ** 9 + 6, ('eha',), (0.1,), (-2.0,), (3.5,))


def test_offline_run_file_is_what_rosbag2_writes(tmp_path):
    path = tmp_path / 'run.mcap'
    completed = subprocess.run(
        [sys.executable, '-m', 'eha_ros.cli.sim', '--scenario', 'paper_fig4', '--mcap',
         str(path)], cwd=REPO, env=node_env(), capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
    results = read_with_all_readers(path)
    for name, result in results.items():
        assert result['errors'] == [] and result['complete'], name
        counts = {t: e['count'] for t, e in result['topics'].items() if e['count']}
        # paper_fig4: 1.5 s at 1 ms; the command is a step at 0 (one message), the load a
        # sine from 0.5 s (a message whenever it changes: 0 then every step after 0.5 s).
        assert counts['/joint_states'] == 1500, name
        assert counts['/command'] == 1, name
        assert counts['/load_torque'] == 1 + 1000 - 1, name
        # No parameter change: the start parameters are in the identity, not an event.
        assert '/parameter_events' not in counts, name
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert reader.get_header().profile == 'ros2'
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        metadata = {record.name: record.metadata for record in reader.iter_metadata()}
    identity = RunInfo.from_json(metadata['eha_ros']['run'])
    assert identity.source == 'eha_sim' and identity.model == 'first_order'
    assert identity.dt_s == 0.001 and identity.rate_hz == 1000.0
    # rosbag2's reader, by its own rules: a record at the start (no messages yet) and the
    # final one at the close, which holds the file's topics and counts.
    opened = check_file(path)
    start, final = opened['metadata']
    assert start['message_count'] == 0 and start['topics_with_message_count'] == []
    assert final['ros_distro'] == 'jazzy' and final['custom_data']['model'] == 'first_order'
    assert final['relative_file_paths'] == ['run.mcap']
    assert final['message_count'] == opened['statistics'].message_count
    topics = {t['topic_metadata']['name']: t['message_count']
              for t in final['topics_with_message_count']}
    assert topics == {c.topic: opened['statistics'].channel_message_counts.get(c.id, 0)
                      for c in summary.channels.values()}
    assert final['starting_time'] == opened['statistics'].message_start_time


def test_clean_close_writes_everything_queued(tmp_path):
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path)
    recorder.on_start(info())
    recorder.on_input('command', encode_float64(0.1), T0_NS, 0)
    feed_steps(recorder, 1, 3000)
    recorder.on_parameters({'kp_a_per_rad': 0.1}, T0_NS + 3_000_000_000, 3000)
    feed_steps(recorder, 3001, 7)
    recorder.close()
    assert recorder.error is None and recorder.dropped == 0
    run = read_run(path)
    assert run.closed and run.complete and run.steps == 3007
    assert run.output_steps.tolist() == list(range(1, 3008))
    assert run.parameter_changes == [(3000, T0_NS + 3_000_000_000, {'kp_a_per_rad': 0.1})]
    assert run.inputs['command'].steps_done == [0]
    assert run.outputs['angle'][-1] == 3007 * 1e-3
    assert run.outputs['stuck'].tolist() == [k % 2 == 0 for k in range(1, 3008)]
    level, message, _, _, values = (recorder.diagnostic_status()[key] for key in (
        'level', 'message', 'name', 'hardware_id', 'values'))
    assert level == OK and dict(values)['messages_written'] == str(recorder.written)


def test_output_runs_and_end_row_in_the_step_table(tmp_path):
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info())
    feed_steps(recorder, 1, 5)
    feed_steps(recorder, 8, 2)  # steps 6 and 7 not published (publish_divider, a failure)
    recorder.close()
    with open(path, 'rb') as stream:
        rows = [row for _, _, message in make_reader(stream).iter_messages(
            topics=[NODE + '/record/steps']) for row in decode_step_table(message.data)]
    # One row per output topic where its run of consecutive steps breaks.
    for index in range(len(OUTPUT_TOPICS)):
        assert [row for row in rows if row[0] == OUTPUT_SOURCE_BASE + index] == [
            (OUTPUT_SOURCE_BASE + index, 1, 1), (OUTPUT_SOURCE_BASE + index, 6, 8)]
    assert rows[-1] == (SOURCE_END, 0, 9)
    assert read_run(path).output_steps.tolist() == [1, 2, 3, 4, 5, 8, 9]


def test_each_output_topic_carries_its_own_steps(tmp_path):
    """Topics published at different steps are read by their own rows, not by position."""
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info())
    roles = [topic.role for topic in OUTPUT_TOPICS]
    feed_steps(recorder, 1, 4)
    feed_steps(recorder, 5, 3, roles=roles[:1])  # joint_states only for steps 5..7
    feed_steps(recorder, 8, 3, roles=roles[1:])  # every other topic only for 8..10
    feed_steps(recorder, 11, 2)
    recorder.close()
    run = read_run(path)
    # Aligned by position, message 5 of friction/torque (step 8) would pass for step 5.
    assert run.output_steps.tolist() == [1, 2, 3, 4, 11, 12]
    assert run.outputs['angle'].tolist() == [k * 1e-3 for k in (1, 2, 3, 4, 11, 12)]
    assert run.outputs['friction_torque'].tolist() == run.outputs['angle'].tolist()
    assert run.outputs['stamp_ns'].tolist() == [T0_NS + k * 10 ** 6 for k in (1, 2, 3, 4, 11, 12)]


def test_the_identity_is_stored_once_as_typed_json(tmp_path):
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info(rate_hz=3.0, dt_s=1.0 / 3.0))
    feed_steps(recorder, 1, 2)
    recorder.close()
    with open(path, 'rb') as stream:
        metadata = {r.name: r.metadata for r in make_reader(stream).iter_metadata()}
    assert set(metadata['eha_ros']) == {'format', 'run'}
    identity = json.loads(metadata['eha_ros']['run'])
    assert identity['format'] == FORMAT_VERSION == 4
    assert identity['dt_s'] == 1.0 / 3.0  # exact, no repr
    assert identity['sim_time'] is False and identity['substeps'] == 1
    assert identity['topics']['joint_states'] == '/left_tab/joint_states'
    assert [t['role'] for t in identity['output_topics']] == [t.role for t in OUTPUT_TOPICS]
    # Stored once: model, preset, rate and use_sim_time are identity fields only.
    assert not {'model', 'preset', 'rate', 'use_sim_time'} & set(identity['parameters'])
    run = read_run(path)
    assert run.info.rate_hz == 3.0 and run.parameters['rate'] == 3.0
    assert run.parameters['kp_a_per_rad'] == preset('reversible').kp_a_per_rad
    assert run.topics['parameter_events'] == '/parameter_events'


FORMAT_1_FILE = os.path.join(os.path.dirname(__file__), 'data', 'format1_offline.mcap')


def test_a_format_1_file_is_still_read_and_replays_bit_identically():
    """A file of the previous format (eha_sim --mcap of eha_ros 0.1.0, before format 2).

    Written by ``eha_sim --duration 0.2 --command step:10deg@0.01 --load sine:20,5@0.05
    --mcap``: 200 steps, 2 commands, 150 loads, no parameter change.
    """
    run = read_run(FORMAT_1_FILE)
    assert run.info.format == 1 and run.info.source == 'eha_sim'
    assert run.info.dt_s == 0.001 and run.info.rate_hz == 1000.0 and run.info.sim_time
    assert run.parameters['rate'] == 1000.0 and run.parameters['model'] == 'first_order'
    assert run.parameters['kp_a_per_rad'] == preset('reversible').kp_a_per_rad
    assert run.parameter_changes == []
    assert run.steps == 200 and run.output_steps.tolist() == list(range(1, 201))
    assert len(run.inputs['command'].data) == 2 and len(run.inputs['load_torque'].data) == 150
    assert all(count == 0 for _, count in compare(replay_run(run)).values())


FORMAT_3_FILE = os.path.join(os.path.dirname(__file__), 'data', 'format3_offline.mcap')


def test_a_format_3_file_is_still_read_and_replays_bit_identically():
    """A file of the previous format (one actuator, inputs on sources 0/1), from eha_sim.

    Written by the previous release's ``eha_sim --duration 0.2 --command step:10deg@0.01
    --load sine:20,5@0.05 --mcap``: 200 steps, 2 commands, 150 loads.
    """
    run = read_run(FORMAT_3_FILE)
    assert run.info.format == 3 and run.info.actuators == []
    assert run.info.actuator_set().names == ('eha',)
    assert set(run.inputs) == {'command', 'load_torque'}
    assert len(run.inputs['command'].data) == 2 and len(run.inputs['load_torque'].data) == 150
    assert run.steps == 200 and run.output_steps.tolist() == list(range(1, 201))
    assert all(count == 0 for _, count in compare(replay_run(run)).values())


@pytest.mark.parametrize('record', [{'format': '5'}, {'format': '3'},
                                    {'format': '2', 'run': '{"node": "/eha"}'},
                                    {'format': '1', 'node': NODE}])
def test_an_unknown_or_broken_identity_is_refused_saying_so(tmp_path, record):
    path = tmp_path / 'other.mcap'
    with BagWriter(path, metadata={'eha_ros': record}) as bag:
        bag.write(bag.add_topic('/x', 'std_msgs/msg/Float64'), encode_float64(0.0), 1)
    with pytest.raises(RunFileError, match='not supported|does not parse'):
        read_run(path)


def queued(recorder):
    """Return how many messages wait in the recorder's queue (its logging status says)."""
    return int(dict(recorder.diagnostic_status()['values'])['queued'])


def test_a_writer_overflow_stops_the_recording_from_the_writer_thread(tmp_path):
    """The caller outruns the writer: the file is closed by the writer, readable, counted."""
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, max_queued=2000)
    recorder.on_start(info())
    recorder.on_input('command', encode_float64(0.1), T0_NS, 0)
    step = 1
    deadline = time.monotonic() + 60.0
    while recorder.written < 1000:  # fed no faster than it writes: the writer keeps up
        assert time.monotonic() < deadline, 'the writer never wrote'
        feed_steps(recorder, step, 10)
        step += 10
        # The next steps wait for the writer to take these, however slowly the machine
        # runs its thread: the queue never nears max_queued here.
        wait_until(lambda: queued(recorder) == 0, deadline - time.monotonic(),
                   what='the writer taking the queued messages')
    while recorder.error is None:  # then flooded while the writer is writing
        assert time.monotonic() < deadline, 'the writer never fell behind'
        feed_steps(recorder, step, 500)
        step += 500
    assert recorder._thread.is_alive()  # the writer closed the file and goes on
    feed_steps(recorder, step, 100)  # the caller goes on; nothing raises
    recorder.close()
    assert 'fell 2000 messages behind' in recorder.error
    assert recorder.written >= 1000 and recorder.dropped > 0
    status = recorder.diagnostic_status()
    assert status['level'] == ERROR and 'fell 2000 messages behind' in status['message']
    results = read_with_all_readers(path)
    for name, result in results.items():
        assert result['errors'] == [] and result['complete'], name
    run = read_run(path)
    assert run.steps > 0
    assert run.output_steps.tolist() == list(range(1, len(run.output_steps) + 1))
    assert run.outputs['angle'].tolist() == [k * 1e-3 for k in run.output_steps.tolist()]


def test_file_that_cannot_be_created_is_reported_not_raised():
    path = '/proc/eha_no_such_dir/run.mcap'
    recorder = RunRecorder(path)
    recorder.on_start(info())
    feed_steps(recorder, 1, 10)
    recorder.close()
    status = recorder.diagnostic_status()
    assert status['level'] == ERROR and path in status['message']
    assert status['name'] == NODE + ': logging'
    assert recorder.dropped == 10 * len(OUTPUT_TOPICS)  # every output of the 10 steps


@pytest.mark.parametrize('threaded', [False, True])
def test_full_disk_stops_the_recording_not_the_caller(small_filesystem, threaded):
    recorder = RunRecorder(small_filesystem('64k') / 'run.mcap', threaded=threaded)
    recorder.on_start(info())
    step = 1
    deadline = time.monotonic() + 30.0
    while recorder.error is None:  # 64 KiB fill within a few seconds of run
        assert time.monotonic() < deadline, 'the disk never filled'
        feed_steps(recorder, step, 100)
        step += 100
        time.sleep(0.005)  # pace the caller as the node's ticks would
    feed_steps(recorder, step, 100)  # the caller goes on; nothing raises
    recorder.close()
    status = recorder.diagnostic_status()
    assert status['level'] == ERROR
    assert 'No space left on device' in status['message']
    assert int(dict(status['values'])['messages_dropped']) >= 700


def test_run_file_names_hold_node_and_start_time_and_never_collide(tmp_path):
    first = run_file_path(tmp_path, '/left_tab/eha', 0)
    assert os.path.basename(first).startswith('left_tab_eha_')
    assert first.endswith('.mcap')
    open(first, 'w').close()
    second = run_file_path(tmp_path, '/left_tab/eha', 0)
    assert second != first and second.endswith('_2.mcap')
    assert run_file_path(tmp_path, '/right_tab/eha', 0) != first


def test_reading_what_is_not_a_run_file_raises_run_file_error(tmp_path):
    text = tmp_path / 'notes.mcap'
    text.write_text('not mcap')
    for path in (text, tmp_path / 'missing.mcap'):
        with pytest.raises(RunFileError):
            read_run(path)


def test_every_output_of_the_table_round_trips_through_its_message():
    """Encoding and decoding follow the outputs table: a new row needs no other change."""
    from eha_ros.recording.output_messages import decode_output
    state = FakeState(3)
    payloads = ENCODE(state, T0_NS)
    assert set(payloads) == {topic.role for topic in OUTPUT_TOPICS}
    decoded = {}
    for topic in OUTPUT_TOPICS:
        decoded.update(decode_output(topic, payloads[topic.role]))
    assert decoded.pop('stamp_ns') == T0_NS
    assert decoded == {row.name: getattr(state, row.attribute) for row in OUTPUTS}


def step_table_rows(path):
    with open(path, 'rb') as stream:
        return [row for _, _, message in make_reader(stream).iter_messages(
            topics=[NODE + '/record/steps']) for row in decode_step_table(message.data)]


def test_marks_hold_the_node_step_count_and_failed_steps_have_rows(tmp_path):
    """Steps without outputs (failed, unpublished, the last ones) are in the file's count."""
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info())
    feed_steps(recorder, 1, 5)
    recorder.on_steps_done(5, T0_NS + 5_000_000)
    for step in (6, 7, 8):  # refused by the model: counted, nothing published
        recorder.on_step_failed(step, T0_NS + step * 1_000_000)
    recorder.on_steps_done(10, T0_NS + 10_000_000)  # 9, 10 not published (publish_divider)
    feed_steps(recorder, 11, 2)
    recorder.on_step_failed(13, T0_NS + 13_000_000)
    recorder.on_steps_done(20, T0_NS + 20_000_000)  # the last 7 steps publish nothing
    recorder.close()
    rows = step_table_rows(path)
    assert [row for row in rows if row[0] == SOURCE_FAILED] == [
        (SOURCE_FAILED, 3, 6), (SOURCE_FAILED, 1, 13)]  # (source, count, first step)
    assert rows[-1] == (SOURCE_END, 0, 20)
    run = read_run(path)
    assert run.closed and run.steps == run.node_steps == 20
    assert run.failed_steps.tolist() == [6, 7, 8, 13]
    assert run.output_steps.tolist() == [1, 2, 3, 4, 5, 11, 12]


def test_a_run_that_publishes_nothing_still_has_marks_with_its_steps(tmp_path):
    """publish_divider beyond the run: no output at all, yet every mark counts the steps."""
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info())
    recorder.on_input('command', encode_float64(0.1), T0_NS, 0)
    for steps in range(1, 1001):  # 1 s of ticks at 1 kHz, one step each
        recorder.on_steps_done(steps, T0_NS + steps * 1_000_000)
    recorder.close()
    marks = [row[2] for row in step_table_rows(path) if row[0] == SOURCE_MARK]
    assert len(marks) >= 9 and marks == sorted(marks) and marks[-1] >= 900  # every 0.1 s
    run = read_run(path)
    assert run.steps == run.node_steps == 1000 and run.output_steps.size == 0
    assert run.inputs['command'].steps_done == [0]


def test_an_undecodable_input_is_kept_raw_where_strict_readers_decode_it(tmp_path):
    """An 11-byte 'Float64' on the command topic: every reader decodes every message."""
    path = tmp_path / 'run.mcap'
    short = b'\x00\x01\x00\x00' + bytes(range(1, 8))  # 11 bytes: not a Float64
    padded = encode_float64(2.5) + bytes(4)  # a value the node accepts, 4 bytes too long
    big_endian = b'\x00\x00\x00\x00' + struct.pack('>d', -1.0)
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info())
    recorder.on_input('command', encode_float64(0.1), T0_NS, 0)
    recorder.on_input('command', short, T0_NS + 1, 0)
    recorder.on_input('load_torque', padded, T0_NS + 2, 0)
    recorder.on_input('load_torque', big_endian, T0_NS + 3, 0)
    feed_steps(recorder, 1, 3)
    recorder.close()
    results = read_with_all_readers(path)
    for name, result in results.items():
        assert result['errors'] == [] and result['complete'], name
        topics = result['topics']
        assert topics['/left_tab/command']['count'] == 1, name
        assert topics['/left_tab/command/undecodable']['count'] == 1, name
        assert topics['/left_tab/load_torque/undecodable']['count'] == 2, name
        assert topics['/left_tab/command/undecodable']['schema'] in (
            'std_msgs/msg/UInt8MultiArray', 'std_msgs/UInt8MultiArray'), name
        # The wrapped bytes are the payload as received.
        assert topics['/left_tab/command/undecodable']['first']['data'] == list(short), name
    run = read_run(path)
    command, load = run.inputs['command'], run.inputs['load_torque']
    assert command.data == [encode_float64(0.1), short]
    assert command.undecodable == [False, True] and command.values() == [0.1, None]
    assert load.data == [padded, big_endian] and load.values() == [2.5, -1.0]
    report = replay_run(run)
    assert {role: count for role, count in report.rejected.items() if count} == {'command': 1}
    undecodable = {role: count for role, count in report.undecodable.items() if count}
    assert undecodable == {'command': 1, 'load_torque': 2}


def test_a_joint_state_with_serializer_padding_is_recorded_as_its_message(tmp_path):
    """The rclpy serialize_message leaves 8 bytes after an empty velocity: still a JointState."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    path = tmp_path / 'run.mcap'
    data = serialize_message(JointState(name=['eha'], position=[0.25]))
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info())
    recorder.on_input('joint_commands', data, T0_NS, 0)
    feed_steps(recorder, 1, 3)
    recorder.close()
    for name, result in read_with_all_readers(path).items():
        assert result['errors'] == [] and result['complete'], name
        assert result['topics']['/left_tab/joint_commands']['count'] == 1, name
        assert '/left_tab/joint_commands/undecodable' not in result['topics'] or \
            result['topics']['/left_tab/joint_commands/undecodable']['count'] == 0, name
    run = read_run(path)
    commands = run.inputs['joint_commands']
    assert commands.undecodable == [False]
    assert data.startswith(commands.data[0]) and len(data) - len(commands.data[0]) == 8
    report = replay_run(run)
    assert not any(report.rejected.values()) and not any(report.undecodable.values())


FOREIGN = b"someone else's file"


def gone_deleted(path):
    os.unlink(path)


def gone_replaced(path):
    other = path.with_name('other.mcap')
    other.write_bytes(FOREIGN)
    os.replace(other, path)


def gone_moved(path):
    os.rename(path, path.with_name('moved_away.mcap'))


@pytest.mark.parametrize('threaded', [False, True])
@pytest.mark.parametrize('make_gone', [gone_deleted, gone_replaced, gone_moved])
def test_a_run_file_that_leaves_its_path_goes_on_in_a_complete_copy(
        tmp_path, make_gone, threaded):
    """Deleted, replaced or moved mid-run: ERROR names it; the new file is the whole run."""
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=threaded, chunk_seconds=0.05)
    recorder.on_start(info())
    recorder.on_input('command', encode_float64(0.1), T0_NS, 0)
    feed_steps(recorder, 1, 200)
    recorder.on_parameters({'kp_a_per_rad': 0.1}, T0_NS + 200_000_000, 200)
    deadline = time.monotonic() + 20.0
    while recorder.written < 200 * 7:  # on disk, committed
        assert time.monotonic() < deadline, 'the writer never wrote'
        time.sleep(0.01)
    make_gone(path)
    step = 201
    while not recorder.relocations:  # noticed at the next chunk commit
        assert time.monotonic() < deadline, 'the recorder never noticed'
        feed_steps(recorder, step, 10)
        step += 10
        time.sleep(0.002)
    feed_steps(recorder, step, 100)
    recorder.on_steps_done(step + 99, T0_NS + (step + 99) * 1_000_000)
    new = tmp_path / 'run_2.mcap'
    status = recorder.diagnostic_status()
    assert status['level'] == ERROR
    assert str(path) in status['message'] and str(new) in status['message']
    what = {gone_deleted: 'was deleted', gone_replaced: 'was replaced by another file',
            gone_moved: 'is no longer at its path'}[make_gone]
    assert what in status['message']
    assert dict(status['values'])['file'] == str(new)
    recorder.close()
    assert recorder.error is None and recorder.dropped == 0
    if make_gone is gone_replaced:
        assert path.read_bytes() == FOREIGN  # never overwritten
    for name, result in read_with_all_readers(new).items():
        assert result['errors'] == [] and result['complete'], name
    run = read_run(new)
    assert run.closed and run.steps == run.node_steps == step + 99
    assert run.output_steps.tolist() == list(range(1, step + 100))  # from the very start
    assert run.outputs['angle'].tolist() == [k * 1e-3 for k in range(1, step + 100)]
    assert run.inputs['command'].steps_done == [0]
    assert run.parameter_changes == [(200, T0_NS + 200_000_000, {'kp_a_per_rad': 0.1})]
    assert run.relocated['previous_path'] == str(path) and what in run.relocated['reason']


def test_a_run_file_deleted_just_before_close_is_closed_as_a_copy(tmp_path):
    """No commit between the deletion and the close: the close itself notices it."""
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)  # chunks of 0.5 s: all still open
    recorder.on_start(info())
    feed_steps(recorder, 1, 100)
    os.unlink(path)
    recorder.close()
    new = tmp_path / 'run_2.mcap'
    assert not path.exists() and recorder.path == str(new) and recorder.error is None
    for name, result in read_with_all_readers(new).items():
        assert result['errors'] == [] and result['complete'], name
    assert read_run(new).output_steps.tolist() == list(range(1, 101))


def test_a_removed_record_dir_is_made_again_for_the_copy(tmp_path):
    """The whole record_dir removed: the copy goes where the file was, in a new directory."""
    directory = tmp_path / 'eha_runs'
    directory.mkdir()
    path = directory / 'run.mcap'
    recorder = RunRecorder(path, threaded=False, chunk_seconds=0.05)
    recorder.on_start(info())
    feed_steps(recorder, 1, 100)
    shutil.rmtree(directory)
    feed_steps(recorder, 101, 100)
    recorder.close()
    new = directory / 'run_2.mcap'
    assert recorder.error is None and recorder.relocations[0][1] == str(new)
    assert read_run(new).output_steps.tolist() == list(range(1, 201))


def test_a_node_records_the_topics_of_every_actuator_and_not_the_per_actuator_views(tmp_path):
    """joint_states and actuator_states hold every output; the views are published only."""
    from eha_ros.model.actuators import Actuators
    from eha_ros.recording.output_messages import (FleetEncoder, node_output_topics,
                                                   run_output_topics)
    from eha_ros.recording.run_file import describe_topics
    actuators = Actuators(['eha'])
    published = node_output_topics(actuators, True)
    encode = FleetEncoder(actuators, published)
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info(output_topics=describe_topics(run_output_topics(actuators)),
                           actuators=['eha']))
    for step in range(1, 21):
        payloads = encode(fake_fleet_state(step), T0_NS + step * 1_000_000)
        assert len(payloads) == 11  # joint_states, actuator_states and 9 views
        recorder.on_step(step, T0_NS + step * 1_000_000, payloads)
    recorder.close()
    with open(path, 'rb') as stream:
        counts = {}
        for _, channel, _ in make_reader(stream).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert {topic: n for topic, n in counts.items() if n == 20} == {
        '/left_tab/joint_states': 20, '/left_tab/actuator_states': 20}
    run = read_run(path)
    assert run.output_steps.tolist() == list(range(1, 21))
    for row in OUTPUTS:  # every output of the table, from the two topics
        expected = [getattr(FakeState(step), row.attribute) for step in range(1, 21)]
        assert run.outputs[row.name].tolist() == expected, row.name


def fake_fleet_state(step):
    """Return FakeState's values as the state arrays of a fleet of one actuator."""
    from eha_ros.model.fleet import write_state
    from eha_ros.model.layout import new_arrays
    state = new_arrays(1)
    for row in OUTPUTS:
        write_state(*state, row.attribute, getattr(FakeState(step), row.attribute))
    return state


def fill_until(recorder, step, condition, what, timeout_s=30.0):
    """Feed steps (paced as the node's ticks) until ``condition()``; return the next step."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, what
        feed_steps(recorder, step, 50)
        recorder.on_steps_done(step + 49, T0_NS + (step + 49) * 1_000_000)
        step += 50
        time.sleep(0.002)
    return step


@pytest.mark.parametrize('threaded', [False, True])
def test_a_full_disk_is_a_gap_and_the_recording_resumes_in_a_new_part(
        small_filesystem, threaded):
    mount = small_filesystem('512k')
    ballast = mount / 'ballast'
    ballast.write_bytes(bytes(300 * 1024))
    recorder = RunRecorder(mount / 'run', threaded=threaded, chunk_seconds=0.05)
    recorder.on_start(info())
    recorder.on_input('command', encode_float64(0.1), T0_NS, 0)
    step = fill_until(recorder, 1, lambda: recorder._gaps_begun, 'the disk never filled')
    status = recorder.diagnostic_status()
    assert status['level'] == ERROR and 'No space left on device' in status['message']
    assert 'not recording since step' in status['message']
    step = fill_until(recorder, step, lambda: recorder.lost_in_gaps > 500,
                      'nothing lost in the gap')
    gap_end = step - 1
    ballast.unlink()  # space returns: a new part within RESUME_RETRY_S
    step = fill_until(recorder, step, lambda: recorder._gaps_restarted, 'never resumed')
    resumed_at = step - 1
    feed_steps(recorder, step, 300)
    recorder.on_steps_done(step + 299, T0_NS + (step + 299) * 1_000_000)
    recorder.close()
    last = step + 299
    assert recorder.error is None
    status = recorder.diagnostic_status()
    assert status['level'] == ERROR and 'gap' in status['message']
    assert dict(status['values'])['gaps'] == '1'
    # Every part is a whole file for every reader, and metadata.yaml lists what they hold.
    parts = bag_parts(mount / 'run')
    assert len(parts) == 2
    for part in parts:
        for name, result in read_with_all_readers(part).items():
            assert result['errors'] == [] and result['complete'], (part, name)
    run = read_run(mount / 'run')
    (gap,) = run.gaps
    assert 'No space left on device' in gap['reason']
    # The run is the steps before the gap: every one of them there with its outputs.
    assert gap['first_step'] == run.steps + 1 and run.steps < gap_end
    assert run.output_steps.tolist() == list(range(1, run.steps + 1))
    assert run.outputs['angle'].tolist() == [k * 1e-3 for k in range(1, run.steps + 1)]
    assert gap_end <= gap['last_step'] <= resumed_at
    assert run.recorded_steps == last and run.closed and run.node_steps == last
    windows = list(iter_run(mount / 'run', 97))
    assert windows[-1].gaps == run.gaps and windows[-1].steps == run.steps
    assert sum(len(w.output_steps) for w in windows) == run.steps


def test_input_losses_are_recorded_at_each_call_and_the_last_totals_read_back(tmp_path):
    # Written inline: the file is read while recording, and a writer thread with an empty
    # queue may still be in the middle of the record it took last.
    recorder = RunRecorder(tmp_path / 'run', threaded=False)
    recorder.on_start(info())
    feed_steps(recorder, 1, 100)
    recorder.on_input_losses({'command/oversized': 2, 'command/malformed': 0}, T0_NS, 100)
    feed_steps(recorder, 101, 100)
    recorder.on_input_losses({'command/oversized': 3, 'joint_commands/queue_overflow': 7},
                             T0_NS + 10**8, 200)
    # Committed at once, before close: a kill -9 now keeps these totals.
    with open(bag_parts(tmp_path / 'run')[0], 'rb') as stream:
        records = [record.metadata for record in make_reader(stream).iter_metadata()
                   if record.name == 'eha_ros_input_losses']
    assert json.loads(records[-1]['totals']) == {'command/oversized': 3,
                                                 'joint_commands/queue_overflow': 7}
    assert records[-1]['step'] == '200'
    recorder.close()
    run = read_run(tmp_path / 'run')
    assert run.input_losses == {'command/oversized': 3, 'joint_commands/queue_overflow': 7}
    assert list(iter_run(tmp_path / 'run', 50))[-1].input_losses == run.input_losses


def test_a_closed_part_deleted_while_recording_is_reported_at_the_next_commit(tmp_path):
    recorder = RunRecorder(tmp_path / 'run', threaded=False, chunk_seconds=0.05,
                           max_duration_s=0.1)
    recorder.on_start(info())
    feed_steps(recorder, 1, 400)
    first = bag_parts(tmp_path / 'run')[0]
    assert len(bag_parts(tmp_path / 'run')) > 1
    assert recorder.diagnostic_status()['level'] == OK
    os.unlink(first)
    feed_steps(recorder, 401, 100)  # commits (log time passes chunk_seconds)
    status = recorder.diagnostic_status()
    assert status['level'] == ERROR
    assert os.path.basename(first) in status['message'] and 'was deleted' in status['message']
    assert os.path.basename(first) in dict(status['values'])['parts_lost']
    recorder.close()
    with pytest.raises(RunFileError, match='missing'):
        read_run(tmp_path / 'run')


@pytest.mark.parametrize('name, value', [
    ('record_max_size_mb', 0.001), ('record_max_size_mb', -1.0),
    ('record_max_duration_s', 0.5), ('record_max_duration_s', float('nan'))])
def test_split_limits_below_their_minimum_are_refused_with_the_rule(name, value):
    from eha_ros.model.parameters import ParameterError
    from eha_ros.recording.bag_directory import check_split_limit, SPLIT_LIMITS
    with pytest.raises(ParameterError, match=f'parameter {name}: must be 0 '
                       rf'\(no limit\) or a finite number >= {SPLIT_LIMITS[name][0]:g}'):
        check_split_limit(name, value)
    check_split_limit(name, 0.0)
    check_split_limit(name, SPLIT_LIMITS[name][0])


def test_the_node_timing_status_is_read_from_rclpys_serialization():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from eha_ros.recording.run_file import _timing_value
    array = DiagnosticArray(status=[
        DiagnosticStatus(level=b'\x00', name='/other: timing', message='running',
                         values=[KeyValue(key='skipped_steps', value='99')]),
        DiagnosticStatus(level=b'\x02', name=NODE + ': timing', message='3 steps skipped',
                         hardware_id=NODE, values=[KeyValue(key='steps', value='12'),
                                                   KeyValue(key='skipped_steps', value='3')])])
    array.header.stamp.sec, array.header.frame_id = 7, 'frame'
    assert _timing_value(serialize_message(array), NODE, 'skipped_steps') == '3'
    assert _timing_value(serialize_message(DiagnosticArray()), NODE, 'skipped_steps') is None


def test_a_writer_far_behind_is_warn_before_it_overflows(tmp_path, monkeypatch):
    recorder = RunRecorder(tmp_path / 'run', max_queued=2000)
    write_queued = recorder._write_queued
    monkeypatch.setattr(recorder, '_write_queued', lambda: None)  # the writer stalls
    recorder.on_start(info())
    step = 1
    while queued(recorder) + len(OUTPUT_TOPICS) <= 200:  # up to 10 % of max_queued: OK
        feed_steps(recorder, step, 1)
        step += 1
        assert recorder.diagnostic_status()['level'] == OK
    feed_steps(recorder, step, 1)
    status = recorder.diagnostic_status()
    assert status['level'] == WARN
    assert f'the writer is {queued(recorder)} messages behind' in status['message']
    monkeypatch.setattr(recorder, '_write_queued', write_queued)
    recorder.close()
    assert recorder.error is None and read_run(tmp_path / 'run').steps == step


def _payloads_by_topic(path):
    """Return ``{topic: [payload, ...]}`` of the MCAP file at ``path``, read by mcap."""
    payloads = {}
    with open(path, 'rb') as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            payloads.setdefault(channel.topic, []).append(message.data)
    return payloads


def test_what_apply_input_read_is_recorded_exactly_without_a_second_reading(
        tmp_path, monkeypatch):
    """The node hands the recorder ``InputResult.clean``: the recorder decodes nothing.

    The payloads read back raw (``mcap``) and checked by ``rosbags``' strict CDR reader
    and rclpy's: the largest JointState rclpy serializes (its stray bytes after the
    empty velocity cut), one with 5 bytes too many (kept raw on the undecodable channel),
    a Float64MultiArray with its 3 bytes of alignment (kept as sent).
    """
    from rosbags.typesys import get_typestore, Stores
    from std_msgs.msg import Float64MultiArray
    from eha_ros.recording import run_recorder
    from eha_ros.recording.input_messages import (apply_input, input_topics,
                                                  MAX_NAME_BYTES, MIN_JOINT_STATE_NAMES)
    from eha_ros.model.actuators import Actuators
    names = ['eha'] + ['n' * MAX_NAME_BYTES] * (MIN_JOINT_STATE_NAMES - 1)
    largest = JointState(name=names, position=[0.05] * len(names))
    largest.header.frame_id = 'f' * MAX_NAME_BYTES
    joint = serialize_message(largest)
    too_long = joint + b'\x01' * 5
    array = serialize_message(Float64MultiArray(data=[0.25])) + bytes(3)
    topics = {topic.role: topic for topic in input_topics(Actuators(['eha']))}
    sent = [('joint_commands', joint), ('joint_commands', too_long), ('commands', array)]

    def unread(*args):
        raise AssertionError('the recorder decoded a payload the node had read')
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(info())
    with monkeypatch.context() as patch:
        patch.setattr(run_recorder, 'clean_payload', unread)
        for k, (role, data) in enumerate(sent):
            result = apply_input(topics[role], data, {'eha': 0}, [0.0])
            recorder.on_input(role, data, T0_NS + k, 0, clean=result.clean)
    feed_steps(recorder, 1, 3)
    recorder.close()
    recorded = _payloads_by_topic(path)
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    kept = recorded['/left_tab/joint_commands']
    assert len(kept) == 1 and joint.startswith(kept[0]) and len(kept[0]) < len(joint)
    strict = typestore.deserialize_cdr(kept[0], 'sensor_msgs/msg/JointState')
    assert list(strict.name) == names and strict.position.tolist() == [0.05] * len(names)
    # What a strict writer writes of it is as long (alignment bytes may differ).
    assert len(typestore.serialize_cdr(strict, 'sensor_msgs/msg/JointState')) == len(kept[0])
    assert deserialize_message(kept[0], JointState) == largest
    raw = recorded['/left_tab/joint_commands/undecodable']
    wrapped = typestore.deserialize_cdr(raw[0], 'std_msgs/msg/UInt8MultiArray')
    assert len(raw) == 1 and wrapped.data.tobytes() == too_long
    assert recorded['/left_tab/commands'] == [array]
    # The same file as a recorder that reads each payload itself.
    again = tmp_path / 'again.mcap'
    recorder = RunRecorder(again, threaded=False)
    recorder.on_start(info())
    for k, (role, data) in enumerate(sent):
        recorder.on_input(role, data, T0_NS + k, 0)
    feed_steps(recorder, 1, 3)
    recorder.close()
    read_again = _payloads_by_topic(again)
    assert {topic: data for topic, data in read_again.items() if 'diagnostics' not in topic} \
        == {topic: data for topic, data in recorded.items() if 'diagnostics' not in topic}
