"""What the node tells about its surroundings: the graph look, bad names, refused sets.

One two-actuator node (``aileron``, ``rudder``) serves every case, each of which leaves it
as it found it: a publisher of the wrong message type on ``joint_commands`` and a second
node named ``/eha`` are reported on ``/diagnostics`` (inputs WARN) and logged (WARN) by
name; an unknown actuator name in ``joint_commands`` or ``joint_loads`` is warned about
with the actuator it likely means; a refused parameter set is logged with its reason,
whoever refused it (the node's rules, or rclpy's read-only check).
"""

import re

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from ros_helpers import diagnostic_values, NodeProcess, RosProbe, wait_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

NAMES = ('aileron', 'rudder')
WARN = 1
STARTUP_S = 30.0


def warnings(process, text):
    """Return the node's WARN log lines (rclpy's console format) that contain ``text``."""
    return [line for line in process.output().splitlines()
            if re.match(r'\[WARN\] \[[0-9.]+\] \[eha\]: ', line) and text in line]


def start_node():
    return NodeProcess('-p', f'actuators:=[{", ".join(NAMES)}]')


@pytest.fixture(scope='module')
def eha():
    """Return ``(node, probe, diagnostics)``: one running node, a probe, its /diagnostics."""
    with start_node() as node, RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        probe.wait_for(lambda: diagnostics, STARTUP_S, 'the node running')
        yield node, probe, diagnostics
        assert node.process.poll() is None, node.output()


def wait_inputs(probe, diagnostics, condition, what, timeout_s=20.0):
    """Wait for an inputs status (level, message, values) meeting ``condition``; return it."""
    def met():
        return bool(diagnostics) and condition(*diagnostic_values(diagnostics[-1], ': inputs'))
    probe.wait_for(met, timeout_s, what)
    return diagnostic_values(diagnostics[-1], ': inputs')


def test_a_publisher_of_the_wrong_type_is_reported_by_topic_type_and_node(eha):
    node, probe, diagnostics = eha
    # Its own participant: a Float64 and the probe's JointState on one topic name would
    # not share one.
    with RosProbe('float_sender') as sender:
        sender.node.create_publisher(Float64, 'joint_commands', 10)
        expected = ('/joint_commands from /float_sender '
                    '(std_msgs/msg/Float64, not sensor_msgs/msg/JointState)')
        level, message, values = wait_inputs(
            probe, diagnostics, lambda level, message, values:
            values['wrong_type_publishers'] == expected, 'the wrong type reported')
        assert level == WARN and '1 publisher(s) of the wrong message type' in message
        assert values['unmatched_publishers'] == '' and values['duplicate_nodes'] == '0'
        wait_until(lambda: warnings(node, expected), 10.0, what='the warning logged')
        (line,) = warnings(node, 'wrong message type')
        assert line.endswith('publishers of the wrong message type on the inputs or '
                             'recorded topics (none of their messages arrives): '
                             + expected), line
    wait_inputs(probe, diagnostics, lambda level, message, values:
                values['wrong_type_publishers'] == '', 'the report cleared')


def test_a_second_node_of_the_same_name_is_reported_by_both(eha):
    node, probe, diagnostics = eha
    text = ('1 other node(s) named /eha in the graph, on the same topics, parameters and '
            'services as this one')
    with start_node() as twin:
        wait_until(lambda: warnings(node, text) and warnings(twin, text), STARTUP_S,
                   what='both nodes warning')
        # Both publish an inputs status of the same name: each says 1.
        level, message, values = wait_inputs(
            probe, diagnostics, lambda level, message, values: values['duplicate_nodes'] == '1',
            'the duplicate reported')
        assert level == WARN and '1 other node(s) named /eha in the graph' in message
        assert twin.stop() == 0, twin.output()
    level, message, values = wait_inputs(
        probe, diagnostics, lambda level, message, values: values['duplicate_nodes'] == '0',
        'the report cleared')
    assert 'named /eha' not in message
    assert len(warnings(node, 'other node(s) named /eha')) == 1


def rejection_logged(node, topic, count, text):
    return warnings(node, f'{topic}: {count} value(s) rejected: {text}; keeping the last '
                    'good value')


@pytest.mark.parametrize('topic, message, count, text', [
    ('joint_commands', JointState(name=['ruder', 'aileron'], position=[0.1, 0.0]), 1,
     "unknown actuator(s) 'ruder' (did you mean 'rudder'?)"),
    ('joint_loads', JointState(name=['ailerons', 'fin'], effort=[1.0, 2.0]), 2,
     "unknown actuator(s) 'ailerons' (did you mean 'aileron'?), 'fin'"),
])
def test_an_unknown_actuator_name_is_warned_about_with_the_name_it_likely_means(
        eha, topic, message, count, text):
    node, probe, _ = eha
    publisher = probe.publisher(JointState, topic)

    def send():
        # Again until logged: the warnings of rejected inputs share one throttle.
        publisher.publish(message)
        probe.spin(0.2)
    wait_until(lambda: rejection_logged(node, topic, count, text), 10.0, send, 'the warning')
    probe.node.destroy_publisher(publisher)


def test_a_refused_parameter_set_is_logged_with_its_reason(eha):
    node, probe, diagnostics = eha
    (refused,) = probe.set_parameters('/eha', {'rudder.static_friction_nm': 0.5})
    assert not refused.successful and 'dynamic_friction_nm' in refused.reason
    wait_until(lambda: warnings(
        node, f'parameter set refused (rudder.static_friction_nm): {refused.reason} '), 10.0,
        what='the refusal logged')
    # rclpy's own refusal (a read-only parameter) passes the same way; again until logged,
    # past the throttle.
    reasons = []

    def set_rate():
        (result,) = probe.set_parameters('/eha', {'rate': 500.0})
        assert not result.successful
        reasons.append(result.reason)
        probe.spin(0.2)
    wait_until(lambda: reasons and warnings(
        node, f'parameter set refused (rate): {reasons[-1]} '), 10.0, set_rate,
        'the read-only refusal logged')
    assert 'read-only' in reasons[-1]
    assert probe.get_parameters('/eha', ['rate', 'rudder.static_friction_nm']) == {
        'rate': 1000.0, 'rudder.static_friction_nm': 1.5}
    _, _, values = wait_inputs(
        probe, diagnostics, lambda level, message, values:
        int(values['parameters_rejected']) == 1 + len(reasons), 'the count')
    assert values['parameters_applied'] == '0'
