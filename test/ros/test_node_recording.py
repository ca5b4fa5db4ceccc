"""eha_node records every run to MCAP: real nodes over real DDS, files read by three readers.

Each test starts real ``eha_node`` processes (ROS_DOMAIN_ID per session, localhost
discovery), drives them from an in-process probe, stops them with SIGINT (or SIGKILL),
and checks the run file: all three independent readers decode every message, the inputs
are the bytes that were sent, the outputs the bytes the probe received, and
``eha_replay`` reproduces the run bit-identically, in real time (with forced catch-up
steps) and under sim time. ``eha_replay --publish`` drives a fresh node from a recording.
"""

import json
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.model.layout import KP
from eha_ros.model.parameters import preset
from eha_ros.recording.bag_directory import bag_parts, METADATA_FILE
from eha_ros.recording.cdr import decode_joint_state_fields, encode_float64
from eha_ros.recording.run_file import read_run
from eha_ros.recording.run_stream import iter_run
from eha_ros.ros.replay_player import publish_run
from eha_ros.sim.replay import input_events
from mcap_readers import read_with_all_readers, read_with_foxglove
import pytest
from rclpy.duration import Duration
from ros_helpers import (clock_locked, diagnostic_values, node_env, NodeProcess, REPO, RosProbe,
                         run_bag_in, STALLING_SUBSCRIBER, wait_until)
from rosgraph_msgs.msg import Clock
from run_windows import check_windows
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

NODE_MODULE = os.environ.get('EHA_TEST_NODE_MODULE', 'eha_ros.cli.node')
# Held commands [rad] and how many output steps each is held (long enough to settle).
HELD_COMMANDS = ((0.10, 350), (-0.05, 300), (0.20, 350))
# A burst of commands a few steps apart: several arrive within one model step's batch.
BURST = tuple(0.01 * k for k in range(1, 13))
SIM_T0_NS = 100 * 10 ** 9


def start_node(record_dir, *ros_args):
    return NodeProcess('-p', f'record_dir:={record_dir}', *ros_args, module=NODE_MODULE)


def run_file_in(directory, timeout_s=10.0):
    """Return the run's bag directory in ``directory``, once it is there."""
    path = run_bag_in(directory, timeout_s)
    wait_until(lambda: os.path.exists(os.path.join(path, METADATA_FILE)), timeout_s,
               what=f'{path}/{METADATA_FILE}')
    return path


def replay(*args, timeout_s=120):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', *map(str, args)],
                          cwd=REPO, env=node_env(), capture_output=True, text=True,
                          timeout=timeout_s)


def logging_status(diagnostics):
    for array in reversed(diagnostics):
        try:
            return diagnostic_values(array, ': logging')
        except KeyError:
            continue
    return None


def wait_steps(probe, received, count):
    target = len(received) + count
    probe.wait_for(lambda: len(received) >= target, 20.0, f'{count} more joint_states')


def assert_readers_decode_everything(path):
    """Read every part of the run at ``path`` with every reader; return the topic counts."""
    counts = {}
    for part in bag_parts(path):
        part_counts = None
        for name, result in read_with_all_readers(part).items():
            assert result['errors'] == [], (part, name)
            assert result['complete'], (part, name)
            topic_counts = {topic: entry['count'] for topic, entry in result['topics'].items()
                            if entry['count']}
            part_counts = part_counts or topic_counts
            assert topic_counts == part_counts, (part, name)
        for topic, count in part_counts.items():
            counts[topic] = counts.get(topic, 0) + count
    return counts


def is_subsequence(part, whole):
    iterator = iter(whole)
    return all(any(item == candidate for candidate in iterator) for item in part)


@pytest.fixture(scope='module')
def real_time_run(tmp_path_factory):
    """Record a real-time run with jitter, a forced catch-up, bad inputs, parameters."""
    directory = tmp_path_factory.mktemp('real_time')
    sent_commands = []
    with start_node(directory) as node, RosProbe() as probe:
        received = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        # A history deep enough for the burst: a reliable writer keeping only the last 10
        # drops an unacknowledged message when a slow reader lags (seen here: 16 of 17).
        command = probe.publisher(Float64, 'command', qos=100)
        load = probe.publisher(Float64, 'load_torque', qos=100)
        probe.wait_for(lambda: len(received) > 0, 20.0, 'the first joint_states')

        def send(publisher, value, log=None):
            publisher.publish(Float64(data=value))
            if log is not None:
                log.append(value)

        send(load, 2.0)
        for value, hold in HELD_COMMANDS:
            send(command, value, sent_commands)
            wait_steps(probe, received, hold)
        for k, value in enumerate(BURST):
            send(command, value, sent_commands)
            if k % 3 == 2:
                wait_steps(probe, received, 1 + k % 4)
        send(command, math.nan, sent_commands)  # rejected: not finite
        # Force catch-up steps: the node stopped for 60 ms must run them in one batch.
        node.process.send_signal(signal.SIGSTOP)
        time.sleep(0.06)  # the length of the stall, not a wait for a condition
        node.process.send_signal(signal.SIGCONT)
        results = probe.set_parameters('/eha', {'kp_a_per_rad': 0.08, 'publish_divider': 3})
        assert all(r.successful for r in results)
        wait_steps(probe, received, 60)
        results = probe.set_parameters('/eha', {'publish_divider': 1,
                                                'static_friction_nm': 0.5})
        assert results[1].successful is False  # TFRd0 <= TFRs0 violated: rejected
        send(load, -3.0)
        send(command, 0.0, sent_commands)
        wait_steps(probe, received, 300)
        probe.wait_for(lambda: logging_status(diagnostics) is not None, 10.0, 'logging status')
        status = logging_status(diagnostics)
        assert node.stop(signal.SIGINT) == 0, node.output()
        path = run_file_in(directory)
    return {'path': path, 'received': list(received), 'commands': sent_commands,
            'status': status}


def test_real_time_run_file_holds_every_message_for_all_three_readers(real_time_run):
    path = real_time_run['path']
    counts = assert_readers_decode_everything(path)
    run = read_run(path)
    assert run.closed and run.complete
    assert counts['/command'] == len(real_time_run['commands'])
    commands = run.inputs['command'].values()
    sent = real_time_run['commands']
    assert [v for v in commands if v is not None] == [v for v in sent if math.isfinite(v)]
    assert commands.count(None) == 1
    # Every joint_states the probe received is in the file, in order, byte for byte,
    # including the last one before SIGINT: nothing is lost at a clean shutdown.
    from mcap.reader import make_reader
    recorded = []
    for part in bag_parts(path):
        with open(part, 'rb') as stream:
            recorded += [m.data for _, c, m in make_reader(stream).iter_messages(
                topics=['/joint_states'], log_time_order=False)]
    assert is_subsequence(real_time_run['received'], recorded)
    assert real_time_run['received'][-1] in recorded[-400:]
    # The forced stall shows as catch-up: several steps published with one log time.
    times = run.outputs['output_time_ns']
    assert max(int((times == t).sum()) for t in set(times.tolist())) >= 20
    # publish_divider 3 for a while: output steps with gaps of 3.
    assert 3 in set((run.output_steps[1:] - run.output_steps[:-1]).tolist())
    # SetParameters applies one parameter at a time: one change each; the rejected one
    # is not there.
    assert [c for _, _, c in run.parameter_changes] == [
        {'kp_a_per_rad': 0.08}, {'publish_divider': 3}, {'publish_divider': 1}]
    level, message, values = real_time_run['status']
    assert level == 0, message
    assert values['bag'] == os.path.abspath(path)
    assert values['file'] == os.path.abspath(bag_parts(path)[-1])  # the part being written
    assert int(values['messages_written']) > 0 and int(values['bytes']) > 0


def _layout_leaves(node):
    """Return the panel ids of a Foxglove layout tree (a panel id or a split)."""
    if isinstance(node, str):
        return [node]
    return _layout_leaves(node['first']) + _layout_leaves(node['second'])


def _field(message, path):
    """Return the value at a Foxglove message path's field part (``position[0]``)."""
    for part in path.split('.'):
        name, _, index = part.partition('[')
        message = getattr(message, name)
        if index:
            message = message[int(index.rstrip(']'))]
    return message


def test_the_foxglove_layout_shows_topics_and_fields_a_real_run_has(real_time_run):
    """config/foxglove/eha_run.json: every plotted path resolves to a number in the run."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(os.path.join(REPO, 'config', 'foxglove', 'eha_run.json')) as stream:
        layout = json.load(stream)
    panels = layout['configById']
    assert sorted(_layout_leaves(layout['layout'])) == sorted(panels)
    first = {}
    for part in bag_parts(real_time_run['path']):
        with open(part, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, decoded in reader.iter_decoded_messages():
                first.setdefault(channel.topic, decoded)
    paths = [path['value'] for panel in panels.values() for path in panel.get('paths', ())]
    assert len(paths) >= 10
    for path in paths:
        topic, _, field = path.partition('.')
        assert topic in first, path
        value = _field(first[topic], field)
        assert isinstance(value, (bool, float)) and math.isfinite(value), path
    assert {panel['topicToRender'] for panel in panels.values() if 'topicToRender' in panel} \
        <= set(first)


def test_real_time_run_replays_bit_identically(real_time_run):
    completed = replay(real_time_run['path'])
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'every output bit-identical' in completed.stdout
    assert '(1 rejected, 0 undecodable)' in completed.stdout
    assert '3 parameter change(s)' in completed.stdout
    check_windows(real_time_run['path'])


def test_publish_drives_a_fresh_node_with_the_recorded_timing(real_time_run, tmp_path):
    """--publish --rate 2: the new node follows the commands, twice as fast."""
    original = read_run(real_time_run['path'])
    with start_node(tmp_path) as node, RosProbe() as probe:
        received = probe.collect(JointState, 'joint_states', raw=True)
        probe.wait_for(lambda: len(received) > 0, 20.0, 'the first joint_states')
        completed = replay(real_time_run['path'], '--publish', '--rate', '2')
        assert completed.returncode == 0, completed.stdout + completed.stderr
        wait_steps(probe, received, 300)
        assert node.stop(signal.SIGTERM) == 0
    played = read_run(run_file_in(tmp_path))
    assert played.closed and played.complete  # SIGTERM closes the file as SIGINT does
    first, second = original.inputs['command'], played.inputs['command']
    assert second.data == first.data
    # Timing: each input's time in the new run less its recorded time halved is the same
    # offset for all, within 30 ms (DDS and sleep jitter) for the median input. The
    # player sleeps to absolute deadlines, so one stall of this shared machine (seen:
    # 0.34 s), or the first input's re-sending once the node's reader has matched the
    # player (a late joiner), delays the input it falls on, not the others: the offset is
    # taken as the median, not from the first input. A player ignoring --rate would drift
    # by half the recorded time (0.17 s from the second input on, more for each later one).
    offsets = [y - x / 2 for x, y in zip(first.receive_time_ns, second.receive_time_ns)]
    offset = statistics.median(offsets)
    assert len(offsets) > 10 and statistics.median(abs(d - offset) for d in offsets) < 30e6
    # Following: at the end of each held command both actuators have come to rest on it.
    # At rest the position loop's static stiffness G = Disp*GP*GM*Kp/KFB [N*m/rad] holds
    # the load against the static friction, so |Com - theta| <= (|TLD| + FR(TFRs0))/G,
    # whatever the timing of the inputs; the two runs agree within twice that.
    p = preset('reversible')
    stiffness = (p.displacement_m3_per_rad * p.pressure_gain_pa_per_m
                 * p.torque_motor_gain_nm_per_a * p.kp_a_per_rad / p.feedback_stiffness_nm_per_m)
    load = 2.0
    friction = p.static_friction_nm + (1.0 / p.opposing_efficiency - 1.0) * load
    tolerance = (load + friction) / stiffness
    # A hold is checked where the played run held it for its length at --rate 2 (its own
    # step counts say so): a stall of this machine before one input shortens the hold
    # before it, and the actuator may then not have come to rest.
    checked = 0
    for k, (value, hold) in enumerate(HELD_COMMANDS):
        steps = second.steps_done[k + 1] - second.steps_done[k]
        if steps < 0.9 * hold / 2:
            continue
        angles = []
        for run in (original, played):
            end = run.inputs['command'].steps_done[k + 1]
            angles.append(run.outputs['angle'][run.output_steps <= end][-1])
        assert all(abs(angle - value) <= tolerance for angle in angles), (value, angles)
        assert abs(angles[0] - angles[1]) <= 2 * tolerance
        checked += 1
    assert checked >= 2, second.steps_done[:len(HELD_COMMANDS) + 1]


def test_publish_exits_1_naming_the_topics_when_the_node_never_acknowledges(real_time_run):
    """A node that hangs after its first command never acknowledges the later inputs."""
    with NodeProcess(script=STALLING_SUBSCRIBER, args=['eha']) as listener:
        completed = replay(real_time_run['path'], '--publish', '--rate', '2',
                           '--ack-timeout', '0.5')
        assert listener.process.poll() is None  # stopped, not ended
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert 'were not acknowledged within 0.5 s' in completed.stderr
    assert '/command' in completed.stderr and '/load_torque' in completed.stderr


def _sim_time_session(directory, drive):
    """Run a sim-time node recording to ``directory``; ``drive(probe, ...)`` runs it."""
    with start_node(directory, '-p', 'use_sim_time:=true') as node, RosProbe() as probe:
        stamps = []
        probe.node.create_subscription(
            JointState, 'joint_states',
            lambda data: stamps.append(decode_joint_state_fields(data)[0]), 1000, raw=True)
        drive(probe, stamps)
        assert node.stop(signal.SIGINT) == 0, node.output()
    return run_file_in(directory)


def test_sim_time_run_replays_bit_identically_and_publish_clock_reproduces_it(tmp_path):
    def drive(probe, stamps):
        clock = probe.publisher(Clock, '/clock')
        command = probe.publisher(Float64, 'command')
        load = probe.publisher(Float64, 'load_torque')
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')

        def publish_clock(time_ns):
            message = Clock()
            message.clock.sec, message.clock.nanosec = divmod(time_ns, 10 ** 9)
            clock.publish(message)

        def started():
            return any(clock_locked(array, '/eha') for array in diagnostics)

        publish_clock(SIM_T0_NS)
        wait_until(started, 20.0, step=lambda: (publish_clock(SIM_T0_NS), probe.spin(0.05)),
                   what='the node to take /clock')
        now = SIM_T0_NS
        # Clock advances of 1 to 40 steps, inputs in between: lock-step, so each input
        # reaches the node before the next /clock.
        for k in range(40):
            now += 10 ** 6 * (1 + (k * 7) % 40)
            target = now
            publish_clock(target)
            probe.wait_for(lambda: stamps and stamps[-1] >= target, 10.0, 'the step')
            if k % 2 == 0:
                command.publish(Float64(data=0.004 * k * (-1) ** k))
            if k % 5 == 0:
                load.publish(Float64(data=float(k % 3)))
            if k == 21:
                command.publish(Float64(data=math.inf))
            for publisher in (command, load):
                assert publisher.wait_for_all_acked(Duration(seconds=10))

    recorded = _sim_time_session(tmp_path / 'recorded', drive)
    completed = replay(recorded)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'sim time' in completed.stdout and 'every output bit-identical' in completed.stdout
    assert_readers_decode_everything(recorded)
    check_windows(recorded)

    def play(probe, stamps):
        completed = replay(recorded, '--publish', '--clock')
        assert completed.returncode == 0, completed.stdout + completed.stderr

    played = _sim_time_session(tmp_path / 'played', play)
    a, b = read_run(recorded), read_run(played)
    for role in ('command', 'load_torque'):
        assert b.inputs[role].data == a.inputs[role].data
        assert b.inputs[role].steps_done == a.inputs[role].steps_done
    common = min(a.steps, b.steps)
    for quantity in ('angle', 'velocity', 'motor_torque', 'pressure', 'stuck'):
        assert (a.outputs[quantity][a.output_steps <= common].tolist()
                == b.outputs[quantity][b.output_steps <= common].tolist()), quantity


def test_publish_clock_plays_a_long_run_window_by_window_and_a_node_reproduces_it(tmp_path):
    """An offline run of 12 s, played a window at a time in lock-step: the same outputs.

    ``eha_replay --publish`` reads the run as it plays it (memory bounded whatever its
    length); windows of the smallest size put its inputs in several windows, and the
    sim-time node takes each at its recorded step and publishes what eha_sim computed.
    """
    offline = tmp_path / 'offline.mcap'
    completed = subprocess.run(
        [sys.executable, '-m', 'eha_ros.cli.sim', '--duration', '12', '--mcap', offline,
         '--command', 'step:5deg@0.5+step:-13deg@3+step:14deg@6.5+step:-10deg@9.5',
         '--load', 'step:2@2+step:-5@7'],
        cwd=REPO, env=node_env(), capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    windows = list(iter_run(offline, 1))
    assert len(windows) >= 3 and sum(bool(input_events(w)) for w in windows) >= 2

    def play(probe, stamps):
        summary = publish_run(offline, clock=True, window_steps=1)
        assert f'(read in {len(windows)} window(s))' in summary, summary

    a, b = read_run(offline), read_run(_sim_time_session(tmp_path / 'played', play))
    assert b.steps >= a.steps == 12000
    for role in ('command', 'load_torque'):
        assert len(a.inputs[role].data) >= 2
        assert b.inputs[role].data == a.inputs[role].data
        assert b.inputs[role].steps_done == a.inputs[role].steps_done
    for quantity in ('angle', 'velocity', 'motor_torque', 'pressure', 'stuck'):
        assert (a.outputs[quantity].tolist()
                == b.outputs[quantity][b.output_steps <= a.steps].tolist()), quantity


def test_sigkill_leaves_a_readable_file_missing_at_most_one_second(tmp_path):
    with start_node(tmp_path) as node, RosProbe() as probe:
        stamps = []
        probe.node.create_subscription(
            JointState, 'joint_states',
            lambda data: stamps.append(decode_joint_state_fields(data)[0]), 1000, raw=True)
        command = probe.publisher(Float64, 'command')
        command.publish(Float64(data=0.1))
        probe.wait_for(lambda: len(stamps) >= 2500, 30.0, '2.5 s of joint_states')
        node.process.kill()
        node.wait()
        last_received_ns = stamps[-1]
    path = run_file_in(tmp_path)
    counts = assert_readers_decode_everything(path)
    run = read_run(path)
    assert not run.closed
    assert counts['/command'] == 1
    lost_s = (last_received_ns - run.outputs['stamp_ns'][-1]) * 1e-9
    assert lost_s <= 1.0, f'{lost_s:.3f} s of outputs lost'
    completed = replay(path)
    # What the file holds replays exactly, but it is not the whole run: exit 1.
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert 'did not close' in completed.stdout
    assert 'every output bit-identical' in completed.stdout
    assert f'NOT REPRODUCED: the file describes steps 1-{run.steps} only' in completed.stdout
    check_windows(path)


def test_recording_failures_never_stop_the_emulation(small_filesystem, tmp_path):
    directory = small_filesystem('256k')
    """A full disk (ENOSPC) and an uncreatable record_dir: node runs, logging is ERROR."""
    unwritable = '/proc/eha_runs'
    with start_node(directory, '-r', '__ns:=/full') as full, \
            start_node(unwritable, '-r', '__ns:=/nodir') as nodir, RosProbe() as probe:
        full_states = probe.collect(JointState, '/full/joint_states', raw=True)
        nodir_states = probe.collect(JointState, '/nodir/joint_states', raw=True)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')

        def error_status(node):
            for array in reversed(diagnostics):
                try:
                    status = diagnostic_values(array, node + ': logging')
                except KeyError:
                    continue
                if status[0] == 2:
                    return status
            return None

        probe.wait_for(lambda: error_status('/full/eha') and error_status('/nodir/eha'),
                       30.0, 'logging ERROR from both nodes')
        for states in (full_states, nodir_states):
            wait_steps(probe, states, 500)  # still running and publishing
        _, message, values = error_status('/full/eha')
        assert 'No space left on device' in message
        _, nodir_message, _ = error_status('/nodir/eha')
        assert unwritable in nodir_message
        # The directory that could not be made is reported with its reason, not ignored.
        assert f'cannot create record_dir {unwritable}: ' in nodir.output()
        # The full disk is a gap the recorder waits out (never ending here: the tmpfs
        # never has the free space a new part needs); the missing directory stops it.
        assert 'not recording since step' in message and 'a new part is tried' in message
        assert int(values['messages_lost_in_gaps']) > 0 and values['gaps'] == '1'
        assert full.stop(signal.SIGTERM) == 0 and nodir.stop(signal.SIGTERM) == 0
    # What the full disk took is a file cut short (its last commit tore): read by scanning
    # (Foxglove's stream reader; eha_replay) up to its last whole record.
    path = run_file_in(directory)
    result = read_with_foxglove(bag_parts(path)[-1], stream=True)
    assert result['errors'] == [] and result['topics']['/full/joint_states']['count'] > 0
    completed = replay(path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert 'cut short' in completed.stdout or 'did not close' in completed.stdout
    assert 'the recorder did not close it, and the node ran on' in completed.stdout


def timing_steps(diagnostics, node='/eha'):
    """Return the node's step count in its latest timing status, or None."""
    for array in reversed(diagnostics):
        try:
            return int(diagnostic_values(array, node + ': timing')[2]['steps'])
        except KeyError:
            continue
    return None


def test_a_run_that_publishes_nothing_replays_all_its_steps_and_fails(tmp_path):
    """publish_divider:=2147483647: the file still knows every step the node ran."""
    with start_node(tmp_path, '-p', 'publish_divider:=2147483647') as node, \
            RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        command = probe.publisher(Float64, 'command')
        command.publish(Float64(data=0.1))
        probe.wait_for(lambda: (timing_steps(diagnostics) or 0) >= 2000, 30.0,
                       '2000 steps run')
        reported = timing_steps(diagnostics)
        assert node.stop(signal.SIGINT) == 0, node.output()
    path = run_file_in(tmp_path)
    assert_readers_decode_everything(path)
    run = read_run(path)
    assert run.closed and run.output_steps.size == 0
    assert run.node_steps == run.steps >= reported
    completed = replay(path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert f'steps: {run.steps} ' in completed.stdout
    assert f'covered: steps 1-{run.steps}; the node ran {run.steps} step(s)' in completed.stdout
    assert f'no output of the {run.steps} step(s) is in the file' in completed.stdout


def test_failed_steps_are_in_the_file_and_replay_fails_naming_them(tmp_path):
    """Every step fails from some point (a corrupted parameter row): counted, not hidden.

    The node runs in this process (to reach its model) in real time, with the real
    threaded recorder; ``eha_replay`` is a real process on the file it leaves.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from eha_ros.recording.run_recorder import RunRecorder
    from eha_ros.ros.node import EhaNode
    context = Context()
    rclpy.init(context=context)
    path = tmp_path / 'run.mcap'
    node = EhaNode(context=context, autostart=False)
    node.attach_recorder(RunRecorder(path))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        def spin():
            executor.spin_once(timeout_sec=0.01)

        node.start()
        wait_until(lambda: node.fleet.steps >= 300, 20.0, spin, '300 steps')
        # A NaN Kp in the kernel's parameter row: every step from the next is refused.
        # Set between two steps: read the step count inside the stepping thread's tick.
        first_failed = []
        original_tick = node._tick

        def tick(now):
            if not first_failed:
                node.fleet._params[0, KP] = math.nan
                first_failed.append(node.fleet.steps + 1)
            original_tick(now)
        node._tick = tick
        wait_until(lambda: node.failed_steps >= 1000, 20.0, spin, '1000 failed steps')
        node.close_recorder()
        steps, failed, first_failed = node.fleet.steps, node.failed_steps, first_failed[0]
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert_readers_decode_everything(path)
    run = read_run(path)
    assert run.closed and run.steps == run.node_steps == steps
    assert run.failed_steps.tolist() == list(range(first_failed, steps + 1))
    assert len(run.failed_steps) == failed
    assert run.output_steps.tolist() == list(range(1, first_failed))
    completed = replay(path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert f'covered: steps 1-{steps}; the node ran {steps} step(s)' in completed.stdout
    assert (f'failed steps (refused by the model of the node, no outputs): {failed}: '
            f'{first_failed}-{steps}') in completed.stdout
    assert f'NOT REPRODUCED: {failed} step(s) failed in the node' in completed.stdout
    # What was published before is still reproduced bit for bit.
    assert 'every output bit-identical' in completed.stdout
    check_windows(path)


def test_undecodable_inputs_are_recorded_raw_and_every_reader_decodes_the_file(tmp_path):
    """Payloads that are no Float64, on command and on load_torque: kept, counted, readable.

    Sizes that are multiples of 4, which DDS delivers as they are (it pads an 11-byte
    payload to 12, which then decodes as a Float64): a payload too short, and one with
    an encapsulation that is no CDR.
    """
    short = b'\x00\x01\x00\x00' + bytes(range(1, 5))
    foreign = b'\x00\x07\x00\x00' + bytes(range(1, 9))
    with start_node(tmp_path) as node, RosProbe() as probe:
        received = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        # A history deep enough for the burst: a reliable writer keeping only the last 10
        # drops an unacknowledged message when a slow reader lags (seen here: 16 of 17).
        command = probe.publisher(Float64, 'command', qos=100)
        load = probe.publisher(Float64, 'load_torque', qos=100)
        probe.wait_for(lambda: len(received) > 0, 20.0, 'the first joint_states')
        command.publish(Float64(data=0.1))
        command.publish(short)  # raw bytes, as any publisher on the domain may send
        load.publish(foreign)
        load.publish(Float64(data=1.5))
        for publisher in (command, load):
            assert publisher.wait_for_all_acked(Duration(seconds=10))
        wait_steps(probe, received, 300)
        assert node.stop(signal.SIGINT) == 0, node.output()
        # One warning a second from the input callback: the first of the two rejections.
        assert ' rejected: ' in node.output()
    path = run_file_in(tmp_path)
    counts = assert_readers_decode_everything(path)
    assert counts['/command'] == 1 and counts['/command/undecodable'] == 1
    assert counts['/load_torque'] == 1 and counts['/load_torque/undecodable'] == 1
    run = read_run(path)
    assert run.inputs['command'].data == [encode_float64(0.1), short]
    assert run.inputs['load_torque'].data == [foreign, encode_float64(1.5)]
    assert run.inputs['command'].values() == [0.1, None]
    completed = replay(path)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert ('2 command(s) (1 rejected, 1 undecodable), 2 load(s) (1 rejected, 1 undecodable)'
            in completed.stdout)
    assert 'the run is reproduced' in completed.stdout
    check_windows(path)


def test_a_deleted_run_file_is_reported_and_the_run_goes_on_in_a_complete_file(tmp_path):
    """The open run file removed: logging ERROR names it and the new file; nothing lost."""
    with start_node(tmp_path) as node, RosProbe() as probe:
        received = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        command = probe.publisher(Float64, 'command')
        command.publish(Float64(data=0.1))
        # A second of run: at least one chunk (0.5 s) committed to the file.
        probe.wait_for(lambda: len(received) > 1000, 20.0, '1000 joint_states')
        bag = run_file_in(tmp_path)
        (path,) = bag_parts(bag)
        os.unlink(path)

        def error_status():
            status = logging_status(diagnostics)
            return status if status and status[0] == 2 else None

        probe.wait_for(error_status, 10.0, 'logging ERROR')
        level, message, values = error_status()
        new = values['file']
        assert f'the run file {path} was deleted' in message and new in message
        assert os.path.dirname(new) == os.path.dirname(os.path.abspath(path))
        command.publish(Float64(data=-0.1))
        wait_steps(probe, received, 500)
        assert node.stop(signal.SIGINT) == 0, node.output()
        output = node.output()
        received = list(received)
    assert f'the run file {path} was deleted' in output and f'continues in {new}' in output
    assert f'run file closed: {bag}' in output
    assert bag_parts(bag) == [new]  # metadata.yaml lists the copy in place of the lost part
    assert_readers_decode_everything(bag)
    check_windows(bag)
    run = read_run(bag)
    assert run.closed and run.output_steps[0] == 1 and run.relocated['reason'] == 'was deleted'
    assert run.inputs['command'].values() == [0.1, -0.1]
    from mcap.reader import make_reader
    with open(new, 'rb') as stream:
        recorded = [m.data for _, c, m in make_reader(stream).iter_messages(
            topics=['/joint_states'], log_time_order=False)]
    assert is_subsequence(received, recorded)  # every output published, before and after
    completed = replay(bag)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert f'moved the run to this file at step {run.relocated["step"]}' in completed.stdout
    assert 'the run is reproduced' in completed.stdout


def test_split_limits_below_their_minimum_are_refused_at_start_up(tmp_path):
    with start_node(tmp_path, '-p', 'record_max_size_mb:=0.001') as node:
        assert node.wait(30.0) == 2, node.output()
        output = node.output()
    assert ('eha_node: invalid start-up parameter: parameter record_max_size_mb: must be 0 '
            '(no limit) or a finite number >= 1 [MB] (got 0.001)') in output
    assert 'Traceback' not in output and os.listdir(tmp_path) == []


def test_sigint_ends_a_node_splitting_at_the_smallest_limits_within_2_s_complete(tmp_path):
    """The smallest split limits: parts split, SIGINT is honoured at once, nothing lost."""
    with start_node(tmp_path, '-p', 'record_max_size_mb:=1.0', '-p',
                    'record_max_duration_s:=10.0') as node, RosProbe() as probe:
        received = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        command = probe.publisher(Float64, 'command')
        probe.wait_for(lambda: len(received) > 100, 30.0, 'joint_states')
        command.publish(Float64(data=0.1))
        bag = run_file_in(tmp_path)
        probe.wait_for(lambda: len(listed_parts(bag)) >= 2, 60.0, 'a split')
        signalled = time.time()
        assert node.stop(signal.SIGINT, timeout_s=10.0) == 0, node.output()
        output = node.output()
    # The file is complete within 2 s of SIGINT: the node logs it closed (its log stamps
    # are wall time). The process exits after the interpreter's own teardown.
    closed = re.search(r'\[INFO\] \[([0-9.]+)\] \[eha\]: run file closed', output)
    assert closed, output
    assert float(closed.group(1)) - signalled < 2.0, output
    counts = assert_readers_decode_everything(bag)
    assert counts['/command'] == 1
    run = read_run(bag)
    assert run.closed and len(run.output_steps) == run.steps  # every step, across the parts
    completed = replay(bag)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'the run is reproduced' in completed.stdout


def listed_parts(bag):
    """Return the parts ``metadata.yaml`` lists (rosbag2's relative_file_paths)."""
    import yaml
    with open(os.path.join(bag, METADATA_FILE), encoding='utf-8') as stream:
        return yaml.safe_load(stream)['rosbag2_bagfile_information']['relative_file_paths']


def wait_logging(probe, diagnostics, condition, what, timeout_s=30.0):
    """Wait for a logging status ``(level, message, values)`` that ``condition`` accepts."""
    probe.wait_for(lambda: (logging_status(diagnostics) or None) and condition(
        logging_status(diagnostics)), timeout_s, what)
    return logging_status(diagnostics)


def test_a_full_disk_is_a_gap_the_node_resumes_after_and_replay_names_it(small_filesystem):
    mount = small_filesystem('1m')
    ballast = mount / 'ballast'
    ballast.write_bytes(bytes(1024 * 1024 - 160 * 1024))
    with start_node(mount) as node, RosProbe() as probe:
        received = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        command = probe.publisher(Float64, 'command')
        probe.wait_for(lambda: len(received) > 100, 30.0, 'joint_states')
        command.publish(Float64(data=0.1))
        _, message, _ = wait_logging(probe, diagnostics, lambda s: 'not recording' in s[1],
                                     'the disk full')
        assert 'No space left on device' in message
        ballast.unlink()
        level, message, values = wait_logging(probe, diagnostics,
                                              lambda s: 'resumed in' in s[1], 'a resume')
        assert level == 2 and 'the recording has 1 gap(s)' in message
        wait_steps(probe, received, 500)
        assert node.stop(signal.SIGINT) == 0, node.output()
        output = node.output()
    assert 'not recording since step' in output and 'resumed in' in output
    bag = run_file_in(mount)
    assert_readers_decode_everything(bag)
    run = read_run(bag)
    (gap,) = run.gaps
    assert run.closed and run.recorded_steps > gap['last_step'] >= gap['first_step'] > 1
    completed = replay(bag)
    assert completed.returncode == 3, completed.stdout + completed.stderr
    assert 'killed' not in completed.stdout
    assert f'recording gap 1: steps {gap["first_step"]}-{gap["last_step"]} not recorded' \
        in completed.stdout
    assert 'outputs: every output bit-identical to the recording' in completed.stdout


def test_a_closed_part_deleted_while_the_node_records_is_logged_and_reported(tmp_path):
    with start_node(tmp_path, '-p', 'record_max_duration_s:=10.0') as node, \
            RosProbe() as probe:
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        bag = run_file_in(tmp_path)
        # Split and closed: metadata.yaml lists the next part once the first is closed.
        probe.wait_for(lambda: len(listed_parts(bag)) >= 2, 60.0, 'a split')
        first = os.path.join(bag, listed_parts(bag)[0])
        os.unlink(first)
        level, message, values = wait_logging(probe, diagnostics,
                                              lambda s: 'was deleted' in s[1], 'the report')
        assert level == 2 and os.path.basename(first) in message
        assert values.get('parts_lost') == os.path.basename(first), (message, values)
        assert node.stop(signal.SIGINT) == 0, node.output()
        output = node.output()
    assert f'part {os.path.basename(first)} of the run {bag} was deleted' in output
    completed = replay(bag)
    assert completed.returncode == 2 and 'missing' in completed.stderr, completed.stderr
