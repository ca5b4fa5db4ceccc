"""``eha_characterize --target ros --joint NAME``: one actuator of a node of several.

The aircraft node (``config/aircraft.yaml``, seven actuators) runs under sim time; the
rudder is driven through ``joint_commands`` and ``joint_loads`` and read in
``joint_states`` by name. In lock-step the run must reproduce exactly what the offline
model gives with the rudder's own parameters (those of the params file), so the figures
are the rudder's and no other actuator's. A name that is not one of the node's actuators
ends with exit status 2 and one line naming them and the likely one, before anything is
sent; so does one that a node without an ``actuators`` parameter never names in its
``joint_states``.
"""

import json
import subprocess
import sys

from eha_ros.model.actuators import Actuators
from eha_ros.sim.characterization import run_sequence
from eha_ros.sim.characterization_spec import load_spec
from eha_ros.sim.characterization_target import ModelTarget
from eha_ros.sim.scenario import read_params_file
import pytest
from ros_helpers import node_env, NodeProcess, REPO, RosProbe, run_module
from sensor_msgs.msg import JointState

AIRCRAFT = ('left_aileron', 'right_aileron', 'left_elevator', 'right_elevator', 'rudder',
            'left_spoiler', 'right_spoiler')
SPEC = """description: reduced live sequence of one actuator
limits:
  no_load_rate_deg_s: {min: 250}
  stall_torque_nm: {min: 40}
sequence:
  procedures: [step, frequency, rate, stall]
  amplitudes_deg: [1]
  frequencies_hz: [10]
  settle_periods: 1
  settle_min_s: 0.05
  measure_periods: 1
  measure_min_s: 0.05
  rate_hold_s: 0.25
  step_hold_s: 0.3
  stall_ramp_s: 0.01
  stall_hold_s: 0.05
  stall_recover_s: 0.3
  stall_tolerance: 0.05
"""


def _characterize(*args, timeout_s=90.0):
    return run_module('eha_ros.cli.characterize', *args, timeout_s=timeout_s)


def _run_in_background(*args):
    return subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.characterize', *args],
                            cwd=REPO, env=node_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope='module')
def aircraft():
    """Return the aircraft node ``/eha`` under sim time, once it subscribes to its inputs.

    (In the root namespace: the params file's section ``eha`` is the node ``/eha``'s.)
    """
    with NodeProcess('--params-file', 'config/aircraft.yaml',
                     '-p', 'use_sim_time:=true') as node, RosProbe() as probe:
        probe.wait_for(lambda: probe.node.count_subscribers('/joint_loads') > 0,
                       30.0, 'the node subscribing to its inputs')
        yield node
        assert node.process.poll() is None, node.output()


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / 'joint.yaml'
    path.write_text(SPEC)
    return str(path)


def test_a_name_that_is_not_an_actuator_of_the_node_is_exit_2_naming_them(aircraft,
                                                                          spec_file):
    result = _characterize('--spec', spec_file, '--target', 'ros', '--sim-time',
                           '--joint', 'ruder')
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr.strip().splitlines() == [
        "eha_characterize: error: --joint: 'ruder' is not an actuator of /eha "
        f"({', '.join(AIRCRAFT)}); did you mean 'rudder'?"]
    assert '[WARN]' not in aircraft.output()  # nothing sent: no input rejected


def test_one_actuator_of_the_aircraft_node_reproduces_its_offline_figures(
        aircraft, tmp_path, spec_file):
    result = _characterize('--spec', spec_file, '--target', 'ros', '--sim-time',
                           '--joint', 'rudder',
                           '--json', str(tmp_path / 'rudder.json'))
    assert result.returncode in (0, 1), result.stdout + result.stderr
    assert result.stdout.splitlines()[0].startswith(
        'eha_characterize: live node on joint_states, joint rudder (inputs joint_commands, '
        'joint_loads), sim time'), result.stdout
    # Every input the run sent was taken: none rejected, none on a wrong topic.
    assert '[WARN]' not in aircraft.output(), aircraft.output()
    _, values = read_params_file('aircraft.yaml')
    actuators = Actuators(values['actuators'])
    rudder = actuators.parameter_sets(actuators.parameter_values(values))[
        actuators.index['rudder']]
    offline = run_sequence(ModelTarget('first_order', rudder),
                           load_spec(spec_file).sequence).figures
    measured = json.loads((tmp_path / 'rudder.json').read_text())['figures']
    assert set(measured) == set(offline)
    for name, figure in offline.items():
        assert measured[name]['value'] == figure.value, name
    # The rudder's own figures: the left aileron's differ (another loop gain and friction).
    aileron = actuators.parameter_sets(actuators.parameter_values(values))[0]
    other = run_sequence(ModelTarget('first_order', aileron),
                         load_spec(spec_file).sequence).figures
    assert any(other[name].value != figure.value for name, figure in offline.items())


def test_a_node_without_actuators_is_judged_by_the_names_in_its_joint_states(spec_file):
    # A stand-in driver: it takes joint_commands and joint_loads and publishes
    # joint_states of one joint, x; it has no actuators parameter.
    with RosProbe('driver') as driver:
        for topic in ('joint_commands', 'joint_loads'):
            driver.node.create_subscription(JointState, f'/driver_ns/{topic}',
                                            lambda message: None, 10)
        states = driver.node.create_publisher(JointState, '/driver_ns/joint_states', 10)
        clock = driver.node.get_clock()

        def publish_state():
            message = JointState(name=['x'], position=[0.0], velocity=[0.0], effort=[0.0])
            message.header.stamp = clock.now().to_msg()
            states.publish(message)
        driver.node.create_timer(0.01, publish_state)
        run = _run_in_background('--spec', spec_file, '--target', 'ros', '--namespace',
                                 '/driver_ns', '--joint', 'rudder', '--timeout', '20')
        try:
            driver.wait_for(lambda: run.poll() is not None, 60.0, 'eha_characterize to end')
        finally:
            if run.poll() is None:
                run.kill()
            stdout, stderr = run.communicate(timeout=10.0)
    assert run.returncode == 2, stdout + stderr
    assert stderr.strip().splitlines() == [
        "eha_characterize: error: --joint: 'rudder' is not an actuator of the node on "
        '/driver_ns/joint_states (x)']


def test_joint_is_for_a_live_node():
    result = _characterize('--joint', 'rudder')
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        'eha_characterize: error: --joint applies to a live node (--target ros)']
