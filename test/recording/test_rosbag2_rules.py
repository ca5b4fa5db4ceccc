"""The rosbag2 reader rules of test/rosbag2_rules.py: strict where rosbag2 is strict.

The rules must accept what rosbag2 Jazzy itself writes and refuse what its decoder
refuses; only then does a file of ours passing them say that ``ros2 bag`` opens it.
"""

from eha_ros.recording.ros_types import offered_qos_profiles_yaml, type_description_hash
from eha_ros.recording.rosbag2_metadata import bag_metadata_yaml, BagTopic, ROOT_KEY
from mcap.writer import Writer
import pytest
from rosbag2_rules import check_file, decode_bag_metadata, decode_qos_vector, Rosbag2RuleError

# What rosbag2 Jazzy's MCAPStorage::update_metadata writes: YAML::Dump of
# convert<BagMetadata>::encode (version 9: QoS as a sequence of maps with rmw's names).
ROSBAG2_JAZZY = """version: 9
storage_identifier: mcap
duration:
  nanoseconds: 4531096768
starting_time:
  nanoseconds_since_epoch: 1585866235112411371
message_count: 20
topics_with_message_count:
  - topic_metadata:
      name: /topic
      type: std_msgs/msg/String
      serialization_format: cdr
      offered_qos_profiles:
        - history: keep_last
          depth: 10
          reliability: reliable
          durability: volatile
          deadline:
            sec: 9223372036
            nsec: 854775807
          lifespan:
            sec: 9223372036
            nsec: 854775807
          liveliness: automatic
          liveliness_lease_duration:
            sec: 9223372036
            nsec: 854775807
          avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_{hash}
    message_count: 20
compression_format: ""
compression_mode: ""
relative_file_paths:
  - talker_0.mcap
files:
  - path: talker_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1585866235112411371
    duration:
      nanoseconds: 4531096768
    message_count: 20
custom_data: ~
ros_distro: jazzy
""".replace('{hash}', 'df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18')

# A version 8 channel QoS (integers), as rosbag2 Humble and Iron wrote it.
QOS_V8 = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n'
          '    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n'
          '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
          '  avoid_ros_namespace_conventions: false')


def test_what_rosbag2_jazzy_writes_decodes_field_by_field():
    metadata = decode_bag_metadata(ROSBAG2_JAZZY)
    assert metadata['version'] == 9
    assert metadata['message_count'] == 20
    assert metadata['custom_data'] == {}
    topic = metadata['topics_with_message_count'][0]['topic_metadata']
    assert topic['offered_qos_profiles'][0]['history'] == 'keep_last'
    assert topic['offered_qos_profiles'][0]['depth'] == 10
    assert metadata['files'][0]['path'] == 'talker_0.mcap'
    # the same document as a metadata.yaml file, under its root key
    wrapped = 'rosbag2_bagfile_information:\n' + ''.join(
        '  ' + line + '\n' for line in ROSBAG2_JAZZY.splitlines())
    assert decode_bag_metadata(wrapped, 'rosbag2_bagfile_information') == metadata


def test_the_metadata_yaml_layout_is_refused_as_serialized_metadata():
    # The layout of a metadata.yaml file, where the MCAP plugin decodes the root.
    wrapped = 'rosbag2_bagfile_information:\n  version: 9\n'
    with pytest.raises(Rosbag2RuleError, match=r'root\.version: missing'):
        decode_bag_metadata(wrapped)


@pytest.mark.parametrize('key', [
    'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
    'topics_with_message_count', 'relative_file_paths', 'compression_format',
    'compression_mode', 'files', 'custom_data', 'ros_distro'])
def test_every_key_of_version_9_is_required(key):
    lines = ROSBAG2_JAZZY.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(key + ':'))
    end = next((i for i in range(start + 1, len(lines)) if not lines[i].startswith(' ')),
               len(lines))
    text = '\n'.join(lines[:start] + lines[end:]) + '\n'
    with pytest.raises(Rosbag2RuleError, match=key):
        decode_bag_metadata(text)


@pytest.mark.parametrize('before, after, rule', [
    ('message_count: 20', 'message_count: -20', 'uint64_t'),
    ('message_count: 20', 'message_count: 20.0', 'uint64_t'),
    ('version: 9', 'version: nine', 'int'),
    ('custom_data: ~', 'custom_data:\n  eha_ros:\n    node: /eha', 'scalar'),
    ('custom_data: ~', 'custom_data: [a, b]', 'map'),
    ('  - talker_0.mcap', '  - [talker_0.mcap]', 'scalar'),
    ('- history: keep_last', '- history: keep_most', 'rmw history'),
    ('          avoid_ros_namespace_conventions: false',
     '          avoid_ros_namespace_conventions: maybe', 'bool'),
])
def test_a_value_of_the_wrong_type_is_refused(before, after, rule):
    assert before in ROSBAG2_JAZZY
    with pytest.raises(Rosbag2RuleError, match=rule):
        decode_bag_metadata(ROSBAG2_JAZZY.replace(before, after))


def test_channel_qos_decodes_in_both_formats():
    assert decode_qos_vector(QOS_V8, 9)[0]['format'] == 8
    assert decode_qos_vector('', 9) == []
    v9 = decode_qos_vector(
        '- history: keep_last\n  depth: 10\n  reliability: best_effort\n'
        '  durability: volatile\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n'
        '    sec: 0\n    nsec: 0\n  liveliness: automatic\n  liveliness_lease_duration:\n'
        '    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false', 9)
    assert v9[0]['reliability'] == 'best_effort' and v9[0]['format'] == 9


def _write_mcap(path, *, statistics=True, serialized_metadata=ROSBAG2_JAZZY):
    with open(path, 'wb') as stream:
        writer = Writer(stream, use_statistics=statistics)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
        channel = writer.register_channel('/topic', 'cdr', schema,
                                          {'offered_qos_profiles': QOS_V8})
        writer.add_message(channel, 1, b'\x00\x01\x00\x00\x01\x00\x00\x00\x00', 1)
        writer.add_metadata('rosbag2', {'serialized_metadata': serialized_metadata})
        writer.finish()


def test_a_file_as_rosbag2_writes_it_opens(tmp_path):
    path = tmp_path / 'talker_0.mcap'
    _write_mcap(path)
    opened = check_file(path)
    assert opened['metadata'][0]['ros_distro'] == 'jazzy'
    assert opened['statistics'].message_count == 1
    assert opened['qos']['/topic'][0]['history'] == 3


def test_a_file_without_statistics_or_with_the_wrapped_layout_is_refused(tmp_path):
    path = tmp_path / 'a.mcap'
    _write_mcap(path, statistics=False)
    with pytest.raises(Rosbag2RuleError, match='Statistics'):
        check_file(path)
    _write_mcap(path, serialized_metadata='rosbag2_bagfile_information:\n  version: 9\n')
    with pytest.raises(Rosbag2RuleError, match='version'):
        check_file(path)


def test_our_bag_information_decodes_with_the_rules_in_both_places():
    topic = BagTopic('/eha/joint_states', 'sensor_msgs/msg/JointState',
                     offered_qos_profiles_yaml('reliable'),
                     type_description_hash('sensor_msgs/msg/JointState'), message_count=7)
    files = [{'path': 'run_0.mcap', 'starting_time_ns': 5, 'duration_ns': 10,
              'message_count': 4},
             {'path': 'run_1.mcap', 'starting_time_ns': 15, 'duration_ns': 20,
              'message_count': 3}]
    custom = {'eha_ros': '{"node": "/eha", "rate_hz": 1000.0}'}
    for root_key in (None, ROOT_KEY):
        metadata = decode_bag_metadata(
            bag_metadata_yaml(files=files, topics=[topic], custom_data=custom,
                              root_key=root_key), root_key)
        assert metadata['version'] == 9 and metadata['ros_distro'] == 'jazzy'
        assert (metadata['starting_time'], metadata['duration']) == (5, 30)
        assert metadata['message_count'] == 7
        assert metadata['relative_file_paths'] == ['run_0.mcap', 'run_1.mcap']
        assert metadata['custom_data'] == custom
        decoded_topic = metadata['topics_with_message_count'][0]
        assert decoded_topic['message_count'] == 7
        assert decoded_topic['topic_metadata']['offered_qos_profiles'] == decode_qos_vector(
            topic.offered_qos_profiles, 9)
    with pytest.raises(TypeError, match='custom_data'):
        bag_metadata_yaml(files=files, topics=[], custom_data={'eha_ros': {'node': '/eha'}})
