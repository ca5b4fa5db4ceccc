"""Several actuators in one eha node: real node processes over real DDS, real run files.

A four-actuator node is commanded through ``joint_commands`` and ``commands`` (and loaded
through ``joint_loads`` and ``load_torques``) by an in-process probe; bad inputs are
rejected and counted while the rest of their message applies; per-actuator parameters
change at runtime; one actuator is driven onto its stop. The run file then replays bit
for bit, and each actuator, run alone on the inputs it received, gives bit for bit what
the node published for it: the actuators do not disturb one another.
"""

import math
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.model.fleet import ActuatorFleet
from eha_ros.model.outputs import INTERNAL_OUTPUTS
from eha_ros.model.parameters import preset
from eha_ros.recording.run_file import read_run
from eha_ros.sim.replay import QUANTITIES, replay_run
import pytest
from rclpy.qos import qos_profile_sensor_data
from ros_helpers import diagnostic_values, node_env, NodeProcess, REPO, RosProbe, run_bag_in
from run_windows import check_windows
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

NAMES = ('left_aileron', 'right_aileron', 'elevator', 'rudder')


def replay(*args):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', *map(str, args)],
                          cwd=REPO, env=node_env(), capture_output=True, text=True,
                          timeout=120)


def start_node(record_dir, *ros_args):
    return NodeProcess('-p', f'actuators:=[{", ".join(NAMES)}]',
                       '-p', f'record_dir:={record_dir}', *ros_args)


def tolerance(params, load_nm=0.0):
    """Return the largest |Com - theta| [rad] at rest: (|TLD| + friction) / stiffness.

    At rest the position loop's static stiffness G = Disp*GP*GM*Kp/KFB [N*m/rad] holds the
    load against the static friction (opposing the load), whatever the history.
    """
    stiffness = (params.displacement_m3_per_rad * params.pressure_gain_pa_per_m
                 * params.torque_motor_gain_nm_per_a * params.kp_a_per_rad
                 / params.feedback_stiffness_nm_per_m)
    friction = params.static_friction_nm + (1.0 / params.opposing_efficiency - 1.0) * abs(
        load_nm)
    return (abs(load_nm) + friction) / stiffness


def latest(states):
    return dict(zip(states[-1].name, states[-1].position)) if states else {}


def settled(states, targets, tolerances):
    positions = latest(states)
    return all(abs(positions.get(name, math.inf) - target) <= tolerances[name]
               for name, target in targets.items())


def statuses(diagnostics, suffix):
    return diagnostic_values(diagnostics[-1], suffix) if diagnostics else None


@pytest.fixture(scope='module')
def four_actuator_run(tmp_path_factory):
    """Record a real-time run of four actuators: every input path, bad inputs, changes."""
    tmp_path = tmp_path_factory.mktemp('four')
    reversible = preset('reversible')
    tolerances = {name: tolerance(reversible) for name in NAMES}
    with start_node(tmp_path) as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states')
        internal = probe.collect(JointState, 'actuator_states')
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        joint_commands = probe.publisher(JointState, 'joint_commands')
        commands = probe.publisher(Float64MultiArray, 'commands')
        load_torques = probe.publisher(Float64MultiArray, 'load_torques')
        joint_loads = probe.publisher(JointState, 'joint_loads')
        rudder_command = probe.publisher(Float64, 'rudder/command')
        probe.wait_for(lambda: states and internal, 20.0, 'the first joint_states')
        assert tuple(states[-1].name) == NAMES
        assert len(internal[-1].name) == len(INTERNAL_OUTPUTS) * len(NAMES)
        assert internal[-1].name[0] == 'left_aileron/friction_torque'

        # Four surfaces to four angles in one message.
        targets = dict(zip(NAMES, (0.10, -0.05, 0.20, -0.15)))
        joint_commands.publish(JointState(name=list(targets), position=list(targets.values())))
        probe.wait_for(lambda: settled(states, targets, tolerances), 20.0, 'four angles')

        # The same through Float64MultiArray, in actuators order, under loads.
        targets = dict(zip(NAMES, (-0.10, 0.05, 0.0, 0.15)))
        loads = dict(zip(NAMES, (2.0, -2.0, 0.0, 1.0)))
        load_torques.publish(Float64MultiArray(data=list(loads.values())))
        commands.publish(Float64MultiArray(data=list(targets.values())))
        loaded = {name: tolerance(reversible, loads[name]) for name in NAMES}
        probe.wait_for(lambda: settled(states, targets, loaded), 20.0, 'the array commands')

        # Bad values are rejected and counted; the rest of their message applies.
        joint_commands.publish(JointState(name=['left_aileron', 'nose_wheel', 'elevator'],
                                          position=[0.12, 0.3, math.nan]))
        commands.publish(Float64MultiArray(data=[0.1, 0.2]))  # 2 values for 4 actuators
        joint_loads.publish(JointState(name=['rudder'], effort=[0.0]))
        targets['left_aileron'] = 0.12
        loaded['rudder'] = tolerance(reversible)
        probe.wait_for(lambda: settled(states, targets, loaded), 20.0, 'the good value')
        probe.wait_for(lambda: statuses(diagnostics, ': inputs') and statuses(
            diagnostics, ': inputs')[2]['commands_rejected'] == '3', 10.0, '3 rejected')
        level, message, values = statuses(diagnostics, ': inputs')
        # 4 + 4 + 1 accepted commands (the unknown name and the NaN rejected, and the
        # wrong length: one message), loads 4 + 1
        assert (values['commands'], values['loads_rejected']) == ('9', '0'), values

        # Per-actuator parameters at runtime: validated with the rule, applied.
        results = probe.set_parameters('/eha', {'elevator.static_friction_nm': 0.5})
        assert not results[0].successful and 'dynamic_friction_nm' in results[0].reason
        results = probe.set_parameters('/eha', {'kp_a_per_rad': 0.08})
        assert not results[0].successful and 'set <actuator>.kp_a_per_rad' in results[0].reason
        results = probe.set_parameters('/eha', {'elevator.kp_a_per_rad': 0.08,
                                                'rudder.static_friction_nm': 2})
        assert all(r.successful for r in results), results
        assert probe.get_parameters('/eha', ['rudder.static_friction_nm']) == {
            'rudder.static_friction_nm': 2.0}

        # The rudder onto its + stop: it reports so, the others do not.
        rudder_command.publish(Float64(data=1.0))
        probe.wait_for(lambda: statuses(diagnostics, ': actuator rudder') and statuses(
            diagnostics, ': actuator rudder')[1] == 'on + end stop', 20.0, 'the rudder stop')
        for name in NAMES[:3]:
            assert statuses(diagnostics, f': actuator {name}')[1] == 'ok'
        assert node.stop(signal.SIGINT) == 0, node.output()
    path = run_bag_in(tmp_path)
    return path


def test_four_actuators_replay_bit_identically_and_each_alone_gives_the_same(
        four_actuator_run):
    path = four_actuator_run
    completed = replay(path)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'the run is reproduced' in completed.stdout
    check_windows(path)

    # Each actuator alone, on the inputs and parameter changes it got, is bit-identical
    # to what the node published for it: one actuator's stop does not disturb the others.
    run = read_run(path)
    together = replay_run(run)
    changes = [(step, changed) for step, _, changed in run.parameter_changes]
    for i, name in enumerate(NAMES):
        params = together.fleet.params[i]
        alone = ActuatorFleet(run.info.model, [run.info.actuator_set().parameter_sets(
            run.parameters)[i]], dt=run.info.dt_s)
        recorded = {q: run.outputs[f'{name}/{q}'] for q in QUANTITIES}
        states_alone = {q: [] for q in QUANTITIES}
        for k in range(run.steps):
            for step, changed in changes:
                mine = {key.split('.', 1)[1]: value for key, value in changed.items()
                        if key.startswith(name + '.')}
                if step == k and mine:
                    alone.set_params(0, alone.params[0].replace(**mine))
            alone.step(together.command[k, i:i + 1], together.load[k, i:i + 1])
            for q in QUANTITIES:
                states_alone[q].append(getattr(alone, q)[0])
        steps = run.output_steps - 1
        for q in QUANTITIES:
            assert (recorded[q] == [states_alone[q][s] for s in steps]).all(), (name, q)
        assert alone.params[0] == params
    assert together.fleet.end_stop[NAMES.index('rudder')] == 1
    # A what-if on one actuator changes that actuator only.
    completed = replay(path, '--set', 'rudder.static_friction_nm=3')
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'rudder.static_friction_nm=3.0' in completed.stdout
    what_if = replay_run(run, overrides={'rudder.static_friction_nm': 3.0})
    rudder = NAMES.index('rudder')
    for q in QUANTITIES:
        for i, name in enumerate(NAMES):
            if i != rudder:
                assert (what_if.states[q][:, i] == together.states[q][:, i]).all(), (name, q)
    assert (what_if.states['friction_torque'][:, rudder]
            != together.states['friction_torque'][:, rudder]).any()


def test_publish_clock_drives_a_sim_time_node_to_the_same_outputs(four_actuator_run, tmp_path):
    """The real-time run's inputs, in lock-step, into a sim-time node: identical outputs."""
    path = four_actuator_run
    with start_node(tmp_path, '-p', 'use_sim_time:=true') as node:
        completed = replay(path, '--publish', '--clock')
        assert completed.returncode == 0, completed.stdout + completed.stderr
        assert node.stop(signal.SIGINT) == 0, node.output()
    played = run_bag_in(tmp_path)
    a, b = read_run(path), read_run(played)
    assert b.info.sim_time and b.info.actuators == list(NAMES)
    for role, stream in a.inputs.items():
        assert b.inputs[role].data == stream.data, role
        assert b.inputs[role].steps_done == stream.steps_done, role
    # --publish plays the inputs, not the parameter changes: equal up to the first one.
    common = min(a.parameter_changes[0][0], b.steps)
    for key, values in a.outputs.items():
        if key not in ('stamp_ns', 'output_time_ns'):
            assert (values[a.output_steps <= common].tolist()
                    == b.outputs[key][b.output_steps <= common].tolist()), key


def test_a_best_effort_publisher_is_reported_and_connects_with_best_effort_inputs(tmp_path):
    """PX4-style sensor-data publishers: named on /diagnostics, served when asked for."""
    with start_node(tmp_path, '-p', 'record:=false') as node, RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        probe.node.create_publisher(Float64MultiArray, 'commands', qos_profile_sensor_data)
        probe.wait_for(lambda: statuses(diagnostics, ': inputs') and statuses(
            diagnostics, ': inputs')[2]['unmatched_publishers'], 20.0, 'the report')
        level, message, values = statuses(diagnostics, ': inputs')
        assert level == 1 and 'cannot connect' in message
        assert '/commands from /probe (best effort)' in values['unmatched_publishers']
        assert node.stop(signal.SIGINT) == 0
    with start_node(tmp_path, '-p', 'record:=false',
                    '-p', 'input_reliability:=best_effort') as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states')
        commands = probe.publisher(Float64MultiArray, 'commands', qos_profile_sensor_data)
        targets = dict(zip(NAMES, (0.05, 0.1, 0.15, 0.2)))
        tolerances = {name: tolerance(preset('reversible')) for name in NAMES}

        def sent_and_settled():
            commands.publish(Float64MultiArray(data=list(targets.values())))  # no retry
            return settled(states, targets, tolerances)   # of its own: a sample may be lost
        probe.wait_for(sent_and_settled, 20.0, 'following best-effort commands')
        assert node.stop(signal.SIGINT) == 0


@pytest.mark.parametrize('args, expected', [
    (('-p', 'actuators:=[a, a]'), 'actuators: must be names that do not repeat'),
    (('-p', 'actuators:=[a, 2b]'), 'actuators: must be names of a letter'),
    (('-p', 'actuators:=[a, b]', '-p', 'b.static_friction_nm:=0.5'),
     'parameter b.dynamic_friction_nm: must be <= static_friction_nm'),
    (('-p', 'actuators:=[a, b]', '-p', 'b.preset:=sticky'), 'b.preset: must be one of'),
    (('-p', 'actuators:=[a, b]', '-p', 'b.kp_a_per_radd:=0.1'),
     "did you mean 'b.kp_a_per_rad'"),
])
def test_bad_actuator_configurations_are_one_line_and_status_2(args, expected):
    with NodeProcess(*args) as node:
        assert node.wait() == 2, (args, node.output())
        lines = node.output().strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], (args, lines)


def test_the_aircraft_config_runs_seven_surfaces_with_their_own_parameters():
    with NodeProcess('--params-file', f'{REPO}/config/aircraft.yaml',
                     '-p', 'left_aileron.travel_limit_rad:=1') as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states')
        probe.wait_for(lambda: states, 20.0, 'joint_states')
        assert states[-1].name == ['left_aileron', 'right_aileron', 'left_elevator',
                                   'right_elevator', 'rudder', 'left_spoiler', 'right_spoiler']
        values = probe.get_parameters('/eha', [
            'left_aileron.travel_limit_rad', 'rudder.inertia_kg_m2',
            'left_spoiler.aiding_efficiency', 'left_aileron.aiding_efficiency',
            'per_actuator_topics'])
        # an integer for a double, the file's per-actuator value, the presets, the default
        assert list(values.values()) == [1.0, 0.002, preset('irreversible').aiding_efficiency,
                                         preset('reversible').aiding_efficiency, False]
        assert probe.node.count_publishers('/rudder/friction/torque') == 0
        assert node.stop(signal.SIGINT) == 0
