"""Faults injected into a live node, and the command watchdog: real nodes over real DDS.

A fault is a parameter (``fault.<name>``, ``<actuator>.fault.<name>``): validated with
the model's rules, applied between two steps, reported on ``/diagnostics`` at WARN, and
recorded, so ``eha_replay`` reproduces the faulted run bit for bit, seeded sensor noise
included. The watchdog is tested by stopping the commanding node (SIGSTOP).
"""

import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.model.parameters import preset
from ros_helpers import (COMMAND_SENDER, diagnostic_values, node_env, NodeProcess, REPO,
                         RosProbe, run_bag_in)
from run_windows import check_windows
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

BIAS_RAD = 0.02


def replay(path):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', str(path)], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=120)


def actuator(diagnostics, suffix=': actuator'):
    return diagnostic_values(diagnostics[-1], suffix) if diagnostics else (None, '', {})


def static_tolerance(params):
    """|Com - theta| at rest without load: TFRs0 over the loop's static stiffness G."""
    stiffness = (params.displacement_m3_per_rad * params.pressure_gain_pa_per_m
                 * params.torque_motor_gain_nm_per_a * params.kp_a_per_rad
                 / params.feedback_stiffness_nm_per_m)
    return params.static_friction_nm / stiffness


def test_faults_at_runtime_are_validated_reported_and_replay_bit_for_bit(tmp_path):
    tolerance = static_tolerance(preset('reversible'))
    with NodeProcess('-p', f'record_dir:={tmp_path}') as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states')
        truth = probe.collect(Float64, 'truth/angle')
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        command = probe.publisher(Float64, 'command')
        command.publish(Float64(data=0.2))
        probe.wait_for(lambda: states and abs(states[-1].position[0] - 0.2) < tolerance,
                       20.0, 'settling at 0.2 rad')

        # Invalid faults are refused with the rule; nothing changes.
        results = probe.set_parameters('/eha', {'fault.friction_factor': -1.0})
        assert not results[0].successful
        results = probe.set_parameters('/eha', {'fault.oscillation_hz': 600.0})
        assert not results[0].successful and '500 Hz' in results[0].reason

        # A jam: the angle is frozen exactly, whatever the command; WARN names it.
        assert probe.set_parameters('/eha', {'fault.jam': True})[0].successful
        probe.wait_for(lambda: 'faults injected: jam' in actuator(diagnostics)[1], 10.0,
                       'the jam on /diagnostics')
        assert actuator(diagnostics)[0] == 1  # WARN
        command.publish(Float64(data=-0.2))
        count = len(states)
        probe.wait_for(lambda: len(states) > count + 200, 10.0, '200 steps jammed')
        assert len({m.position[0] for m in states[count:]}) == 1

        # Sensor bias and seeded noise: the loop holds the measured angle at the command,
        # so the true angle settles at command - bias (within the friction dead band).
        assert probe.set_parameters('/eha', {'fault.jam': False, 'fault.seed': 7,
                                             'fault.sensor_bias_rad': BIAS_RAD,
                                             'fault.sensor_noise_rad': 1e-4})[0].successful
        probe.wait_for(lambda: truth and abs(truth[-1].data - (-0.2 - BIAS_RAD)) < tolerance
                       and abs(states[-1].position[0] + 0.2) < tolerance + 5e-4, 20.0,
                       'the true angle at command - bias')
        probe.wait_for(lambda: 'sensor_bias_rad' in actuator(diagnostics)[2]['active_faults'],
                       10.0, 'the bias on /diagnostics')

        # Backlash set at runtime, through a reversal of the command: replayed too.
        assert probe.set_parameters('/eha', {'fault.backlash_rad': 0.01})[0].successful
        command.publish(Float64(data=0.1))
        count = len(states)
        probe.wait_for(lambda: len(states) > count + 300, 10.0, '300 steps with backlash')
        assert node.stop(signal.SIGINT) == 0, node.output()
    path = run_bag_in(tmp_path)
    completed = replay(path)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    check_windows(path)
    assert 'the run is reproduced' in completed.stdout
    # The report says which faults the run had, and from which step.
    (faults,) = [line for line in completed.stdout.splitlines() if line.startswith('faults:')]
    assert 'jam=True' in faults and 'jam=False' in faults and 'sensor_bias_rad=0.02' in faults
    assert 'backlash_rad=0.01' in faults


def test_one_actuator_fault_leaves_the_others_healthy(tmp_path):
    with NodeProcess('-p', 'actuators:=[left, right]', '-p', 'record:=false') as node, \
            RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        probe.wait_for(lambda: diagnostics, 20.0, '/diagnostics')
        results = probe.set_parameters('/eha', {'right.fault.supply_factor': 0.5,
                                                'right.fault.ramp_s': 1.0})
        assert all(r.successful for r in results)
        results = probe.set_parameters('/eha', {'fault.jam': True})  # not a name with two
        assert not results[0].successful
        probe.wait_for(lambda: 'supply_factor' in actuator(
            diagnostics, ': actuator right')[1], 10.0, 'the fault on the right actuator')
        assert actuator(diagnostics, ': actuator left')[1] == 'ok'
        assert node.stop(signal.SIGINT) == 0


def test_the_command_watchdog_centers_on_command_loss_and_resumes(tmp_path):
    """The commanding node stops (SIGSTOP): center after the timeout; back on SIGCONT."""
    tolerance = static_tolerance(preset('reversible'))
    with NodeProcess('-p', f'record_dir:={tmp_path}', '-p', 'command_timeout_s:=0.2',
                     '-p', 'on_command_loss:=center') as node, RosProbe() as probe, \
            NodeProcess(script=COMMAND_SENDER, args=['0.3', '100']) as sender:
        states = probe.collect(JointState, 'joint_states')
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        probe.wait_for(lambda: states and abs(states[-1].position[0] - 0.3) < tolerance,
                       20.0, 'following the flight computer')
        sender.process.send_signal(signal.SIGSTOP)
        probe.wait_for(lambda: abs(states[-1].position[0]) < tolerance, 20.0,
                       'the actuator centred')
        probe.wait_for(lambda: actuator(diagnostics)[2].get('command_lost') == 'center',
                       10.0, 'command lost on /diagnostics')
        sender.process.send_signal(signal.SIGCONT)
        probe.wait_for(lambda: abs(states[-1].position[0] - 0.3) < tolerance, 20.0,
                       'following again')
        probe.wait_for(lambda: actuator(diagnostics)[2].get('command_lost') == '', 10.0,
                       'normal operation on /diagnostics')
        assert node.stop(signal.SIGINT) == 0, node.output()
    path = run_bag_in(tmp_path)
    completed = replay(path)
    # The sender stopped mid-stream (SIGSTOP) may leave a sample the middleware reports
    # lost: then the run is reproduced but not what the node was asked (eha_replay: 3).
    lost = 'inputs lost by the node (role/kind): none' not in completed.stdout
    assert completed.returncode == (3 if lost else 0), completed.stdout + completed.stderr
    assert 'every output bit-identical to the recording' in completed.stdout
    check_windows(path)
