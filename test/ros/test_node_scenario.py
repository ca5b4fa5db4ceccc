"""eha_scenario plays a scenario onto command and load_torque, and faults into the node.

A scenario of several actuators drives a node of them through joint_commands and
joint_loads. The demo's own tests: test/cli/test_demo.py.
"""

import os
import signal
import subprocess
import sys
import time

from eha_ros.recording.run_file import read_run
from eha_ros.sim.scenario import load_scenario
from ros_helpers import node_env, NodeProcess, REPO, RosProbe, STALLING_SUBSCRIBER
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

SCENARIO = """description: a short ramp with a constant load
duration_s: 0.4
dt_s: 0.002
command: ramp:0.5@0.1
load: const:3
"""


def test_the_player_waits_for_a_listener_then_plays_the_profiles_and_exits_zero(tmp_path):
    path = tmp_path / 'ramp.yaml'
    path.write_text(SCENARIO)
    scenario = load_scenario(str(path))
    with RosProbe() as probe, NodeProcess(module='eha_ros.cli.scenario',
                                          args=[str(path), '--listeners', 'probe']) as player:
        probe.wait_for_publisher('/command', 20.0)
        commands = probe.collect(Float64, '/command', qos=1000)
        loads = probe.collect(Float64, '/load_torque', qos=1000)
        probe.wait_for(lambda: player.process.poll() is not None, 20.0, 'the player ending')
        assert player.wait() == 0, player.output()
        probe.wait_for(lambda: commands and commands[-1].data == scenario.command.value(0.4),
                       5.0, 'the final command')
    values = [m.data for m in commands]
    assert values[0] == 0.0  # the ramp starts at 0.1 s
    assert all(b >= a for a, b in zip(values, values[1:]))
    assert {m.data for m in loads} == {3.0}


def test_the_player_gives_up_without_an_emulator():
    with NodeProcess(module='eha_ros.cli.scenario', args=['paper_fig4', '--wait', '0.5']) as p:
        assert p.wait() == 1
        assert 'no emulator subscribed' in p.output()


def test_the_player_exits_1_naming_the_topics_when_a_subscriber_never_acknowledges(tmp_path):
    """A listener that hangs after its first sample: the last samples are never acked."""
    path = tmp_path / 'long.yaml'
    path.write_text(SCENARIO.replace('duration_s: 0.4', 'duration_s: 1.0'))
    with NodeProcess(script=STALLING_SUBSCRIBER, args=['eha']) as listener, \
            NodeProcess(module='eha_ros.cli.scenario',
                        args=[str(path), '--ack-timeout', '0.5']) as player:
        assert player.wait() == 1, player.output()
        assert listener.process.poll() is None  # stopped, not ended
        message = player.output()
    assert 'not acknowledged within 0.5 s' in message
    assert '/command' in message and '/load_torque' in message


# The seven surfaces of config/aircraft.yaml to a final angle each, under opposing loads.
AIRCRAFT_STEPS = """description: every surface of the aircraft to its own angle
params_file: aircraft.yaml
duration_s: 0.8
dt_s: 0.001
load: const:0
actuators:
  left_aileron: {command: step:6deg@0.1, load: const:1.5}
  right_aileron: {command: step:-6deg@0.1, load: const:-1.5}
  left_elevator: {command: step:-4deg@0.2, load: const:-2}
  right_elevator: {command: step:-4deg@0.2, load: const:-2}
  rudder: {command: step:3deg@0.1+step:-8deg@0.4, load: const:-1}
  left_spoiler: {command: step:20deg@0.3, load: const:3}
  right_spoiler: {command: step:20deg@0.3}
"""


def tolerance(params, load_nm=0.0):
    """Return the largest |Com - theta| [rad] at rest: (|TLD| + friction) / stiffness.

    As in test_node_actuators: the static stiffness G = Disp*GP*GM*Kp/KFB [N*m/rad] holds
    the load against the static friction, whatever the history.
    """
    stiffness = (params.displacement_m3_per_rad * params.pressure_gain_pa_per_m
                 * params.torque_motor_gain_nm_per_a * params.kp_a_per_rad
                 / params.feedback_stiffness_nm_per_m)
    friction = params.static_friction_nm + (1.0 / params.opposing_efficiency - 1.0) * abs(
        load_nm)
    return (abs(load_nm) + friction) / stiffness


def test_a_scenario_of_several_actuators_drives_a_node_of_them_through_joint_commands(
        tmp_path):
    path = tmp_path / 'aircraft_steps.yaml'
    path.write_text(AIRCRAFT_STEPS)
    scenario = load_scenario(str(path))
    end = scenario.duration_s
    finals = {a.name: (a.command.value(end), a.load.value(end)) for a in scenario.actuators}
    tolerances = {a.name: tolerance(params, finals[a.name][1])
                  for a, params in zip(scenario.actuators, scenario.parameter_sets())}
    with NodeProcess('--params-file', f'{REPO}/config/aircraft.yaml') as node, \
            RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states', qos=1000)
        commands = probe.collect(JointState, 'joint_commands', qos=1000)
        probe.collect(JointState, 'joint_loads', qos=1000)
        probe.wait_for(lambda: states, 20.0, 'joint_states')
        # The player waits for the probe too, so the probe sees what it publishes.
        with NodeProcess(module='eha_ros.cli.scenario',
                         args=[str(path), '--listeners', 'eha', 'probe']) as player:
            probe.wait_for(lambda: player.process.poll() is not None, 30.0, 'the player')
            assert player.wait() == 0, player.output()

        def errors():
            latest = dict(zip(states[-1].name, states[-1].position))
            return {name: abs(latest[name] - command) for name, (command, _) in finals.items()}

        started = time.monotonic()
        probe.wait_for(lambda: all(errors()[n] <= tolerances[n] for n in finals), 10.0,
                       'every actuator at its final command')
        assert time.monotonic() - started < 10.0
        assert commands and list(commands[-1].name) == list(finals)
        assert node.stop(signal.SIGINT) == 0, node.output()
    # The node and the scenario agree on every actuator's parameters (the rudder's own).
    assert scenario.parameter_sets()[4].kp_a_per_rad == 0.04


def test_the_player_plays_the_fault_schedule_into_the_node_and_the_run_records_it(tmp_path):
    """faults: [jam=true@0.3]: the angle freezes from then on; replay names the fault."""
    path = tmp_path / 'jam.yaml'
    path.write_text(SCENARIO.replace('duration_s: 0.4', 'duration_s: 0.8')
                    + 'faults: [jam=true@0.3, friction_factor=2@0.1~0.2]\n')
    with NodeProcess('-p', f'record_dir:={tmp_path / "runs"}') as node, \
            NodeProcess(module='eha_ros.cli.scenario', args=[str(path)]) as player:
        assert player.wait(30.0) == 0, player.output()
        assert 'fault jam=True@0.3~0' in player.output()
        assert node.stop(signal.SIGINT) == 0, node.output()
    run = read_run(os.path.join(tmp_path / 'runs', os.listdir(tmp_path / 'runs')[0]))
    jam_step = next(step for step, _, changed in run.parameter_changes
                    if changed.get('fault.jam') is True)
    after = run.outputs['angle'][run.output_steps > jam_step + 1]
    assert len(after) > 100 and len(set(after.tolist())) == 1  # frozen exactly
    changed = [c for _, _, c in run.parameter_changes]
    assert {'fault.ramp_s': 0.2} in changed and {'fault.friction_factor': 2.0} in changed
    completed = subprocess.run(
        [sys.executable, '-m', 'eha_ros.cli.replay', run.path], cwd=REPO, env=node_env(),
        capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'jam=True' in completed.stdout and 'friction_factor=2.0' in completed.stdout


def test_a_fault_the_node_refuses_is_named_and_the_player_exits_1(tmp_path):
    """oscillation_hz 400 fits the scenario's 1 kHz but not the node's 500 Hz: refused."""
    path = tmp_path / 'ofc.yaml'
    path.write_text(SCENARIO.replace('dt_s: 0.002', 'dt_s: 0.001')
                    + 'faults: [oscillation_hz=400@0.1]\n')
    with NodeProcess('-p', 'rate:=500') as node, \
            NodeProcess(module='eha_ros.cli.scenario', args=[str(path)]) as player:
        assert player.wait(30.0) == 1, player.output()
        assert 'fault refused: oscillation_hz=400.0@0.1~0' in player.output()
        assert '<= 250 Hz' in player.output()
        assert node.stop(signal.SIGINT) == 0, node.output()
