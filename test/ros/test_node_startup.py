"""The eha node's start-up and parameter names, as a process over real DDS.

Every bad start-up (ROS arguments, params file, node name, namespace, parameter value or
name) exits 2 with one line naming what is wrong, never a traceback; a parameter aimed at
the node that it does not declare is an error where it evidently misspells a declared
name, a warning otherwise; no set, through either parameter service, ever accepts an
undeclared or empty name; an integer given for a double parameter is the double it means.
"""

import signal

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.ros.node import EhaNode
import pytest
from rcl_interfaces.srv import ListParameters, SetParameters, SetParametersAtomically
import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.parameter import Parameter
from ros_helpers import diagnostic_values, NodeProcess, RosProbe
from sensor_msgs.msg import JointState

STARTUP_S = 20.0
PREFIX = 'eha_node: '


@pytest.fixture
def probe():
    with RosProbe() as ros:
        yield ros


def params_file(directory, text, name='params.yaml'):
    """Write ``text`` to a params file in ``directory``; return its path."""
    path = directory / name
    path.write_text(text)
    return str(path)


def one_error_line(node):
    """Wait for the node to exit 2; return the one line it printed."""
    assert node.wait() == 2, node.output()
    output = node.output()
    lines = [line for line in output.splitlines() if line.strip()]
    assert 'Traceback' not in output, output
    assert len(lines) == 1, output
    assert lines[0].startswith(PREFIX), output
    return lines[0]


def set_parameters(probe, parameters, atomically=False):
    """Set ``[(name, value)]`` on /eha through its service; return the result(s)."""
    messages = [Parameter(name, value=value).to_parameter_msg() for name, value in parameters]
    if atomically:
        return probe.call(SetParametersAtomically, '/eha/set_parameters_atomically',
                          SetParametersAtomically.Request(parameters=messages),
                          STARTUP_S).result
    return probe.call(SetParameters, '/eha/set_parameters',
                      SetParameters.Request(parameters=messages), STARTUP_S).results


def listed(probe):
    """Return every parameter name /eha lists."""
    request = ListParameters.Request(depth=ListParameters.Request.DEPTH_RECURSIVE)
    return probe.call(ListParameters, '/eha/list_parameters', request, STARTUP_S).result.names


@pytest.mark.parametrize('arg, name', [
    ('dynamic_friction_nm:=2.0', 'dynamic_friction_nm'),
    ('opposing_efficiency:=1.5', 'opposing_efficiency'),
    ('rate:=-5.0', 'rate'),
    ('rate:=0.5', 'rate'),  # a 2 s step: beyond the model's dt limit of 1 s
    ('rate:=1000000000.0', 'rate'),  # beyond the highest rate a step can keep up with
    ('rate:=fast', 'rate'),  # a string for a double
    ('model:=third_order', 'model'),
    ('preset:=sticky', 'preset'),
    ('publish_divider:=2.5', 'publish_divider'),  # a double for an integer
    ('use_sim_time:=1', 'use_sim_time'),  # an integer for a bool
    ('spool_rate_gain_per_s:=1.0e308', 'spool_rate_gain_per_s'),  # accepted, crashed
    ('displacement_m3_per_rad:=1.0e308', 'displacement_m3_per_rad'),
    # 27 700 000 sub-steps per step: refused instead of hanging the node
    ('model:=second_order inertia_kg_m2:=1.0e-9', 'inertia_kg_m2'),
])
def test_invalid_startup_parameters_exit_2_with_one_line_naming_the_parameter(arg, name):
    overrides = [word for value in arg.split() for word in ('-p', value)]
    with NodeProcess('--params-file', 'config/eha.yaml', *overrides) as node:
        line = one_error_line(node)
        assert line.startswith(PREFIX + 'invalid start-up parameter:'), line
        assert name in line, line


@pytest.mark.parametrize('case', [
    'missing params file', 'malformed YAML', 'params file not a mapping', 'record_dir:=',
    'record_dir empty in a params file', 'namespace /a-b', 'namespace /a b',
    'namespace /a/', 'node name 1eha', 'node name a-b', 'unknown ROS argument',
    'remap without :=',
])
def test_bad_arguments_files_names_and_namespaces_exit_2_with_one_line_naming_them(
        tmp_path, case):
    ros_args, named = {
        'missing params file': (['--params-file', str(tmp_path / 'missing.yaml')],
                                'missing.yaml'),
        'malformed YAML': (['--params-file', params_file(
            tmp_path, 'eha:\n  ros__parameters:\n    rate: [1000.0\n', 'broken.yaml')],
            'broken.yaml'),
        'params file not a mapping': (['--params-file', params_file(
            tmp_path, '- just\n- a list\n', 'list.yaml')], 'list.yaml'),
        'record_dir:=': (['-p', 'record_dir:='], 'record_dir'),
        'record_dir empty in a params file': (['--params-file', params_file(
            tmp_path, "eha:\n  ros__parameters:\n    record_dir: ''\n")], 'record_dir'),
        'namespace /a-b': (['-r', '__ns:=/a-b'], '/a-b'),
        'namespace /a b': (['-r', '__ns:=/a b'], '/a b'),
        'namespace /a/': (['-r', '__ns:=/a/'], '/a/'),
        'node name 1eha': (['-r', '__node:=1eha'], '1eha'),
        'node name a-b': (['-r', '__node:=a-b'], 'a-b'),
        'unknown ROS argument': (['--no-such-flag'], '--no-such-flag'),
        'remap without :=': (['-r', 'command'], 'command'),
    }[case]
    with NodeProcess(*ros_args) as node:
        line = one_error_line(node)
        assert named in line, line


@pytest.mark.parametrize('where', ['-p', '/eha section', '/** section'])
def test_a_misspelt_parameter_exits_2_naming_the_parameter_it_misspells(tmp_path, where):
    if where == '-p':
        ros_args = ['-p', 'kp_a_per_radd:=0.5']
    else:
        section = '/eha' if where == '/eha section' else '/**'
        ros_args = ['--params-file', params_file(
            tmp_path, f"'{section}':\n  ros__parameters:\n    kp_a_per_radd: 0.5\n")]
    with NodeProcess('--params-file', 'config/eha.yaml', *ros_args) as node:
        line = one_error_line(node)
        assert line.startswith(PREFIX + 'invalid start-up parameter:'), line
        assert "'kp_a_per_radd' is not a parameter of /eha" in line, line
        assert "did you mean 'kp_a_per_rad'?" in line, line


def test_another_nodes_parameter_in_a_shared_params_file_is_warned_about_and_ignored(
        probe, tmp_path):
    shared = params_file(tmp_path, (
        "'/**':\n  ros__parameters:\n    frame_id: base_link\n    kp_a_per_rad: 0.07\n"
        'other_node:\n  ros__parameters:\n    kp_a_per_radd: 9.0\n'))
    with NodeProcess('--params-file', shared) as node:
        names = listed(probe)
        assert 'kp_a_per_rad' in names and 'frame_id' not in names
        assert probe.get_parameters('/eha', ['kp_a_per_rad']) == {'kp_a_per_rad': 0.07}
        output = node.output()
        warnings = [line for line in output.splitlines() if 'frame_id' in line]
        assert len(warnings) == 1 and '[WARN]' in warnings[0], output
        assert 'kp_a_per_radd' not in output  # another node's section: not this node's
        assert node.stop(signal.SIGINT) == 0, node.output()


def test_integers_for_double_parameters_are_the_doubles_they_mean(probe, tmp_path):
    ints = params_file(tmp_path, 'eha:\n  ros__parameters:\n    static_friction_nm: 2\n')
    with NodeProcess('--params-file', 'config/eha.yaml', '--params-file', ints,
                     '-p', 'rate:=500') as node:
        states = probe.collect(JointState, '/joint_states', qos=1000)
        probe.wait_for(lambda: len(states) >= 20, STARTUP_S, 'eha publishing')
        stamps = [s.header.stamp.sec * 10 ** 9 + s.header.stamp.nanosec for s in states]
        assert {b - a for a, b in zip(stamps[-10:-1], stamps[-9:])} == {2_000_000}  # 500 Hz
        values = probe.get_parameters('/eha', ['rate', 'static_friction_nm'])
        assert values == {'rate': 500.0, 'static_friction_nm': 2.0}
        assert all(type(value) is float for value in values.values())
        # at runtime too (ros2 param set /eha kp_a_per_rad 1 sends an integer)
        (result,) = set_parameters(probe, [('kp_a_per_rad', 1)])
        assert result.successful, result.reason
        (value,) = probe.get_parameters('/eha', ['kp_a_per_rad']).values()
        assert value == 1.0 and type(value) is float
        # any other type is still refused, naming the expected type
        (result,) = set_parameters(probe, [('kp_a_per_rad', 'high')])
        assert not result.successful and 'DOUBLE' in result.reason
        assert node.stop(signal.SIGINT) == 0, node.output()


def test_empty_and_undeclared_names_are_never_set_listed_or_counted_as_applied(probe):
    with NodeProcess('--params-file', 'config/eha.yaml') as node:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        results = set_parameters(probe, [('', 1.0), ('kp_a_per_radd', 0.5),
                                         ('no_such_parameter', 1.0), ('kp_a_per_rad', 0.06)])
        assert [r.successful for r in results] == [False, False, False, True]
        assert "'' is not a parameter of /eha" in results[0].reason
        assert ("'kp_a_per_radd' is not a parameter of /eha (did you mean 'kp_a_per_rad'?)"
                in results[1].reason)
        assert "'no_such_parameter' is not a parameter of /eha" in results[2].reason
        # atomically: the empty name alone, beside a valid set, and beside an undeclared one
        for parameters in ([('', 1.0)], [('kp_a_per_rad', 0.07), ('', 1.0)],
                           [('', 1.0), ('kp_a_per_radd', 0.5)]):
            result = set_parameters(probe, parameters, atomically=True)
            assert not result.successful, parameters
            assert "'' is not a parameter of /eha" in result.reason, result.reason
        assert probe.get_parameters('/eha', ['kp_a_per_rad']) == {'kp_a_per_rad': 0.06}
        names = listed(probe)
        assert '' not in names and 'kp_a_per_radd' not in names
        assert 'no_such_parameter' not in names

        def counts():
            values = diagnostics and diagnostic_values(diagnostics[-1], 'inputs')[2]
            return values and (values['parameters_rejected'], values['parameters_applied'])

        try:
            probe.wait_for(lambda: counts() == ('6', '1'), 10.0, '6 rejected, 1 applied')
        except AssertionError:
            raise AssertionError(f'(rejected, applied) on /diagnostics: {counts()}') from None
        assert node.stop(signal.SIGINT) == 0, node.output()


def test_an_undeclared_or_empty_name_set_in_process_raises_parameter_not_declared():
    context = Context()
    rclpy.init(context=context)
    try:
        node = EhaNode(context=context)
        try:
            for name in ('', 'kp_a_per_radd'):
                with pytest.raises(ParameterNotDeclaredException):
                    node.set_parameters([Parameter(name, value=1.0)])
                with pytest.raises(ParameterNotDeclaredException):
                    node.set_parameters_atomically([Parameter('kp_a_per_rad', value=0.07),
                                                    Parameter(name, value=1.0)])
                assert not node.has_parameter(name)
            assert node.get_parameter('kp_a_per_rad').value == 0.05
            assert node.inputs.parameters_applied == 0
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
