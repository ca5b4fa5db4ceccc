"""``eha_monitor``'s start-up: what it monitors with which parameters, and its bad input.

Every bad start-up is one line ``eha_monitor: error: ...`` and exit status 2, before any
ROS node exists (the run itself is test/ros/test_monitor_node.py).
"""

from eha_ros.cli import monitor
from eha_ros.health.monitor import MonitorThresholds
from eha_ros.model.parameters import EhaParameters
import pytest


def setup(*args):
    """Return what ``eha_monitor ARGS`` would start the node with."""
    return monitor.monitor_setup(monitor.build_parser().parse_args(list(args)))


def test_the_defaults_are_one_reversible_actuator_at_1_khz():
    given = setup()
    assert given['node'] == '/eha' and given['rate_hz'] == 1000.0 and given['estimate']
    assert given['params'] == {'eha': EhaParameters()}
    assert given['thresholds'] == MonitorThresholds()


def test_a_params_file_gives_its_actuators_rate_and_their_own_parameters():
    given = setup('--params', 'aircraft.yaml', '--actuator', 'rudder', '-p',
                  'jam_window_s=0.1', '--no-estimate', '--node', '/fcs/eha')
    rudder = given['params']['rudder']
    # config/aircraft.yaml: the rudder's own gain and friction over the reversible preset.
    assert list(given['params']) == ['rudder']
    assert rudder.kp_a_per_rad == 0.04 and rudder.static_friction_nm == 2.5
    assert given['thresholds'].jam_window_s == 0.1 and not given['estimate']
    assert len(setup('--params', 'aircraft.yaml')['params']) == 7


@pytest.mark.parametrize('args, says', [
    (['-p', 'jam_speed=1'], '-p jam_speed: not a threshold'),
    (['-p', 'jam_window_s=fast'], "-p jam_window_s: 'fast' is not a number"),
    (['-p', 'jam_window_s=-1'], '-p jam_window_s: must be a finite number > 0'),
    (['-p', 'jam_window_s'], 'expected THRESHOLD=VALUE'),
    (['--params', 'no_such_file.yaml'], "--params: params_file 'no_such_file.yaml': no such"),
    (['--params', 'aircraft.yaml', '--actuator', 'flap'],
     '--actuator flap: not an actuator of aircraft.yaml'),
    (['--rate', '0'], '--rate: must be > 0 Hz'),
    (['--rate', '0.5'], 'dt'),
])
def test_a_bad_start_up_is_one_line_and_exit_2(capsys, args, says):
    assert monitor.main(args) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith('eha_monitor: error: '), captured.err
    assert says in lines[0], lines[0]
    assert captured.out == ''
