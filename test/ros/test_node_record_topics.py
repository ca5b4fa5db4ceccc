"""``record_topics``: other nodes' topics recorded into the node's own bag, as they came.

A real ``eha_node`` records a real publisher's messages; independent readers (``mcap``,
``rosbags``, Foxglove's) read them back byte for byte, ``metadata.yaml`` is decoded with
rosbag2's rules, the actuators still replay bit for bit and the report lists the extras.
A burst sent while the node is stopped is counted recorded or lost, message for message.
Bad values are refused at start-up with exit 2 and the reason.
"""

import os
import signal

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.recording.bag_directory import bag_parts
from eha_ros.recording.run_file import read_run
from mcap.reader import make_reader
from mcap_readers import read_with_all_readers
import pytest
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from ros_helpers import diagnostic_values, NodeProcess, RosProbe, run_bag_in, run_module
from rosbag2_rules import check_bag_directory
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

IMU = '/probe/imu'
STATUS = '/probe/status'
# The status's type as pkg/Type: the node takes it as pkg/msg/Type.
RECORD_TOPICS = (f'record_topics:=["{IMU}:sensor_msgs/msg/Imu", '
                 f'"{STATUS}:std_msgs/Float64MultiArray"]')


def imu(k):
    """Return the ``k``-th Imu sent: every field a value of its own."""
    message = Imu()
    message.header.stamp.sec, message.header.stamp.nanosec = 7, 1000 * k
    message.header.frame_id = 'base_link'
    message.orientation.x, message.orientation.w = 1e-3 * k, 1.0 - 1e-6 * k
    message.angular_velocity.y = -0.5 * k
    message.linear_acceleration.z = 9.81 + k
    message.orientation_covariance[4] = float(k)
    return message


def status(k):
    message = Float64MultiArray()
    message.layout.dim = [MultiArrayDimension(label='a,b', size=2, stride=2)]
    message.data = [float(k), -2.0 * k]
    return message


def raw_messages(path, topic):
    """Return ``[(log time, publish time, bytes)]`` of ``topic`` over the run's parts."""
    found = []
    for part in bag_parts(path):
        with open(part, 'rb') as stream:
            for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
                if channel.topic == topic:
                    found.append((message.log_time, message.publish_time, message.data))
    return found


def test_a_publishers_messages_are_in_the_bag_exactly_and_replay_lists_them(tmp_path):
    sent_imu, sent_status = [imu(k) for k in range(300)], [status(k) for k in range(40)]
    with NodeProcess('--params-file', 'config/eha.yaml', '-p', f'record_dir:={tmp_path}',
                     '-p', RECORD_TOPICS) as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        # What another subscriber receives, as bytes: the wire bytes the node records.
        wire = {IMU: probe.collect(Imu, IMU, qos=1000, raw=True),
                STATUS: probe.collect(Float64MultiArray, STATUS, qos=1000, raw=True)}
        imu_out = probe.publisher(Imu, IMU, qos=1000)
        status_out = probe.publisher(Float64MultiArray, STATUS, qos=1000)
        command = probe.publisher(Float64, 'command')
        probe.wait_for(lambda: len(states) > 50, 20.0, 'joint_states')
        command.publish(Float64(data=0.1))
        for k, message in enumerate(sent_imu):
            imu_out.publish(message)
            if k < len(sent_status):
                status_out.publish(sent_status[k])
        for publisher in (imu_out, status_out, command):
            assert publisher.wait_for_all_acked(Duration(seconds=20))
        probe.wait_for(lambda: len(states) > 300 and len(wire[IMU]) == len(sent_imu)
                       and len(wire[STATUS]) == len(sent_status), 20.0,
                       'more joint_states, and every message at the probe')
        assert node.stop(signal.SIGINT) == 0, node.output()
    path = run_bag_in(tmp_path)
    # Byte for byte, in order, as the wire carried them (the padding bytes included: the
    # serializer leaves them as it finds them), each the message sent; log and publish
    # times are the node's receive times on its clock.
    for topic, sent, kind in ((IMU, sent_imu, Imu), (STATUS, sent_status, Float64MultiArray)):
        recorded = raw_messages(path, topic)
        assert [data for _, _, data in recorded] == wire[topic]
        assert [deserialize_message(data, kind) for _, _, data in recorded] == sent
        assert all(publish <= log for log, publish, _ in recorded)
        assert [log for log, _, _ in recorded] == sorted(log for log, _, _ in recorded)
    # Every reader decodes every message of the file, the extras included.
    for part in bag_parts(path):
        for name, result in read_with_all_readers(part).items():
            assert result['errors'] == [] and result['complete'], (part, name)
            assert result['topics'][IMU]['count'] == len(sent_imu), name
            assert result['topics'][STATUS]['count'] == len(sent_status), name
            first = result['topics'][IMU]['first']
            assert first['linear_acceleration']['z'] == 9.81, name
            assert first['header']['frame_id'] == 'base_link', name
    # metadata.yaml, as rosbag2's SequentialReader decodes it: the extras with their counts.
    metadata = check_bag_directory(path)['metadata']
    counts = {entry['topic_metadata']['name']: (entry['topic_metadata']['type'],
                                                entry['message_count'])
              for entry in metadata['topics_with_message_count']}
    assert counts[IMU] == ('sensor_msgs/msg/Imu', len(sent_imu))
    assert counts[STATUS] == ('std_msgs/msg/Float64MultiArray', len(sent_status))
    assert metadata['message_count'] == sum(count for _, count in counts.values())
    run = read_run(path)
    assert run.info.record_topics == [{'topic': IMU, 'type': 'sensor_msgs/msg/Imu'},
                                      {'topic': STATUS, 'type': 'std_msgs/msg/Float64MultiArray'}]
    assert run.record_topics == {IMU: len(sent_imu), STATUS: len(sent_status)}
    assert run.record_topic_losses == {} and run.input_losses == {}
    assert len(run.inputs['command'].data) == 1  # the extras are no inputs
    replayed = run_module('eha_ros.cli.replay', path, timeout_s=120)
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    assert 'the run is reproduced' in replayed.stdout
    assert (f'recorded extras (messages; not actuator inputs, not replayed): {IMU} '
            f'(sensor_msgs/msg/Imu) {len(sent_imu)}, {STATUS} '
            f'(std_msgs/msg/Float64MultiArray) {len(sent_status)}; lost: none'
            ) in replayed.stdout


def logging_values(diagnostics):
    for array in reversed(diagnostics):
        try:
            return diagnostic_values(array, ': logging')
        except KeyError:
            continue
    return None, '', {}


def test_a_burst_while_the_node_is_stopped_is_counted_recorded_or_lost(tmp_path):
    """The sender keeps its last 10: what the stopped node never acknowledged is lost there.

    The middleware reports it lost to the node, which counts it on /diagnostics and in
    the run file: recorded + lost is every message sent.
    """
    sent = 3000
    with NodeProcess('--params-file', 'config/eha.yaml', '-p', f'record_dir:={tmp_path}',
                     '-p', RECORD_TOPICS) as node, RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        imu_out = probe.publisher(Imu, IMU, qos=QoSProfile(depth=10))
        imu_out.publish(imu(0))  # matched and acknowledged: the burst follows the match
        assert imu_out.wait_for_all_acked(Duration(seconds=10))
        node.process.send_signal(signal.SIGSTOP)
        try:
            for k in range(1, sent):
                imu_out.publish(imu(k))
        finally:
            node.process.send_signal(signal.SIGCONT)
        assert imu_out.wait_for_all_acked(Duration(seconds=20))

        def counted():
            _, _, values = logging_values(diagnostics)
            lost = values.get('record_topics_lost', 'none')
            return lost != 'none' and lost.startswith(f'{IMU}/lost ')

        probe.wait_for(counted, 30.0, 'the node counting the lost messages on /diagnostics')
        level, message, values = logging_values(diagnostics)
        assert level == 1 and 'recorded topics lost' in message, message
        assert node.stop(signal.SIGINT) == 0, node.output()
        assert 'lost on the way (recorded topic)' in node.output()
    run = read_run(run_bag_in(tmp_path))
    lost = run.record_topic_losses[f'{IMU}/lost']
    assert lost > 0 and run.record_topics[IMU] + lost == sent
    assert deserialize_message(raw_messages(run.path, IMU)[0][2], Imu) == imu(0)


def test_a_publisher_of_the_wrong_type_on_a_recorded_topic_is_reported(tmp_path):
    # Its messages never reach the node's subscription: the graph look says why.
    with NodeProcess('-p', f'record_dir:={tmp_path}', '-p', RECORD_TOPICS) as node, \
            RosProbe() as probe, RosProbe('float_sender') as sender:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        sender.node.create_publisher(Float64, IMU, 10)
        expected = f'{IMU} from /float_sender (std_msgs/msg/Float64, not sensor_msgs/msg/Imu)'

        def reported():
            return bool(diagnostics) and diagnostic_values(
                diagnostics[-1], ': inputs')[2]['wrong_type_publishers'] == expected

        probe.wait_for(reported, 30.0, 'the wrong type reported')
        assert node.stop(signal.SIGINT) == 0, node.output()
        assert ('publishers of the wrong message type on the inputs or recorded topics '
                '(none of their messages arrives): ' + expected) in node.output()


@pytest.mark.parametrize('value, reason', [
    ('["/aircraft/imu"]', "'/aircraft/imu' is not TOPIC:TYPE"),
    ('["aircraft/imu:sensor_msgs/msg/Imu"]', "topic 'aircraft/imu' is not absolute"),
    ('["/air craft:sensor_msgs/msg/Imu"]', "topic '/air craft' is not a ROS topic name"),
    ('["/a:sensor_msgs/msg/Imux"]', '/a: unknown message type sensor_msgs/msg/Imux'),
    ('["/a:Imu"]', "/a: message type 'Imu' is not of the form 'pkg/msg/Type'"),
    ('["/a:std_msgs/Float64", "/a:sensor_msgs/msg/Imu"]', 'topic /a is listed twice'),
    ('["/diagnostics:diagnostic_msgs/msg/DiagnosticArray"]',
     'topic /diagnostics is one the node records itself'),
    ('["/joint_commands:sensor_msgs/msg/JointState"]',
     'topic /joint_commands is one the node records itself'),
])
def test_a_bad_record_topics_value_is_refused_at_start_up(tmp_path, value, reason):
    with NodeProcess('-p', f'record_dir:={tmp_path}', '-p', f'record_topics:={value}') as node:
        assert node.wait(60.0) == 2, node.output()
        output = node.output()
    assert ('eha_node: invalid start-up parameter: parameter record_topics: must be absolute '
            'TOPIC:TYPE entries of installed message types') in output
    assert reason in output and 'Traceback' not in output
    assert os.listdir(tmp_path) == []
