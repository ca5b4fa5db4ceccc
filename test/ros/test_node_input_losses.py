"""No input is lost silently: oversized messages, losses on the way, messages left unread.

Each input message a node receives is applied (or rejected, counted), refused unread on
its size (counted ``oversized``), reported lost by the middleware (counted ``lost``) or
left queued at shutdown (recorded after the last step, counted ``unread_at_shutdown``):
the tests send known numbers of messages to a real ``eha_node`` over DDS and check that
the counts add up to what was sent, on ``/diagnostics`` and in the run file.
"""

import pathlib
import signal

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.model.actuators import Actuators
from eha_ros.recording.input_messages import input_topics, max_payload_size
from eha_ros.recording.run_file import read_run
from eha_ros.ros.node import TAKE_LIMIT
from mcap_readers import read_with_all_readers
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from ros_helpers import (clock_locked, diagnostic_values, NodeProcess, RosProbe, run_bag_in,
                         wait_until)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

SIM_T0_NS = 5 * 10 ** 9


def inputs_of(diagnostics):
    """Return the latest ``<node>: inputs`` values, or {} before the first report."""
    if not diagnostics:
        return {}
    return diagnostic_values(diagnostics[-1], ': inputs')[2]


def count(values, key):
    return int(values.get(key, 0))


def test_oversized_messages_are_refused_unread_counted_and_the_next_input_applies(tmp_path):
    limit = {topic.role: max_payload_size(topic, 1) for topic in input_topics(Actuators(['eha']))}
    with NodeProcess('--params-file', 'config/eha.yaml',
                     '-p', f'record_dir:={tmp_path}') as node, RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        states = probe.collect(JointState, 'joint_states')
        commands = probe.publisher(Float64MultiArray, 'commands')
        joint_commands = probe.publisher(JointState, 'joint_commands')
        command = probe.publisher(Float64, 'command')
        big = Float64MultiArray(data=[0.1] * 200_000)  # 1.6 MB, for one actuator
        many = JointState(name=['eha'] * 10_000, position=[0.1] * 10_000)
        commands.publish(big)
        joint_commands.publish(many)
        for publisher in (commands, joint_commands):
            assert publisher.wait_for_all_acked(Duration(seconds=20))
        command.publish(Float64(data=0.05))
        assert command.wait_for_all_acked(Duration(seconds=10))
        probe.wait_for(lambda: count(inputs_of(diagnostics), 'oversized') == 2
                       and count(inputs_of(diagnostics), 'commands') == 1, 20.0,
                       'the node counting two oversized messages and one command')
        values = inputs_of(diagnostics)
        probe.wait_for(lambda: states and abs(states[-1].position[0] - 0.05) < 0.003, 10.0,
                       'the next command taking effect')
        assert count(values, 'commands_rejected') == 0 and count(values, 'malformed') == 0
        assert node.stop(signal.SIGINT) == 0, node.output()
        output = node.output()
    # One line a second at most: the first refusal is logged, with the topic's bound.
    sizes = {'/commands': (len(big.data) * 8 + 20, limit['commands']),
             '/joint_commands': (None, limit['joint_commands'])}
    logged = [name for name in sizes if f'{name}: a message of ' in output]
    assert logged, output
    size, bound = sizes[logged[0]]
    assert f'takes at most {bound} bytes there' in output
    if size is not None:
        assert f'a message of {size} bytes refused unread' in output
    assert 'Traceback' not in output
    run = read_run(run_bag_in(tmp_path))
    assert run.inputs['commands'].data == [] and run.inputs['joint_commands'].data == []
    assert len(run.inputs['command'].data) == 1


def test_every_message_of_a_burst_is_applied_or_counted_lost(tmp_path):
    """A burst larger than the queue while the node is not stepping: nothing vanishes.

    A sim-time node takes its inputs only at a /clock tick, so a burst sent before the
    clock starts queues. The sender keeps the last 10 messages only (KEEP_LAST 10), so
    what the node's queue cannot hold is lost at the sender, and the middleware reports
    it: every message sent is then counted either applied or lost.
    """
    sent = 12_000  # more than the middleware's queue limit of 5000 samples
    with NodeProcess('--params-file', 'config/eha.yaml', '-p', 'use_sim_time:=true',
                     '-p', f'record_dir:={tmp_path}') as node, RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        clock = probe.publisher(Clock, '/clock')
        command = probe.publisher(Float64, 'command', qos=QoSProfile(depth=10))
        # One message acknowledged first: the node's queue has matched the sender, so no
        # message of the burst goes before the match (a late joiner misses those unseen).
        command.publish(Float64(data=0.0))
        assert command.wait_for_all_acked(Duration(seconds=10))
        for i in range(sent):
            command.publish(Float64(data=1e-6 * i))
        command.wait_for_all_acked(Duration(seconds=20))  # what remains is acknowledged
        now = SIM_T0_NS

        def tick():
            nonlocal now
            now += 10 ** 6
            message = Clock()
            message.clock.sec, message.clock.nanosec = divmod(now, 10 ** 9)
            clock.publish(message)
            probe.spin(0.01)

        def all_counted():
            values = inputs_of(diagnostics)
            return count(values, 'commands') + count(values, 'lost') == sent + 1

        wait_until(lambda: any(clock_locked(a, '/eha') for a in diagnostics), 20.0, tick,
                   'the node to take /clock')
        wait_until(all_counted, 60.0, tick, 'every message applied or counted lost')
        values = inputs_of(diagnostics)
        assert count(values, 'lost') > 0, values  # the burst did overflow the queue
        assert count(values, 'commands') > 1
        assert node.stop(signal.SIGINT) == 0, node.output()
        assert 'lost on the way' in node.output()
    run = read_run(run_bag_in(tmp_path))
    assert len(run.inputs['command'].data) == count(values, 'commands')


def test_messages_queued_at_shutdown_are_recorded_and_counted_not_applied(tmp_path):
    """A sim-time node whose clock never starts takes nothing: SIGINT records them all."""
    queued = 40
    with NodeProcess('--params-file', 'config/eha.yaml', '-p', 'use_sim_time:=true',
                     '-p', f'record_dir:={tmp_path}') as node, RosProbe() as probe:
        command = probe.publisher(Float64, 'command', qos=queued)  # it keeps them all
        for i in range(queued):
            command.publish(Float64(data=0.001 * i))
        assert command.wait_for_all_acked(Duration(seconds=10))
        assert node.stop(signal.SIGINT) == 0, node.output()
        output = node.output()
    assert f'{queued} message(s) received after the last step, recorded, not applied' \
        in output, output
    assert queued < TAKE_LIMIT
    path = run_bag_in(tmp_path)
    run = read_run(path)
    assert run.inputs['command'].data == [] and not run.input_losses  # they act on no step
    counts = {}  # yet every reader finds each of them
    for part in sorted(pathlib.Path(path).glob('*.mcap')):
        for name, result in read_with_all_readers(part).items():
            topic = result['topics'].get('/command', {'count': 0})
            counts[name] = counts.get(name, 0) + topic['count']
    assert counts == dict.fromkeys(('mcap', 'rosbags', 'foxglove'), queued)
