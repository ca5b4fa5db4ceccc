"""eha_ctl against real eha_node processes over DDS, run as a user runs it."""

import math
import subprocess
import sys

from interrupted_process import assert_interrupted, interrupt_when_working
import pytest
from ros_helpers import node_env, NodeProcess, REPO, RosProbe
from sensor_msgs.msg import JointState


def ctl(*args, timeout_s=60.0):
    """Run ``eha_ctl ARGS``; return the completed process (text output)."""
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.ctl', *args], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=timeout_s)


@pytest.fixture(scope='module')
def aircraft():
    """One node of the seven actuators of config/aircraft.yaml, and a probe beside it."""
    with NodeProcess('--params-file', 'config/aircraft.yaml') as node, RosProbe() as probe:
        states = probe.collect(JointState, '/joint_states')
        probe.wait_for(lambda: states, 60.0, 'joint_states of the aircraft node')
        yield node, probe, states


def test_fault_sets_the_actuator_fault_parameter(aircraft):
    _, probe, _ = aircraft
    done = ctl('fault', 'left_spoiler', 'friction_factor=2.5')
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == 'left_spoiler.fault.friction_factor: set'
    assert probe.get_parameters('/eha', ['left_spoiler.fault.friction_factor']) == {
        'left_spoiler.fault.friction_factor': 2.5}


def test_a_refused_fault_prints_the_reason_and_exits_1(aircraft):
    _, probe, _ = aircraft
    done = ctl('fault', 'rudder', 'supply_factor=2.0')
    assert done.returncode == 1
    assert done.stdout.startswith('rudder.fault.supply_factor: REFUSED: ')
    assert probe.get_parameters('/eha', ['rudder.fault.supply_factor']) == {
        'rudder.fault.supply_factor': 1.0}


def test_a_command_moves_the_named_actuator_to_it(aircraft):
    _, probe, states = aircraft
    done = ctl('command', 'right_elevator=4deg')
    assert done.returncode == 0, done.stderr
    target = math.radians(4.0)

    def there():
        last = states[-1]
        return abs(last.position[last.name.index('right_elevator')] - target) < 1e-3
    probe.wait_for(there, 10.0, 'right_elevator at 4 deg')


def test_set_and_get_a_parameter(aircraft):
    done = ctl('set', 'rudder.static_friction_nm=2.25')
    assert (done.returncode, done.stdout.strip()) == (0, 'rudder.static_friction_nm: set')
    done = ctl('get', 'rudder.static_friction_nm', 'no_such_parameter')
    assert done.returncode == 1
    assert done.stdout.splitlines() == ['rudder.static_friction_nm: 2.25',
                                        'no_such_parameter: not a parameter of /eha']


def test_a_misspelt_actuator_gets_a_did_you_mean_and_exit_2(aircraft):
    done = ctl('fault', 'left_aileorn', 'jam=true')
    assert done.returncode == 2
    assert "did you mean 'left_aileron'?" in done.stderr


def test_watch_prints_each_message_then_stops_at_its_count(aircraft):
    done = ctl('watch', 'joint_states', '--count', '3')
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 3
    assert all(line.startswith('t=') and ' rudder=' in line for line in lines)


def test_ctrl_c_on_watch_exits_2_interrupted(aircraft):
    status, out, err = interrupt_when_working(
        'eha_ros.cli.ctl', ['watch', 'joint_states'],
        lambda out, err: out.count('\n') >= 2, env=node_env(), cwd=REPO)
    assert_interrupted(status, err, 'eha_ctl')
    assert all(line.startswith('t=') for line in out.splitlines()), out


def test_no_such_node_exits_2_naming_the_service():
    done = ctl('--node', '/nobody_here', '--timeout', '1', 'get', 'rate')
    assert done.returncode == 2
    assert 'timed out after 1 s waiting for the service /nobody_here/get_parameters' in (
        done.stderr)


@pytest.mark.parametrize('args', [['--timeout', '0', 'get', 'rate'],
                                  ['--timeout', 'nan', 'get', 'rate'],
                                  ['watch', 'joint_states', '--count', '-1'],
                                  ['fault']])
def test_bad_usage_exits_2_without_a_traceback(args):
    done = ctl(*args)
    assert done.returncode == 2
    assert 'Traceback' not in done.stderr and done.stderr.strip()
