"""eha_ros.mcap_bag: files that mcap, rosbags and Foxglove's readers all decode."""

import errno
import math
import mmap
import os
from pathlib import Path
import shutil
import signal
import struct
import subprocess
import sys
import time

from eha_ros import cdr
from eha_ros.mcap_bag import (
    BagOpenError, BagWriter, finish_truncated_bag, message_definition,
    MessageDefinitionNotFoundError, type_description_hash)
from mcap.reader import make_reader
from mcap_readers import read_with_all_readers, read_with_foxglove, read_with_mcap
import pytest
import rclpy
from rclpy.node import Node
import yaml

REPO = Path(__file__).resolve().parent.parent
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
    return path, expected, read_with_all_readers(path)


@pytest.mark.parametrize('reader', ['mcap', 'rosbags', 'foxglove'])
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


def test_open_bag_is_flushed_after_chunk_seconds_of_log_time(tmp_path):
    path = tmp_path / 'log_time.mcap'
    with BagWriter(path, chunk_seconds=0.5) as bag:
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
        for tick in range(1200):
            bag.write(channel, cdr.encode_float64(tick), T0_NS + tick * TICK_NS)
        on_disk = read_with_mcap(path)
        assert on_disk['complete'] is False
        # Two chunks of 0.5 s were closed; the last 0.2 s is still in memory.
        assert on_disk['topics']['/x']['count'] == 1000


def test_open_bag_is_flushed_after_chunk_seconds_of_wall_time(tmp_path):
    path = tmp_path / 'wall_time.mcap'
    with BagWriter(path, chunk_seconds=0.2) as bag:
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
        bag.write(channel, cdr.encode_float64(0.0), T0_NS)
        assert '/x' not in read_with_mcap(path)['topics']
        time.sleep(0.25)
        # Log time stands still (a paused simulation clock); wall time forces the flush
        # of the chunk before this message starts the next one.
        bag.write(channel, cdr.encode_float64(1.0), T0_NS)
        assert read_with_mcap(path)['topics']['/x']['count'] == 1
        bag.write(channel, cdr.encode_float64(2.0), T0_NS)
        assert read_with_mcap(path)['topics']['/x']['count'] == 1
        bag.flush()
        assert read_with_mcap(path)['topics']['/x']['count'] == 3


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
from eha_ros import cdr
from eha_ros.mcap_bag import BagWriter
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


def test_sigkill_loses_at_most_the_last_chunk(tmp_path):
    path = tmp_path / 'killed.mcap'
    progress_path = tmp_path / 'progress'
    progress_path.write_bytes(struct.pack('<q', -1))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    child = subprocess.Popen(
        [sys.executable, '-c', KILLED_WRITER, str(path), str(progress_path), str(T0_NS)],
        env=env)
    with open(progress_path, 'r+b') as f:
        progress = mmap.mmap(f.fileno(), 8)
    try:
        deadline = time.monotonic() + 60
        while struct.unpack('<q', progress[:8])[0] < 2750:
            assert child.poll() is None, 'the writer exited early'
            assert time.monotonic() < deadline, 'the writer is not progressing'
            time.sleep(0.01)
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
        last_written = struct.unpack('<q', progress[:8])[0]
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        progress.close()
    assert child.returncode == -signal.SIGKILL

    # Readers that scan the data section read the file as the killed process left it.
    direct = {'mcap': read_with_mcap(path), 'foxglove': read_with_foxglove(path)}
    assert direct['foxglove']['reader'] == 'foxglove_stream'
    # The footer-needing readers read it once finish_truncated_bag() has closed it.
    finished = tmp_path / 'finished.mcap'
    shutil.copyfile(path, finished)
    finish_truncated_bag(finished)
    results = dict(read_with_all_readers(finished), **{
        'direct_' + name: result for name, result in direct.items()})
    for name, result in results.items():
        assert result['errors'] == [], name
        assert result['complete'] is not name.startswith('direct_'), name
        last_kept = (result['topics']['/joint_states']['last_log_time'] - T0_NS) // TICK_NS
        # Every message up to the last flushed one is there, on both topics.
        for topic in ('/joint_states', '/command'):
            assert result['topics'][topic]['count'] == last_kept + 1, (name, topic)
        loss_ms = last_written - last_kept
        # Log-time chunking bounds the loss: at most 0.5 s of ticks were still in memory.
        assert 0 <= loss_ms <= 500, (name, loss_ms)
        assert last_kept >= 1500, name
