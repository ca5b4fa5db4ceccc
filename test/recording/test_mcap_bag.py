"""eha_ros.recording.mcap_writer: files that mcap, rosbags and Foxglove's readers all decode."""

import errno
import math
import os
from pathlib import Path
import random
import select
import shutil
import signal
import struct
import subprocess
import sys
import time

from eha_ros.recording import cdr, mcap_reader, mcap_writer
from eha_ros.recording.mcap_reader import finish_truncated_bag
from eha_ros.recording.mcap_writer import BagOpenError, BagWriter
from eha_ros.recording.ros_types import (
    message_definition, MessageDefinitionNotFoundError, type_description_hash)
import killed_writer
from mcap.reader import make_reader
from mcap_readers import (
    read_with_all_readers, read_with_foxglove, read_with_mcap, read_with_rosbags)
import pytest
import rclpy
from rclpy.node import Node
import yaml

SHARE = Path(sys.prefix) / 'share'
T0_NS = 1_700_000_000_000_000_000
TICK_NS = 1_000_000
SECONDS = 3
NAMESPACE = '/left_tab'

TOPIC_TYPES = {
    NAMESPACE + '/joint_states': 'sensor_msgs/msg/JointState',
    NAMESPACE + '/command': 'std_msgs/msg/Float64',
    NAMESPACE + '/load_torque': 'std_msgs/msg/Float64',
    NAMESPACE + '/motor_speed': 'std_msgs/msg/Float64',
    NAMESPACE + '/fault_active': 'std_msgs/msg/Bool',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/parameter_events': 'rcl_interfaces/msg/ParameterEvent',
}
NEW_PARAMETERS = [
    ('sv_gain', 0.004), ('max_deflection_deg', 30.0), ('rate_hz', 1000),
    ('use_sim_time', False), ('fault_mode', 'none'), ('pressure_limits_bar', [10.0, 210.0]),
    ('joint_names', ['left_tab_hinge']),
]
CHANGED_PARAMETERS = [('sv_gain', 0.005)]


def stamp(time_ns):
    return time_ns // 1_000_000_000, time_ns % 1_000_000_000


def angle(tick):
    return 0.1 * math.sin(2 * math.pi * 0.5 * tick * 1e-3)


def diagnostic_statuses(tick):
    return [(0, 'eha_emulator: actuator', 'OK', 'left_tab',
             [('angle_rad', '%.6f' % angle(tick)), ('ticks', str(tick))])]


def write_realistic_bag(path):
    """Write SECONDS of a 1 kHz emulator run; return {topic: (count, first message)}."""
    expected = {}

    def record(channel, topic, data, time_ns, message):
        bag.write(channel, data, time_ns, time_ns - 20_000)
        count, first = expected.get(topic, (0, message))
        expected[topic] = (count + 1, first)

    with BagWriter(path, metadata={'eha_ros': {'scenario': 'step', 'rate_hz': 1000}}) as bag:
        channels = {topic: bag.add_topic(topic, msg_type,
                                         'transient_local' if 'parameter' in topic else 'reliable')
                    for topic, msg_type in TOPIC_TYPES.items()}
        sec, nanosec = stamp(T0_NS)
        record(channels['/parameter_events'], '/parameter_events',
               cdr.encode_parameter_event(sec, nanosec, NAMESPACE + '/eha_emulator',
                                          NEW_PARAMETERS),
               T0_NS, None)
        for tick in range(SECONDS * 1000):
            time_ns = T0_NS + tick * TICK_NS
            sec, nanosec = stamp(time_ns)
            position, velocity, effort = angle(tick), 0.05 * math.cos(tick * 1e-3), 3.5
            record(channels[NAMESPACE + '/joint_states'], NAMESPACE + '/joint_states',
                   cdr.encode_joint_state(sec, nanosec, 'left_tab_link', ['left_tab_hinge'],
                                          [position], [velocity], [effort]),
                   time_ns, {'header': {'stamp': {'sec': sec, 'nanosec': nanosec},
                                        'frame_id': 'left_tab_link'},
                             'name': ['left_tab_hinge'], 'position': [position],
                             'velocity': [velocity], 'effort': [effort]})
            for topic, value in (('/command', 0.05 if tick >= 500 else 0.0),
                                 ('/load_torque', -2.0 + tick * 1e-4),
                                 ('/motor_speed', 150.0 * position)):
                record(channels[NAMESPACE + topic], NAMESPACE + topic,
                       cdr.encode_float64(value), time_ns, {'data': value})
            if tick % 100 == 0:
                record(channels[NAMESPACE + '/fault_active'], NAMESPACE + '/fault_active',
                       cdr.encode_bool(tick >= 2000), time_ns, {'data': tick >= 2000})
            if tick % 1000 == 0:
                record(channels['/diagnostics'], '/diagnostics',
                       cdr.encode_diagnostic_array(sec, nanosec, diagnostic_statuses(tick)),
                       time_ns,
                       {'header': {'stamp': {'sec': sec, 'nanosec': nanosec}, 'frame_id': ''},
                        'status': [{'level': level, 'name': name, 'message': message,
                                    'hardware_id': hardware_id,
                                    'values': [{'key': k, 'value': v} for k, v in values]}
                                   for level, name, message, hardware_id, values
                                   in diagnostic_statuses(tick)]})
            if tick == 1500:
                record(channels['/parameter_events'], '/parameter_events',
                       cdr.encode_parameter_event(sec, nanosec, NAMESPACE + '/eha_emulator',
                                                  changed=CHANGED_PARAMETERS),
                       time_ns, None)
    return expected


def parameter_messages(parameters):
    """Plain dicts of rcl_interfaces/msg/Parameter for (name, value) pairs."""
    fields = {
        cdr.PARAMETER_BOOL: 'bool_value', cdr.PARAMETER_INTEGER: 'integer_value',
        cdr.PARAMETER_DOUBLE: 'double_value', cdr.PARAMETER_STRING: 'string_value',
        cdr.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
        cdr.PARAMETER_STRING_ARRAY: 'string_array_value',
    }
    messages = []
    for name, value in parameters:
        plain_value = {
            'type': cdr.parameter_type(value), 'bool_value': False, 'integer_value': 0,
            'double_value': 0.0, 'string_value': '', 'byte_array_value': [],
            'bool_array_value': [], 'integer_array_value': [], 'double_array_value': [],
            'string_array_value': []}
        plain_value[fields[plain_value['type']]] = value
        messages.append({'name': name, 'value': plain_value})
    return messages


@pytest.fixture(scope='module')
def realistic_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('bag') / 'left_tab.mcap'
    expected = write_realistic_bag(path)
    sec, nanosec = stamp(T0_NS)
    count, _ = expected['/parameter_events']
    expected['/parameter_events'] = (count, {
        'stamp': {'sec': sec, 'nanosec': nanosec}, 'node': NAMESPACE + '/eha_emulator',
        'new_parameters': parameter_messages(NEW_PARAMETERS), 'changed_parameters': [],
        'deleted_parameters': []})
    results = dict(read_with_all_readers(path), mcap_linear=read_with_mcap(path, linear=True),
                   foxglove_stream=read_with_foxglove(path, stream=True))
    return path, expected, results


@pytest.mark.parametrize('reader', ['mcap', 'rosbags', 'foxglove', 'mcap_linear',
                                    'foxglove_stream'])
def test_every_message_decodes_with_each_reader(realistic_bag, reader):
    _, expected, results = realistic_bag
    result = results[reader]
    assert result['errors'] == []
    assert result['complete'] is True
    assert sorted(result['topics']) == sorted(TOPIC_TYPES)
    for topic, (count, first) in expected.items():
        entry = result['topics'][topic]
        assert entry['schema'] == TOPIC_TYPES[topic]
        assert entry['count'] == count, topic
        assert entry['first'] == first, topic
        assert entry['first_log_time'] == T0_NS
    assert result['topics'][NAMESPACE + '/joint_states']['last_log_time'] == (
        T0_NS + (SECONDS * 1000 - 1) * TICK_NS)


def test_indexed_readers_use_the_summary(realistic_bag):
    _, _, results = realistic_bag
    assert results['mcap']['reader'] == 'seeking'
    assert results['foxglove']['reader'] == 'foxglove_indexed'
    assert results['mcap_linear']['reader'] == 'non_seeking'
    assert results['foxglove_stream']['reader'] == 'foxglove_stream'
    for reader in ('mcap', 'foxglove'):
        assert results[reader]['profile'] == 'ros2'
        assert 'eha_ros' in results[reader]['library']


def test_summary_chunks_and_metadata_record(realistic_bag):
    path, expected, _ = realistic_bag
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        metadata = {record.name: record.metadata for record in reader.iter_metadata()}
    assert summary.statistics.message_count == sum(count for count, _ in expected.values())
    # Chunks are closed every 0.5 s of log time: SECONDS * 2 chunks of at most 0.5 s.
    assert len(summary.chunk_indexes) == SECONDS * 2
    for chunk in summary.chunk_indexes:
        assert chunk.compression == 'zstd'
        assert chunk.message_end_time - chunk.message_start_time < 500_000_000
    assert metadata['eha_ros'] == {'scenario': 'step', 'rate_hz': '1000'}


def test_channel_metadata_matches_rosbag2(realistic_bag):
    path, _, results = realistic_bag
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert len(summary.channels) == len(TOPIC_TYPES)
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert schema.name == TOPIC_TYPES[channel.topic]
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == message_definition(schema.name)
        assert channel.message_encoding == 'cdr'
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        durability = 'transient_local' if 'parameter' in channel.topic else 'volatile'
        infinite = {'sec': 9223372036, 'nsec': 854775807}
        assert profiles == [{
            'history': 'keep_last', 'depth': 1 if 'parameter' in channel.topic else 10,
            'reliability': 'reliable', 'durability': durability, 'deadline': infinite,
            'lifespan': infinite, 'liveliness': 'automatic',
            'liveliness_lease_duration': infinite, 'avoid_ros_namespace_conventions': False}]
        assert channel.metadata['topic_type_hash'] == type_description_hash(schema.name)
        # The same text reaches Foxglove's reader.
        assert results['foxglove']['topics'][channel.topic]['metadata'] == channel.metadata
    [joint_state_schema] = [schema for schema in summary.schemas.values()
                            if schema.name == 'sensor_msgs/msg/JointState']
    assert b'\nMSG: std_msgs/Header\n' in joint_state_schema.data
    assert b'\nMSG: builtin_interfaces/Time\n' in joint_state_schema.data


def test_rosbags_reads_the_qos_profiles(realistic_bag):
    _, _, results = realistic_bag
    for topic, entry in results['rosbags']['topics'].items():
        assert len(entry['qos']) == 1
        assert 'RELIABLE' in entry['qos'][0], topic


def test_type_hashes_are_the_ones_rclpy_advertises():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    try:
        node = Node('eha_mcap_bag_type_hash_test', context=context)
        for index, msg_type in enumerate(sorted(set(TOPIC_TYPES.values()))):
            package, _, name = msg_type.split('/')
            module = __import__(package + '.msg', fromlist=[name])
            topic = 'eha_mcap_bag_type_hash_%d_%d' % (os.getpid(), index)
            node.create_publisher(getattr(module, name), topic, 10)
            [info] = node.get_publishers_info_by_topic(topic)
            assert type_description_hash(msg_type) == str(info.topic_type_hash)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_joint_state_schema_is_rosbag2s_full_text():
    def msg(package, name):
        return (SHARE / package / 'msg' / (name + '.msg')).read_text()

    separator = '\n' + '=' * 80 + '\n'
    assert message_definition('sensor_msgs/msg/JointState') == (
        msg('sensor_msgs', 'JointState')
        + separator + 'MSG: std_msgs/Header\n' + msg('std_msgs', 'Header')
        + separator + 'MSG: builtin_interfaces/Time\n' + msg('builtin_interfaces', 'Time'))
    # Nested types in sorted order, each once, depth first, as rosbag2 does.
    sections = [line for line in
                message_definition('diagnostic_msgs/msg/DiagnosticArray').splitlines()
                if line.startswith('MSG: ')]
    assert sections == ['MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
                        'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    sections = [line for line in
                message_definition('rcl_interfaces/msg/ParameterEvent').splitlines()
                if line.startswith('MSG: ')]
    assert sections == ['MSG: builtin_interfaces/Time', 'MSG: rcl_interfaces/Parameter',
                        'MSG: rcl_interfaces/ParameterValue']
    assert message_definition('std_msgs/msg/Float64') == msg('std_msgs', 'Float64')


def test_unwritable_path_names_the_path(tmp_path):
    missing = tmp_path / 'no_such_dir' / 'run.mcap'
    with pytest.raises(BagOpenError) as raised:
        BagWriter(missing)
    assert isinstance(raised.value, OSError)
    assert raised.value.errno == errno.ENOENT
    assert str(missing) in str(raised.value)
    with pytest.raises(BagOpenError, match='cannot create MCAP bag'):
        BagWriter(tmp_path)


def test_unknown_type_and_bad_arguments(tmp_path):
    with BagWriter(tmp_path / 'bad.mcap') as bag:
        with pytest.raises(MessageDefinitionNotFoundError, match='NoSuchType.msg'):
            bag.add_topic('/x', 'std_msgs/msg/NoSuchType')
        with pytest.raises(ValueError, match='pkg/msg/Type'):
            bag.add_topic('/x', 'Float64')
        with pytest.raises(ValueError, match='unknown QoS preset'):
            bag.add_topic('/x', 'std_msgs/msg/Float64', qos='fast')
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64', qos={'depth': 1})
        assert bag.add_topic('/x', 'std_msgs/msg/Float64') == channel
        with pytest.raises(ValueError, match='already has type'):
            bag.add_topic('/x', 'std_msgs/msg/Bool')
        bag.write('/x', cdr.encode_float64(1.0), T0_NS)
    assert read_with_mcap(tmp_path / 'bad.mcap')['topics']['/x']['count'] == 1
    with pytest.raises(ValueError):
        BagWriter(tmp_path / 'c.mcap', compression='gzip')


def read_everywhere(path):
    """Read with the three readers through the file's index and the two that scan it."""
    return dict(read_with_all_readers(path), mcap_linear=read_with_mcap(path, linear=True),
                foxglove_stream=read_with_foxglove(path, stream=True))


def summary_of(path):
    with open(path, 'rb') as stream:
        return make_reader(stream).get_summary()


def test_open_bag_is_complete_after_each_chunk_of_log_time(tmp_path):
    path = tmp_path / 'log_time.mcap'
    with BagWriter(path, chunk_seconds=0.5) as bag:
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
        # A new bag is a complete file, with its (empty) summary.
        for name, result in read_everywhere(path).items():
            assert result['errors'] == [], name
            assert result['complete'] is True, name
        for tick in range(1200):
            bag.write(channel, cdr.encode_float64(tick), T0_NS + tick * TICK_NS)
        # Two chunks of 0.5 s were committed, each with a new summary and footer; the
        # last 0.2 s is still in memory.
        for name, result in read_everywhere(path).items():
            assert result['errors'] == [], name
            assert result['complete'] is True, name
            assert result['topics']['/x']['count'] == 1000, name
        summary = summary_of(path)
        assert summary.statistics.message_count == 1000
        assert len(summary.chunk_indexes) == 2


class SteppedClock:
    """A stand-in for the ``time`` module of mcap_writer: a monotonic clock the test moves."""

    def __init__(self):
        """Start at an arbitrary reading, as time.monotonic_ns does."""
        self.now_ns = 12_345_000_000_000

    def monotonic_ns(self):
        """Return the current reading."""
        return self.now_ns


def test_open_bag_is_flushed_after_chunk_seconds_of_wall_time(tmp_path, monkeypatch):
    # The writer's wall clock is moved by the test, not slept through: the second write
    # comes 0.25 s of wall time after the first and the third in the same instant, however
    # loaded the machine is.
    clock = SteppedClock()
    monkeypatch.setattr(mcap_writer, 'time', clock)
    path = tmp_path / 'wall_time.mcap'
    with BagWriter(path, chunk_seconds=0.2) as bag:
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
        bag.write(channel, cdr.encode_float64(0.0), T0_NS)
        assert '/x' not in read_with_mcap(path)['topics']
        clock.now_ns += 250_000_000
        # Log time stands still (a paused simulation clock); wall time forces the commit
        # of the chunk before this message starts the next one.
        bag.write(channel, cdr.encode_float64(1.0), T0_NS)
        assert read_with_mcap(path)['topics']['/x']['count'] == 1
        bag.write(channel, cdr.encode_float64(2.0), T0_NS)
        assert read_with_mcap(path)['topics']['/x']['count'] == 1
        bag.flush()
        assert read_with_mcap(path)['topics']['/x']['count'] == 3


def test_bad_times_and_a_closed_bag_raise_and_lose_nothing(tmp_path):
    path = tmp_path / 'bad_time.mcap'
    bag = BagWriter(path)
    channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
    bag.write(channel, cdr.encode_float64(0.0), T0_NS)
    for bad_time in (-1, 1.5, 2**64):
        with pytest.raises(ValueError, match='log_time_ns'):
            bag.write(channel, cdr.encode_float64(1.0), bad_time)
    bag.write(channel, cdr.encode_float64(2.0), T0_NS + 1)
    bag.close()
    bag.flush()
    with pytest.raises(ValueError, match='closed'):
        bag.write(channel, cdr.encode_float64(3.0), T0_NS + 2)
    with open(path, 'rb') as stream:
        messages = [(message.sequence, message.log_time, cdr.decode_float64(message.data))
                    for _, _, message in make_reader(stream).iter_messages()]
    assert messages == [(1, T0_NS, 0.0), (2, T0_NS + 1, 2.0)]


def test_finish_truncated_bag_leaves_complete_files_alone(realistic_bag, tmp_path):
    path, _, _ = realistic_bag
    copy = tmp_path / 'copy.mcap'
    shutil.copyfile(path, copy)
    assert finish_truncated_bag(copy) == 0
    assert copy.read_bytes() == Path(path).read_bytes()
    (tmp_path / 'text.mcap').write_text('not a bag')
    with pytest.raises(ValueError, match='not an MCAP file'):
        finish_truncated_bag(tmp_path / 'text.mcap')


# Records /joint_states and /command at 1 kHz, log time = T0 + tick ms, paced by the
# wall clock, and publishes the last tick it wrote in an 8-byte shared file.
KILLED_WRITER = """
import mmap, struct, sys, time
from eha_ros.recording import cdr
from eha_ros.recording.mcap_writer import BagWriter
path, progress_path, t0 = sys.argv[1], sys.argv[2], int(sys.argv[3])
with open(progress_path, 'r+b') as f:
    progress = mmap.mmap(f.fileno(), 8)
bag = BagWriter(path)
joint_states = bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
command = bag.add_topic('/command', 'std_msgs/msg/Float64')
start = time.monotonic_ns()
tick = 0
while True:
    delay = start + tick * 1000000 - time.monotonic_ns()
    if delay > 0:
        time.sleep(delay / 1e9)
    t = t0 + tick * 1000000
    bag.write(joint_states, cdr.encode_joint_state(
        t // 10**9, t % 10**9, '', ['tab'], [tick * 1e-3], [1.0], [0.0]), t)
    bag.write(command, cdr.encode_float64(tick * 1e-3), t)
    progress[:8] = struct.pack('<q', tick)
    tick += 1
"""


def run_and_kill(path, progress_path, kill_tick):
    """Run KILLED_WRITER until it has written ``kill_tick``, SIGKILL it; return its last tick."""
    last_written, status = killed_writer.run_and_kill(KILLED_WRITER, path, progress_path,
                                                      T0_NS, kill_tick)
    assert status == -signal.SIGKILL
    return last_written


@pytest.mark.parametrize('seed', range(4))
def test_sigkill_leaves_a_complete_file_missing_at_most_one_chunk(tmp_path, seed):
    # Kill points drawn from a seeded generator, so they fall anywhere in a chunk's 0.5 s.
    kill_tick = random.Random(seed).randrange(600, 2400)
    path = tmp_path / 'killed.mcap'
    last_written = run_and_kill(path, tmp_path / 'progress', kill_tick)
    left = path.read_bytes()
    # The file as the killed process left it, no repair: every reader opens it through its
    # summary and index (and the scanning readers reach its footer).
    results = read_everywhere(path)
    assert results['mcap']['reader'] == 'seeking'
    assert results['foxglove']['reader'] == 'foxglove_indexed'
    last_kept = {}
    for name, result in results.items():
        assert result['errors'] == [], name
        assert result['complete'] is True, name
        last_kept[name] = (result['topics']['/joint_states']['last_log_time'] - T0_NS) // TICK_NS
        # Every message up to the last commit is there, on both topics.
        for topic in ('/joint_states', '/command'):
            assert result['topics'][topic]['count'] == last_kept[name] + 1, (name, topic)
            assert result['topics'][topic]['first_log_time'] == T0_NS, (name, topic)
    [kept] = set(last_kept.values())
    # Only the open chunk was lost: less than chunk_seconds = 0.5 s of log time, so at
    # most 500 of the 1 ms ticks.
    assert 0 <= last_written - kept <= 500
    assert summary_of(path).statistics.message_count == 2 * (kept + 1)
    assert finish_truncated_bag(path) == 0
    assert path.read_bytes() == left


def write_two_commits(path):
    """Write a bag committed twice by flush(); return the file's bytes after each commit."""
    with BagWriter(path, chunk_seconds=60, metadata={'eha_ros': {'run': 'torn'}}) as bag:
        command = bag.add_topic('/command', 'std_msgs/msg/Float64')
        joint_states = bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for tick in range(300):
            time_ns = T0_NS + tick * TICK_NS
            sec, nanosec = stamp(time_ns)
            bag.write(command, cdr.encode_float64(tick), time_ns)
            bag.write(joint_states, cdr.encode_joint_state(
                sec, nanosec, '', ['tab'], [angle(tick)], [0.0], [0.0]), time_ns)
        bag.flush()
        first = path.read_bytes()
        # A topic added after the first commit: its schema and channel are in chunk 2.
        fault = bag.add_topic('/fault_active', 'std_msgs/msg/Bool')
        for tick in range(300, 600):
            time_ns = T0_NS + tick * TICK_NS
            bag.write(command, cdr.encode_float64(tick), time_ns)
            bag.write(fault, cdr.encode_bool(tick % 2 == 0), time_ns)
        bag.flush()
        second = path.read_bytes()
    # Closing adds only the final rosbag2 record: the data of both commits stays as it was.
    closed = path.read_bytes()
    assert closed[:data_end(second)] == second[:data_end(second)]
    assert len(closed) > len(second)
    return first, second


def data_end(contents):
    """Return the offset of the data end record, read from the footer."""
    # Footer: opcode (1), length (8), summary_start (8), summary_offset_start (8), crc (4);
    # then the 8-byte magic. The data end record (13 bytes) precedes the summary.
    summary_start = struct.unpack_from('<Q', contents, len(contents) - 8 - 29 + 9)[0]
    return summary_start - 13


def test_finish_truncated_bag_repairs_a_torn_commit(tmp_path):
    first, second = write_two_commits(tmp_path / 'two.mcap')
    for name, (state, messages) in {'first': (first, 600), 'second': (second, 1200)}.items():
        (tmp_path / (name + '.mcap')).write_bytes(state)
        for reader, result in read_everywhere(tmp_path / (name + '.mcap')).items():
            assert result['errors'] == [], (name, reader)
            assert sum(t['count'] for t in result['topics'].values()) == messages, reader
    # The second commit wrote chunk 2, its message indexes and a new tail over the first
    # commit's tail, starting at the first commit's data end record.
    chunk_start = data_end(first)
    assert second[:chunk_start] == first[:chunk_start]
    opcode, length = struct.unpack_from('<BQ', second, chunk_start)
    assert opcode == 0x06
    chunk_end = chunk_start + 9 + length
    indexes_end = data_end(second)
    rng = random.Random(4)
    regions = [
        # Cut inside chunk 2: it is dropped, the file is the first commit's again.
        (chunk_start + 1, chunk_end, first),
        # Cut inside its message indexes: they are rewritten, chunk 2 is kept.
        (chunk_end, indexes_end, second),
        # Cut inside the new tail: all data is there, the tail is written again.
        (indexes_end, len(second), second),
    ]
    torn = tmp_path / 'torn.mcap'
    for low, high, expected in regions:
        for cut in sorted(rng.sample(range(low, high), min(8, high - low))):
            # A short write leaves the new bytes up to the cut over the old tail, or, when
            # the file was cut short, nothing after them.
            for contents in (second[:cut] + first[cut:], second[:cut]):
                torn.write_bytes(contents)
                assert finish_truncated_bag(torn) > 0, cut
                assert torn.read_bytes() == expected, cut


def test_complete_message_count_is_the_statistics_of_a_complete_file_only(
        realistic_bag, tmp_path):
    first, second = write_two_commits(tmp_path / 'two.mcap')
    files = {'realistic': realistic_bag[0], 'two': tmp_path / 'two.mcap'}
    for name, state in {'first': first, 'second': second}.items():
        files[name] = tmp_path / (name + '.mcap')
        files[name].write_bytes(state)
    for name, path in files.items():  # as the mcap library reads the Statistics record
        count = mcap_reader.complete_message_count(path)
        assert count == summary_of(path).statistics.message_count, name
    assert mcap_reader.complete_message_count(files['second']) == 1200
    # Torn (cut inside the second commit's tail), a summary that fails its CRC, no
    # footer, no header, empty: not complete.
    cut = data_end(first) + 100
    damaged = bytearray(second)
    damaged[data_end(second) + 30] ^= 0xFF  # a time in the summary's first chunk index
    for name, contents in {'torn': second[:cut] + first[cut:], 'crc': bytes(damaged),
                           'no footer': second[:-30], 'no header': b'\x00' * len(second),
                           'empty': b''}.items():
        path = tmp_path / 'bad.mcap'
        path.write_bytes(contents)
        assert mcap_reader.complete_message_count(path) is None, name
    # A complete file whose summary has no Statistics record (another writer's).
    footer = len(second) - 8 - 29
    summary_start = struct.unpack_from('<Q', second, footer + 9)[0]
    bare = second[:summary_start] + struct.pack('<BQQQI', 0x02, 20, 0, 0, 0) + second[-8:]
    path.write_bytes(bare)
    assert mcap_reader.complete_message_count(path) is None


# Writes 1000 messages and commits them (a copy of that file is saved beside it), then
# lowers RLIMIT_FSIZE so the commits of the next 1000 and then 100 messages fail as on a full
# disk (a short write, then EFBIG), raises the limit again, writes 100 more and closes.
# The limit falls past the end of the committed file, or inside its tail so that writing
# the tail back fails too. After each commit it prints the outcome and waits for a line.
DISK_FULL_WRITER = """
import errno, os, resource, shutil, signal, sys
from eha_ros.recording import cdr
from eha_ros.recording.mcap_writer import BagWriter
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
path, t0, limit_at = sys.argv[1], int(sys.argv[2]), sys.argv[3]
bag = BagWriter(path, chunk_seconds=60)
channel = bag.add_topic('/x', 'std_msgs/msg/Float64')


def write(first, last):
    for tick in range(first, last):
        bag.write(channel, cdr.encode_float64(tick), t0 + tick * 1000000)


def flush_and_wait():
    try:
        bag.flush()
    except OSError as error:
        print(errno.errorcode[error.errno], error, flush=True)
    else:
        print('committed', flush=True)
    sys.stdin.readline()


write(0, 1000)
bag.flush()
shutil.copyfile(path, path + '.first')
size = os.path.getsize(path)
with open(path, 'rb') as f:
    f.seek(size - 28)  # the footer's summary_start, after the 13-byte data end record
    tail_start = int.from_bytes(f.read(8), 'little') - 13
limits = resource.getrlimit(resource.RLIMIT_FSIZE)
limit = {'past_the_tail': size + 100, 'inside_the_tail': tail_start + 40}[limit_at]
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limits[1]))
write(1000, 2000)
flush_and_wait()
write(2000, 2100)
flush_and_wait()
resource.setrlimit(resource.RLIMIT_FSIZE, limits)
write(2100, 2200)
bag.close()
"""


def read_line(child, timeout_s=60):
    """Return the next line the child prints, waiting at most ``timeout_s``."""
    ready, _, _ = select.select([child.stdout], [], [], timeout_s)
    assert ready, 'the writer printed nothing for %g s' % timeout_s
    return child.stdout.readline()


def float64_values(path):
    """Return the Float64 values of ``path`` in log time order, read through its index."""
    with open(path, 'rb') as stream:
        return [cdr.decode_float64(message.data)
                for _, _, message in make_reader(stream).iter_messages(log_time_order=True)]


def assert_holds_the_first_n(path, count):
    """Assert every reader opens ``path`` through its footer and reads ticks 0..count-1."""
    for name, result in read_everywhere(path).items():
        assert result['errors'] == [], name
        assert result['complete'] is True, name
        assert result['topics']['/x']['count'] == count, name
        assert result['topics']['/x']['first_log_time'] == T0_NS, name
        assert result['topics']['/x']['last_log_time'] == T0_NS + (count - 1) * TICK_NS, name
    assert float64_values(path) == [float(tick) for tick in range(count)]


@pytest.mark.parametrize('limit_at', ['past_the_tail', 'inside_the_tail'])
def test_a_failed_commit_leaves_the_last_file_and_the_next_writes_it(tmp_path, limit_at):
    path = tmp_path / 'full.mcap'
    child = subprocess.Popen(
        [sys.executable, '-c', DISK_FULL_WRITER, str(path), str(T0_NS), limit_at],
        env=killed_writer.writer_env(), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        for _ in range(2):
            outcome = read_line(child)
            assert outcome.split()[0] == 'EFBIG', outcome
            first = (tmp_path / 'full.mcap.first').read_bytes()
            left = path.read_bytes()
            if limit_at == 'past_the_tail':
                # The short write had overwritten the whole tail with chunk data; the file
                # as left is the first commit's again, byte for byte.
                assert 'failed too' not in outcome
                assert left == first
                assert_holds_the_first_n(path, 1000)
                assert finish_truncated_bag(path) == 0
            else:
                # The tail no longer fits under the limit: the error says so, and the file
                # is the first commit's cut after its last record, which scans still read.
                assert 'writing back the tail of the previous commit failed too' in outcome
                assert 'no footer' in outcome
                assert left == first[:data_end(first)]
                for result in (read_with_mcap(path), read_with_foxglove(path)):
                    assert result['errors'] == []
                    assert result['complete'] is False
                    assert result['topics']['/x']['count'] == 1000
            child.stdin.write('\n')
            child.stdin.flush()
        child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 0
    # The two failed commits' chunks, then the last one, were written once the limit rose.
    assert_holds_the_first_n(path, 2200)
    assert len(summary_of(path).chunk_indexes) == 4


def test_a_full_filesystem_leaves_the_last_commit_and_freed_space_takes_the_rest(
        small_filesystem):
    directory = small_filesystem('256k')
    ballast = directory / 'ballast'
    ballast.write_bytes(bytes(96 * 1024))
    path = directory / 'full.mcap'
    bag = BagWriter(path, chunk_seconds=3600)
    try:
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
        committed, tick = 0, 0
        # Commits of 2000 messages each until the filesystem is full.
        while True:
            for tick in range(committed, committed + 2000):
                bag.write(channel, cdr.encode_float64(tick), T0_NS + tick * TICK_NS)
            try:
                bag.flush()
            except OSError as error:
                assert error.errno == errno.ENOSPC
                break
            committed = tick + 1
            last_commit = path.read_bytes()
            assert committed < 10**6, 'the filesystem never filled'
        assert committed > 0
        # The file as left is the last successful commit's, in every reader.
        assert path.read_bytes() == last_commit
        assert_holds_the_first_n(path, committed)
        # Still full: the next commit fails too and leaves the same file.
        written = tick + 1
        with pytest.raises(OSError) as raised:
            bag.flush()
        assert raised.value.errno == errno.ENOSPC
        assert path.read_bytes() == last_commit
        ballast.unlink()
        # The close writes the failed commit's messages, 100 more and a new tail: about one
        # commit's growth. Freed tmpfs blocks are returned at unlink, but the test checks
        # that rather than assuming it, so a close that still fails is the writer's fault.
        needed = 2 * len(last_commit) * 2000 // committed
        wait_until(lambda: free_bytes(directory) >= needed, 5.0,
                   f'{needed} bytes free after removing the ballast')
        for tick in range(written, written + 100):
            bag.write(channel, cdr.encode_float64(tick), T0_NS + tick * TICK_NS)
    finally:
        bag.close()
    assert_holds_the_first_n(path, written + 100)


def free_bytes(directory):
    """Return the bytes an unprivileged writer may still write in ``directory``'s fs."""
    stats = os.statvfs(directory)
    return stats.f_bavail * stats.f_frsize


def wait_until(condition, timeout_s, what):
    """Poll ``condition`` until it holds; fail naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f'timed out after {timeout_s} s waiting for {what}'
        time.sleep(0.01)


def test_a_failed_close_keeps_the_bag_open_and_a_new_close_writes_everything(
        small_filesystem):
    directory = small_filesystem('256k')
    ballast = directory / 'ballast'
    path = directory / 'close.mcap'
    bag = BagWriter(path, chunk_seconds=3600)
    channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
    bag.flush()
    assert bag.committed_size == os.path.getsize(path)
    last_commit = path.read_bytes()
    with open(ballast, 'wb', buffering=0) as stream:  # fill the filesystem
        with pytest.raises(OSError) as raised:
            while True:
                stream.write(bytes(4096))
    assert raised.value.errno == errno.ENOSPC
    for tick in range(5000):
        bag.write(channel, cdr.encode_float64(tick), T0_NS + tick * TICK_NS)
    with pytest.raises(OSError) as raised:
        bag.close()
    assert raised.value.errno == errno.ENOSPC
    assert path.read_bytes() == last_commit
    ballast.unlink()
    wait_until(lambda: free_bytes(directory) >= 150_000, 5.0, 'the ballast freed')
    bag.close()
    assert_holds_the_first_n(path, 5000)
    with pytest.raises(BagOpenError) as raised:
        BagWriter(path, overwrite=False)
    assert raised.value.errno == errno.EEXIST
    assert_holds_the_first_n(path, 5000)


def test_message_indexes_are_needed_by_rosbags_and_foxglove(tmp_path, monkeypatch):
    # Why every chunk keeps its message indexes (7.7 of the 13.2 MB of a minute at 1 kHz):
    # the MCAP specification allows chunk indexes without them, but two readers fail.
    indexes = mcap_writer._message_indexes
    monkeypatch.setattr(mcap_writer, '_message_indexes',
                        lambda pairs: (b'', {}, indexes(pairs)[2]))
    path = tmp_path / 'no_message_indexes.mcap'
    with BagWriter(path) as bag:
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
        for tick in range(1000):
            bag.write(channel, cdr.encode_float64(tick), T0_NS + tick * TICK_NS)
    assert read_with_mcap(path)['topics']['/x']['count'] == 1000
    assert read_with_rosbags(path)['topics']['/x']['count'] == 0
    assert read_with_foxglove(path)['errors'] == [
        'indexed reader: Encountered a chunk index without message indexes and non-zero '
        'start and end times']
