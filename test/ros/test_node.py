"""The eha node as a process over real DDS: stepping, physics on the topics, bad input, exit."""

import math
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.model.outputs import OUTPUT_TOPICS as TABLE_TOPICS
from eha_ros.model.parameters import EhaParameters, preset
from eha_ros.recording.run_file import read_run
from eha_ros.ros.diagnostics import CLOCK_LOCKED, CLOCK_STATE_KEY, CLOCK_WAITING
import pytest
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message
from ros_helpers import diagnostic_values, message_class, NodeProcess, RosProbe
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

# Every output topic of the outputs table, with its message class.
OUTPUT_TOPICS = {topic.topic: message_class(topic.msg_type) for topic in TABLE_TOPICS}
STARTUP_S = 20.0


@pytest.fixture
def probe():
    with RosProbe() as ros:
        yield ros


def wait_running(probe, states, node='eha', count=20):
    probe.wait_for(lambda: len(states) >= count, STARTUP_S, f'{node} publishing')


def stamp_ns(msg):
    return msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec


def latest_diagnostics(probe, diagnostics, condition, timeout_s=5.0):
    """Wait for a /diagnostics message satisfying ``condition``; return it."""
    probe.wait_for(lambda: diagnostics and condition(diagnostics[-1]), timeout_s,
                   'matching /diagnostics')
    return diagnostics[-1]


def test_a_step_command_settles_at_the_command_in_a_namespace(probe):
    command = 0.2  # rad
    with NodeProcess('--params-file', 'config/eha.yaml', '-r', '__ns:=/left_tab') as node:
        states = probe.collect(JointState, '/left_tab/joint_states', qos=1000)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        wait_running(probe, states)
        publisher = probe.publisher(Float64, '/left_tab/command')
        publisher.publish(Float64(data=command))
        probe.wait_for(lambda: abs(states[-1].position[0] - command) < 0.5 * command,
                       5.0, 'the actuator moving to the command')
        start = stamp_ns(states[-1])
        # one second of model time after it reached half way: far past the ~0.15 s settling
        probe.wait_for(lambda: stamp_ns(states[-1]) - start > 10 ** 9, 10.0, '1 s of steps')
        final = states[-1]
        assert states[0].name == ['eha']
        # settled: within the 2 % band of the step, and at rest
        assert abs(final.position[0] - command) <= 0.02 * command
        assert final.velocity[0] == 0.0
        # stamps: consecutive steps 1 ms apart (model time), catch-up steps included
        gaps = {stamp_ns(b) - stamp_ns(a) for a, b in zip(states[-500:-1], states[-499:])}
        assert gaps == {1_000_000}
        level, _, values = diagnostic_values(
            latest_diagnostics(probe, diagnostics, lambda d: d.status), 'timing')
        assert diagnostics[-1].status[0].name.startswith('/left_tab/eha:')
        assert values['model'] == 'first_order'
        assert node.stop(signal.SIGINT) == 0


def test_a_load_beyond_breakaway_backdrives_the_stuck_actuator_as_friction_says(probe):
    params = EhaParameters()  # reversible defaults, as config/eha.yaml
    # At rest at the command (Cor = 0, XS = 0) the active torque is -TLD; a positive load
    # aids the impending negative motion, so FR = TFRs0 + (1 - EtAJ)|TLD| and breakaway is
    # at TLD = TFRs0 / EtAJ.
    breakaway = params.static_friction_nm / params.aiding_efficiency
    with NodeProcess('--params-file', 'config/eha.yaml') as node:
        states = probe.collect(JointState, '/joint_states', qos=1000)
        stuck = probe.collect(Bool, '/friction/stuck', qos=1000)
        aiding = probe.collect(Bool, '/friction/aiding', qos=1000)
        wait_running(probe, states)
        load = probe.publisher(Float64, '/load_torque')

        load.publish(Float64(data=0.9 * breakaway))
        probe.wait_for(lambda: aiding and aiding[-1].data, 5.0, 'aiding under the load')
        held = len(states)
        probe.wait_for(lambda: len(states) > held + 200, 5.0, '200 steps under the load')
        assert all(s.position[0] == 0.0 for s in states)
        assert all(m.data for m in stuck[held:])

        load.publish(Float64(data=2.0 * breakaway))
        probe.wait_for(lambda: states[-1].position[0] < 0.0, 5.0, 'backdriven')
        moved = len(stuck)
        probe.wait_for(lambda: len(stuck) > moved + 5, 5.0, 'more steps')
        assert not all(m.data for m in stuck[moved - 1:])  # broke away
        assert aiding[-1].data

        # a negative load aids the impending positive motion: the flag follows the sign
        load.publish(Float64(data=-0.9 * breakaway))
        probe.wait_for(lambda: not states[-1].velocity[0] and aiding[-1].data
                       and stuck[-1].data, 5.0, 'held again, the load aiding')
        assert node.stop(signal.SIGTERM) == 0


def test_the_irreversible_preset_holds_any_load(probe):
    params = preset('irreversible')
    assert params.aiding_efficiency <= 0.0
    with NodeProcess('--params-file', 'config/eha.yaml', '-p', 'preset:=irreversible') as node:
        states = probe.collect(JointState, '/joint_states', qos=1000)
        wait_running(probe, states)
        load = probe.publisher(Float64, '/load_torque')
        for torque in (10.0, -10.0, 0.9 * params.stall_torque):
            mark = len(states)
            load.publish(Float64(data=torque))
            probe.wait_for(lambda: len(states) > mark + 300, 5.0, '300 steps under load')
        assert {s.position[0] for s in states} == {0.0}
        assert {s.velocity[0] for s in states} == {0.0}
        assert node.stop() == 0


def run_lock_step(probe, schedule, steps, t0_ns=7 * 10 ** 9, dt_ns=10 ** 6):
    """Drive a sim-time node tick by tick; return every output topic's raw messages."""
    with NodeProcess('--params-file', 'config/eha.yaml', '-p', 'use_sim_time:=true') as node:
        raw = {topic: probe.collect(msg_type, '/' + topic, qos=1000, raw=True)
               for topic, msg_type in OUTPUT_TOPICS.items()}
        states = probe.collect(JointState, '/joint_states', qos=1000)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        inputs = {'command': probe.publisher(Float64, '/command'),
                  'load_torque': probe.publisher(Float64, '/load_torque')}
        clock = probe.publisher(Clock, '/clock')
        for topic in OUTPUT_TOPICS:
            probe.wait_for_publisher('/' + topic)

        def clock_message(time_ns):
            message = Clock()
            message.clock.sec, message.clock.nanosec = divmod(time_ns, 10 ** 9)
            return message

        def publish_clock_until(time_ns, condition, what, patience_s=0.5):
            # /clock is best effort, depth 1 (rclpy's TimeSource): publish again until seen
            for _ in range(10):
                clock.publish(clock_message(time_ns))
                try:
                    probe.wait_for(condition, patience_s, what)
                    return
                except AssertionError:
                    pass
            raise AssertionError(f'{what}: not seen at /clock {time_ns} ns\n{node.output()}')

        def timing(key):
            return diagnostics and diagnostic_values(diagnostics[-1], 'timing')[2][key]

        def anchored():
            return diagnostics and diagnostic_values(diagnostics[-1], 'timing')[2][
                CLOCK_STATE_KEY] == CLOCK_LOCKED

        probe.wait_for(lambda: diagnostics, 10.0, 'the first /diagnostics')
        assert diagnostic_values(diagnostics[-1], 'timing')[2][CLOCK_STATE_KEY] == (
            CLOCK_WAITING)
        publish_clock_until(t0_ns, anchored, 'anchored on the first /clock', 1.2)
        for k in range(1, steps + 1):
            for topic, value in schedule.get(k, {}).items():
                inputs[topic].publish(Float64(data=value))
                # acknowledged = in the node's reader before the clock moves on
                assert inputs[topic].wait_for_all_acked(Duration(seconds=5))
            publish_clock_until(t0_ns + k * dt_ns, lambda: len(states) >= k, f'step {k}')
        probe.wait_for(lambda: all(len(m) == steps for m in raw.values()), 5.0, 'all outputs')
        assert [stamp_ns(s) for s in states] == [t0_ns + k * dt_ns for k in
                                                 range(1, steps + 1)]
        # a clock jumping back: counted; the model continues from its state
        publish_clock_until(t0_ns, lambda: timing('clock_jumps_back') == '1',
                            'the jump back counted', 1.2)
        publish_clock_until(t0_ns + dt_ns, lambda: len(states) > steps, 'a step after it')
        assert stamp_ns(states[-1]) == t0_ns + dt_ns
        assert all(math.isfinite(x) for x in states[-1].position)
        assert node.stop() == 0
    return {topic: [bytes(m) for m in messages[:steps]] for topic, messages in raw.items()}


def test_sim_time_lock_step_is_bit_identical_across_runs(probe):
    schedule = {5: {'command': 0.3}, 120: {'load_torque': 8.0}, 200: {'command': -0.1},
                201: {'load_torque': -3.0}}
    first = run_lock_step(probe, schedule, 260)
    second = run_lock_step(probe, schedule, 260)
    assert first == second
    # the inputs did take effect: the actuator moved, and with the load, reversed
    angles = [deserialize_message(m, JointState).position[0] for m in first['joint_states']]
    assert max(angles) > 0.1 and angles[-1] < max(angles)


def test_bad_inputs_and_parameter_updates_are_rejected_counted_and_harmless(probe):
    with NodeProcess('--params-file', 'config/eha.yaml') as node:
        states = probe.collect(JointState, '/joint_states', qos=1000)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        wait_running(probe, states)
        command = probe.publisher(Float64, '/command')
        load = probe.publisher(Float64, '/load_torque')
        command.publish(Float64(data=0.1))
        for bad in (math.nan, math.inf, -math.inf):
            command.publish(Float64(data=bad))
            load.publish(Float64(data=bad))

        results = probe.set_parameters('/eha', {
            'dynamic_friction_nm': 2.0,        # > static_friction_nm
            'opposing_efficiency': 1.5,        # EtOJ > 1
            'rate': 2000.0,                    # read-only
            'inertia_kg_m2': 0.0,              # must be > 0
            'spool_rate_gain_per_s': 1.0e308,  # within its range, but no step can run
            'feedback_stiffness_nm_per_m': 1.0e308,  # likewise (GSV = GM/KFB underflows)
            'kp_a_per_rad': 0.06,              # valid
        })
        assert [r.successful for r in results] == [False] * 6 + [True]
        assert 'static_friction_nm' in results[0].reason
        assert 'rate' in results[2].reason
        assert 'inertia_kg_m2' in results[3].reason
        assert 'spool_rate_gain_per_s' in results[4].reason
        assert 'feedback_stiffness_nm_per_m' in results[5].reason
        current = probe.get_parameters('/eha', ['dynamic_friction_nm', 'opposing_efficiency',
                                                'rate', 'kp_a_per_rad'])
        assert current == {'dynamic_friction_nm': 1.0, 'opposing_efficiency': 0.905,
                           'rate': 1000.0, 'kp_a_per_rad': 0.06}

        diag = latest_diagnostics(
            probe, diagnostics,
            lambda d: diagnostic_values(d, 'inputs')[2]['parameters_rejected'] == '6'
            and diagnostic_values(d, 'inputs')[2]['loads_rejected'] == '3', 5.0)
        level, message, values = diagnostic_values(diag, 'inputs')
        assert values['commands_rejected'] == '3' and values['commands'] == '1'
        assert values['parameters_applied'] == '1'
        # still publishing, finite, and the last good command kept: it settles at 0.1 rad
        mark = len(states)
        probe.wait_for(lambda: len(states) > mark + 1000, 10.0, 'the node still stepping')
        assert all(math.isfinite(s.position[0]) for s in states)
        assert abs(states[-1].position[0] - 0.1) <= 0.002
        assert node.stop(signal.SIGTERM) == 0


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_the_node_exits_zero_on_signal(probe, sig):
    with NodeProcess() as node:
        states = probe.collect(JointState, '/joint_states', qos=100)
        wait_running(probe, states)
        assert node.stop(sig) == 0, node.output()


# Serial: it bounds a wall-clock time (the stop within 5 s) of a node that keeps a core busy.
@pytest.mark.serial
def test_a_stop_request_ends_the_heaviest_allowed_node_promptly_with_its_file_closed(
        probe, tmp_path):
    # The most work a step may take: the second-order model at nearly the sub-step limit
    # (9 893 of 10 000 sub-steps per 1 ms step), recording on. A stop request is checked
    # between two callbacks, and a tick runs at most 1 s of catch-up steps of bounded
    # work, so the node must end within 1 s of CPU; 5 s of wall time allows for a loaded
    # shared machine without letting a hang (the old behaviour: SIGKILL needed) pass.
    with NodeProcess('-p', 'model:=second_order', '-p', 'inertia_kg_m2:=2.8e-6',
                     '-p', f'record_dir:={tmp_path}') as node:
        states = probe.collect(JointState, '/joint_states', qos=100)
        wait_running(probe, states)
        began = time.monotonic()
        assert node.stop(signal.SIGINT, timeout_s=5.0) == 0, node.output()
        stopped_s = time.monotonic() - began
    assert stopped_s < 5.0
    (path,) = tmp_path.iterdir()  # the run's bag directory
    run = read_run(path)
    assert run.closed and run.steps > 0


@pytest.mark.parametrize('sim_time', [False, True])
def test_use_sim_time_is_read_only_at_runtime(probe, sim_time):
    """set_parameters on use_sim_time (as ``ros2 param set``) is refused with the reason."""
    with NodeProcess('--params-file', 'config/eha.yaml',
                     '-p', f'use_sim_time:={str(sim_time).lower()}') as node:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        probe.wait_for(lambda: diagnostics, STARTUP_S, 'the node running')
        (result,) = probe.set_parameters('/eha', {'use_sim_time': not sim_time})
        assert result.successful is False
        assert 'use_sim_time is read-only at runtime' in result.reason
        assert probe.get_parameters('/eha', ['use_sim_time']) == {'use_sim_time': sim_time}
        count = len(diagnostics)
        probe.wait_for(lambda: len(diagnostics) > count, 5.0, 'the next /diagnostics')
        _, _, timing = diagnostic_values(diagnostics[-1], 'timing')
        assert timing['clock'] == ('sim time (/clock)' if sim_time else 'steady')
        _, _, inputs = diagnostic_values(diagnostics[-1], 'inputs')
        assert inputs['parameters_rejected'] == '1'
        assert node.stop() == 0
