"""The managed node: every transition, what each state does, the rig's services, takes.

``eha_managed_node`` over real DDS, driven as a lifecycle manager drives it (the
lifecycle_msgs services), its run files and takes read back and replayed.
"""

import os
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.recording.run_file import read_run
from eha_ros.recording.run_recorder import RunRecorder
from eha_ros.ros.node import EhaNode
from eha_ros.sim.replay import replay_run, verify_run
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
import numpy as np
import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from ros_helpers import (diagnostic_values, node_env, NodeProcess, REPO, RosProbe,
                         wait_until)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

MANAGED = 'eha_ros.cli.managed_node'
T0_NS = 5 * 10 ** 9
STEP_NS = 1_000_000
BIT_IDENTICAL = 'every output bit-identical to the recording'


def _state(probe):
    return probe.call(GetState, '/eha/get_state', GetState.Request()).current_state.label


def _change(probe, label):
    request = ChangeState.Request(transition=Transition(label=label))
    return probe.call(ChangeState, '/eha/change_state', request).success


def _trigger(probe, name):
    return probe.call(Trigger, f'/eha/{name}', Trigger.Request())


def _replay(path):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', str(path)], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=120)


def _timing(diagnostics):
    """Return the values of the node's timing status in the newest /diagnostics."""
    for array in reversed(diagnostics):
        try:
            return diagnostic_values(array, 'eha: timing')[2]
        except KeyError:
            continue
    return None


def _inputs(diagnostics):
    for array in reversed(diagnostics):
        try:
            return diagnostic_values(array, 'eha: inputs')[2]
        except KeyError:
            continue
    return None


def _bags(directory):
    return sorted(p for p in os.listdir(directory)) if os.path.isdir(directory) else []


def test_every_transition_does_what_its_state_says_and_wrong_ones_are_refused(tmp_path):
    runs = tmp_path / 'runs'
    with RosProbe() as probe, NodeProcess('-p', f'record_dir:={runs}', module=MANAGED) as node:
        assert _state(probe) == 'unconfigured'
        # Refused in the wrong state, the state unchanged; nothing recorded yet.
        assert not _change(probe, 'activate')
        assert not _change(probe, 'deactivate')
        assert not _change(probe, 'no_such_transition')
        unknown = ChangeState.Request(transition=Transition(id=99))
        assert not probe.call(ChangeState, '/eha/change_state', unknown).success
        assert _state(probe) == 'unconfigured'
        answer = _trigger(probe, 'reset')
        assert not answer.success and answer.message == 'not configured'
        assert _bags(runs) == []
        # Parameters set while unconfigured are the ones configure checks and uses.
        results = probe.set_parameters('/eha', {'command_timeout_s': 30.0,
                                                'fault.seed': 3})
        assert all(result.successful for result in results)

        assert _change(probe, 'configure')
        assert _state(probe) == 'inactive'
        assert len(_bags(runs)) == 1  # the run file opened at configure
        joint_states = probe.collect(JointState, '/joint_states')
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        command = probe.publisher(Float64, '/command')
        # Inactive: an input is taken and dropped (counted), the model does not step.
        command.publish(Float64(data=0.3))
        assert command.wait_for_all_acked(Duration(seconds=10))
        probe.wait_for(lambda: (_inputs(diagnostics) or {}).get('taken_inactive') == '1',
                       10.0, 'the inactive input counted')
        timing = _timing(diagnostics)
        assert timing['lifecycle_state'] == 'inactive' and timing['steps'] == '0'
        assert joint_states == []
        # A parameter set while inactive is accepted and applied before the first step.
        results = probe.set_parameters('/eha', {'fault.friction_factor': 1.5})
        assert results[0].successful, results[0].reason

        assert not _change(probe, 'configure')  # refused: configured already
        assert _change(probe, 'activate')
        assert _state(probe) == 'active'
        probe.wait_for(lambda: joint_states, 10.0, 'joint_states once active')
        assert joint_states[0].position[0] == 0.0  # the dropped 0.3 rad never applied
        command.publish(Float64(data=0.2))
        probe.wait_for(lambda: joint_states[-1].position[0] > 0.15, 10.0, 'the surface moving')
        assert _trigger(probe, 'reset').success
        probe.wait_for(lambda: abs(joint_states[-1].position[0]) < 1e-9, 10.0, 'the reset')
        command.publish(Float64(data=-0.1))
        probe.wait_for(lambda: joint_states[-1].position[0] < -0.05, 10.0, 'moving again')
        assert _trigger(probe, 'clear_faults').success
        assert probe.get_parameters('/eha', ['fault.friction_factor']) == {
            'fault.friction_factor': 1.0}

        assert _change(probe, 'deactivate')
        assert _state(probe) == 'inactive'
        count = len(diagnostics)
        probe.wait_for(lambda: len(diagnostics) > count, 10.0, 'a report once inactive')
        timing = _timing(diagnostics)
        assert timing['lifecycle_state'] == 'inactive' and int(timing['steps']) > 0
        count = len(diagnostics)
        probe.wait_for(lambda: len(diagnostics) >= count + 2, 10.0, 'two more reports')
        assert _timing(diagnostics)['steps'] == timing['steps']  # stepping stopped
        published = len(joint_states)
        assert not _change(probe, 'deactivate')
        assert _state(probe) == 'inactive'

        assert _change(probe, 'cleanup')
        assert _state(probe) == 'unconfigured'
        assert len(joint_states) == published
        first = runs / _bags(runs)[0]
        assert _change(probe, 'configure')  # a second run file
        assert len(_bags(runs)) == 2
        assert _change(probe, 'shutdown')
        assert _state(probe) == 'finalized'
        assert node.stop() == 0, node.output()
    replayed = _replay(first)
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    assert BIT_IDENTICAL in replayed.stdout
    run = read_run(str(first))
    # (The deactivation came after the last step: it acts on none, as an input would.)
    assert [kind for _, kind, _, _ in run.events] == ['activate', 'reset']
    (reset_step,) = [step for step, kind, _, _ in run.events if kind == 'reset']
    assert (f'resets and lifecycle transitions: activate before step 1, reset before step '
            f'{reset_step + 1}') in replayed.stdout
    assert run.parameters['fault.friction_factor'] == 1.0
    assert run.parameters['command_timeout_s'] == 30.0
    assert run.parameters['fault.seed'] == 3
    changed = [changes for _, _, changes in run.parameter_changes]
    assert {'fault.friction_factor': 1.5} in changed
    assert any(c.get('fault.friction_factor') == 1.0 for c in changed)  # cleared
    # Configured, shut down unstepped: complete, and replay says there is nothing to compare.
    second = read_run(str(runs / _bags(runs)[1]))
    assert second.closed and second.node_steps == 0
    assert 'nothing to compare' in _replay(second.path).stdout


def test_a_refused_configure_leaves_the_node_unconfigured_with_the_reason():
    with RosProbe() as probe, NodeProcess('-p', 'model:=third_order', '-p', 'record:=false',
                                          module=MANAGED) as node:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        assert not _change(probe, 'configure')
        assert _state(probe) == 'unconfigured'
        # Repeated every second while unconfigured: a late subscriber sees it too.
        probe.wait_for(lambda: diagnostics and diagnostics[-1].status[0].level == b'\x02',
                       10.0, 'the lifecycle status saying why')
        level, message, values = diagnostic_values(diagnostics[-1], 'eha: lifecycle')
        assert level == 2 and 'model' in message and 'third_order' in message
        assert values['lifecycle_state'] == 'unconfigured'
        assert node.stop() == 0
        assert 'configure refused' in node.output() and 'Traceback' not in node.output()


@pytest.mark.parametrize('state', ['unconfigured', 'inactive', 'active'])
def test_sigint_in_every_state_exits_0_leaving_a_complete_run_file(tmp_path, state):
    runs = tmp_path / 'runs'
    with RosProbe() as probe, NodeProcess('-p', f'record_dir:={runs}', module=MANAGED) as node:
        for label in {'unconfigured': [], 'inactive': ['configure'],
                      'active': ['configure', 'activate']}[state]:
            assert _change(probe, label)
        assert _state(probe) == state
        if state == 'active':
            joint_states = probe.collect(JointState, '/joint_states')
            probe.wait_for(lambda: len(joint_states) > 10, 10.0, 'steps')
        assert node.stop(signal.SIGINT) == 0, node.output()
        assert 'Traceback' not in node.output()
    if state == 'unconfigured':
        assert _bags(runs) == []
        return
    (bag,) = _bags(runs)
    run = read_run(str(runs / bag))
    assert run.closed
    replayed = _replay(runs / bag)
    if state == 'inactive':  # never stepped: complete, with nothing to compare
        assert run.node_steps == 0 and 'nothing to compare' in replayed.stdout
    else:
        assert run.node_steps > 10
        assert replayed.returncode == 0, replayed.stdout + replayed.stderr


def _play(*args):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.scenario', *args], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=120)


def _step_response(path):
    """Return the replayed angle from the first command up to the first load (one actuator).

    The scenario's command is one step at t = 0 and its load 0 until 0.5 s: over those
    steps every input the node applied is the same, so a node at its initial conditions
    gives the same angles step for step, whenever the command arrived.
    """
    replay = replay_run(read_run(str(path)))
    command, load = replay.command[:, 0], replay.load[:, 0]
    first = int(np.flatnonzero(command != 0.0)[0])
    loaded = np.flatnonzero(load != 0.0)
    end = int(loaded[0]) if len(loaded) else len(load)
    assert end - first > 200, (first, end)
    return replay.states['angle'][first:end, 0]


def test_three_scenarios_on_one_node_with_takes_give_what_a_fresh_node_gives(tmp_path):
    """Cases paper_fig4, slew_and_stops, paper_fig4 on one node, each a take; then fresh."""
    runs, fresh_runs = tmp_path / 'runs', tmp_path / 'fresh'
    cases = [('paper_fig4', 'case_1'), ('slew_and_stops', 'case_2'), ('paper_fig4', 'case_3')]
    with NodeProcess('-p', f'record_dir:={runs}', module=MANAGED) as node:
        for scenario, take in cases:
            played = _play(scenario, '--managed', '--take', take)
            assert played.returncode == 0, played.stdout + played.stderr + node.output()
        assert node.stop() == 0, node.output()
    with NodeProcess('-p', f'record_dir:={fresh_runs}', module=MANAGED) as node:
        played = _play('paper_fig4', '--managed', '--take', 'fresh')
        assert played.returncode == 0, played.stdout + played.stderr + node.output()
        assert node.stop() == 0, node.output()
    whole = [name for name in _bags(runs) if not name.startswith('case_')]
    assert len(whole) == 1 and sorted(set(_bags(runs)) - set(whole)) == [
        'case_1', 'case_2', 'case_3']
    for name in _bags(runs):
        replayed = _replay(runs / name)
        assert replayed.returncode == 0 and BIT_IDENTICAL in replayed.stdout, replayed.stdout
    # Each take is a run from the initial conditions (replay starts from them), and the
    # whole run holds every step, the takes' resets among them.
    run = read_run(str(runs / whole[0]))
    assert [kind for _, kind, _, _ in run.events] == [
        'reset', 'activate', 'deactivate'] * 2 + ['reset', 'activate']
    assert run.closed and run.node_steps == run.steps and len(run.output_steps) == run.steps
    # Replayed in windows of 500 steps: the resets and transitions wait for their window.
    verification, _ = verify_run(str(runs / whole[0]), window_steps=500)
    assert verification.windows > 3 and len(verification.events) == 8
    assert all(count == 0 for _, count in verification.report.values()), verification.report
    take_steps = [read_run(str(runs / take)).steps for _, take in cases]
    assert sum(take_steps) <= run.steps
    fresh = _step_response(fresh_runs / 'fresh')
    for take in ('case_1', 'case_3'):
        angles = _step_response(runs / take)
        n = min(len(angles), len(fresh))
        np.testing.assert_array_equal(angles[:n], fresh[:n])
    # The second case, from the slew's end stop, starts at rest at 0 too.
    case_2 = replay_run(read_run(str(runs / 'case_2')))
    assert case_2.states['angle'][0, 0] == 0.0


def test_a_take_needs_a_managed_emulator_and_a_plain_name():
    for args in (['paper_fig4', '--take', 'a'], ['paper_fig4', '--managed', '--take', '../a'],
                 ['paper_fig4', '--reset']):
        played = _play(*args)
        assert played.returncode == 2, played.stderr
        assert played.stderr.count('\n') == 1 and 'Traceback' not in played.stderr
    with NodeProcess() as node:  # an unmanaged node has no lifecycle services
        played = _play('paper_fig4', '--managed', '--wait', '2')
        assert played.returncode == 1
        assert 'eha_managed_node' in played.stdout + played.stderr
        node.stop()


def test_under_sim_time_an_activation_steps_from_the_next_clock_not_the_time_inactive(
        context, tmp_path):
    """In-process: /clock runs on while inactive; the steps resume, never catch it up."""
    path = tmp_path / 'run.mcap'
    node = EhaNode(context=context, managed=True,
                   on_configure=lambda n: n.attach_recorder(RunRecorder(path, threaded=False)),
                   parameter_overrides=[Parameter('use_sim_time', value=True)])
    source = rclpy.create_node('clock_source', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(source)
    clock = source.create_publisher(Clock, '/clock', 10)

    def spin():
        executor.spin_once(timeout_sec=0.01)

    def clock_at(time_ns, condition, what):
        """Publish /clock at ``time_ns`` until ``condition()`` (the node's tick ran)."""
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(time_ns, 10 ** 9)

        def published():
            clock.publish(message)
            spin()
            return condition()
        wait_until(published, 10.0, spin, what)

    def anchored_at(time_ns):
        return lambda: node.stepper.step_time_ns(node.fleet.steps) == time_ns

    def steps_are(steps):
        return lambda: node.fleet.steps == steps

    try:
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        wait_until(lambda: clock.get_subscription_count() > 0, 10.0, spin, 'matching /clock')
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        clock_at(T0_NS, anchored_at(T0_NS), 'the lock anchored')
        clock_at(T0_NS + 20 * STEP_NS, steps_are(20), '20 steps')
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        later = T0_NS + 70 * STEP_NS  # 50 ms inactive
        clock_at(later, lambda: node.get_clock().now().nanoseconds == later, 'the clock on')
        assert node.fleet.steps == 20
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        clock_at(T0_NS + 71 * STEP_NS, anchored_at(T0_NS + 71 * STEP_NS), 'anchored again')
        clock_at(T0_NS + 76 * STEP_NS, steps_are(25), '5 more steps, none caught up')
        assert node.trigger_shutdown() == TransitionCallbackReturn.SUCCESS
    finally:
        executor.shutdown()
        source.destroy_node()
        node.destroy_node()
    run = read_run(str(path))
    assert run.closed and run.steps == 25
    assert [(step, kind) for step, kind, _, _ in run.events] == [
        (0, 'activate'), (20, 'deactivate'), (20, 'activate')]
    assert all(count == 0 for _, count in verify_run(str(path))[0].report.values())
