"""The input path under a flood of the largest accepted message: stopping and the watchdog.

A real ``eha_node`` over DDS, flooded from a process of its own
(``joint_command_flooder.py``: the largest ``JointState`` the node takes, as fast as a
sender can). SIGINT during the flood ends the node within 2 s with its run file
complete, and after a flood and silence the command watchdog trips within its timeout
of the last command the node took, as the node's own recording shows.
"""

import re
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.recording.run_file import read_run
import numpy as np
from ros_helpers import (diagnostic_values, JOINT_COMMAND_FLOODER, node_env, NodeProcess,
                         REPO, RosProbe, run_bag_in)
from sensor_msgs.msg import JointState

STOP_S = 2.0  # the longest SIGINT may take to end the node, its run file complete
STEP_NS = 1_000_000  # config/eha.yaml: 1 kHz
TRANSIT_S = 0.5  # the longest the messages in flight at the flood's end take to arrive
FLOOD_MESSAGES = 3000  # more than a 0.2 s backlog at any take rate, fewer than the queue


def stamp_ns(msg):
    return msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec


def flooding(seconds, count=None):
    """Start the flooder (for ``seconds``, at most ``count`` messages)."""
    return NodeProcess(script=JOINT_COMMAND_FLOODER,
                       args=[str(seconds), *([str(count)] if count else [])])


def wait_for_line(process, pattern, timeout_s, probe):
    probe.wait_for(lambda: re.search(pattern, process.output()), timeout_s,
                   f'{pattern!r} from the flooder')
    return re.search(pattern, process.output())


def replay(path):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', path], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=120)


def commands_taken(diagnostics):
    """Return the ``commands`` count of each ``<node>: inputs`` report so far."""
    return [int(diagnostic_values(array, ': inputs')[2]['commands']) for array in diagnostics]


def test_sigint_during_a_flood_ends_the_node_within_2_s_its_run_file_complete(tmp_path):
    with NodeProcess('--params-file', 'config/eha.yaml',
                     '-p', f'record_dir:={tmp_path}') as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        probe.wait_for(lambda: len(states) > 100, 30.0, 'the node publishing')
        with flooding(60.0) as flooder:
            wait_for_line(flooder, r'\bstart \d+\n', 30.0, probe)
            # The flood under way: the node has taken some of it, the rest queues.
            probe.wait_for(lambda: diagnostics and commands_taken(diagnostics)[-1] > 0, 30.0,
                           'the node taking the flood')
            signalled, signalled_wall = time.monotonic(), time.time()
            node.process.send_signal(signal.SIGINT)
            status = node.wait(30.0)
            elapsed = time.monotonic() - signalled
            assert flooder.process.poll() is None  # the flood lasted to the end
        output = node.output()
    assert status == 0, output
    assert elapsed <= STOP_S, f'{elapsed:.2f} s from {signalled_wall:.3f}\n{output}'
    assert 'Traceback' not in output
    path = run_bag_in(tmp_path)
    run = read_run(path)
    assert run.closed and run.steps == run.node_steps
    assert len(run.inputs['joint_commands'].data) > 0  # the flood reached the node
    # Every message taken at the stop is recorded or, past the drain's recording time,
    # counted in the file; replay reproduces the run and names what was not recorded.
    unrecorded = run.input_losses.get('joint_commands/unrecorded_at_shutdown', 0)
    assert set(run.input_losses) <= {'joint_commands/unrecorded_at_shutdown'}, run.input_losses
    # (No line: nothing was queued at the stop, the node kept up with the flood.)
    counted = re.search(r'/joint_commands: (\d+) message\(s\) received after the last step',
                        output)
    assert (int(counted[1]) if counted else 0) >= unrecorded, output
    completed = replay(path)
    if unrecorded:
        assert completed.returncode == 3, completed.stdout + completed.stderr
        assert (f'the node lost {unrecorded} input message(s) '
                '(joint_commands/unrecorded_at_shutdown)') in completed.stdout
    else:
        assert completed.returncode == 0, completed.stdout + completed.stderr
        assert 'the run is reproduced' in completed.stdout


def test_after_a_flood_and_silence_the_watchdog_trips_within_its_timeout(tmp_path):
    timeout_s = 0.2
    timeout_steps = round(timeout_s * 1e9 / STEP_NS)
    with NodeProcess('--params-file', 'config/eha.yaml', '-p', f'command_timeout_s:={timeout_s}',
                     '-p', 'on_command_loss:=center',
                     '-p', f'record_dir:={tmp_path}') as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
        probe.wait_for(lambda: len(states) > 100, 30.0, 'the node publishing')
        # A flood bounded in count, so that the node takes its backlog within the test's
        # time on a busy machine (a few hundred messages a second at worst).
        with flooding(2.0, FLOOD_MESSAGES) as flooder:
            end = wait_for_line(flooder, r'\bend (\d+) (\d+)\n', 60.0, probe)
            flood_end_ns, sent = int(end[1]), int(end[2])
            # Silence: every message sent taken, then a report (1 s window) with no
            # command taken, the flooder still up (what it sent is delivered).
            probe.wait_for(lambda: diagnostics and commands_taken(diagnostics)[-1] >= sent,
                           60.0, 'the node taking the whole flood')
            reports = len(diagnostics)
            probe.wait_for(lambda: len(diagnostics) > reports + 1, 10.0, 'a report after it')
            assert flooder.process.poll() is None
        assert node.stop(signal.SIGINT) == 0, node.output()
        output = node.output()
    path = run_bag_in(tmp_path)
    run = read_run(path)
    commands = run.inputs['joint_commands']
    assert len(commands.data) == sent  # every message of the flood taken (and recorded)
    taken = np.asarray(commands.steps_done)
    last_taken = int(taken[taken < run.steps].max())  # those drained at the stop act on none
    engaged = [int(step) for step in re.findall(r'step (\d+): no command for', output)]
    tripped = engaged[-1]
    steps = run.output_steps.tolist()
    # It trips within its timeout of the last command taken (the step after it is the
    # first that command acts on) at the latest ...
    assert tripped - 1 - last_taken <= timeout_steps, (tripped, last_taken)
    # ... and not from a backlog taken seconds after the flood: the step it trips at comes
    # within its timeout of the flood's last message, on the wall clock both share,
    # beyond what the messages in flight then take to arrive (TRANSIT_S).
    late_s = (run.outputs['output_time_ns'][steps.index(tripped)] - flood_end_ns) * 1e-9
    assert late_s <= timeout_s + TRANSIT_S, (late_s, sent, last_taken, tripped)
    # The backlog taken after it (0.05 rad commands that arrived a timeout ago or more)
    # left it in the safe state: from a timeout after the trip to the end the angle goes
    # to 0 (centre), never back towards the flood's 0.05 rad.
    settled = np.abs(np.asarray(run.outputs['angle'])[steps.index(tripped) + timeout_steps:])
    assert len(settled) and settled.max() < 0.01 and settled[-1] < 1e-3, settled.max()
    _, _, status = diagnostic_values(diagnostics[-1], ': actuator')
    assert status['command_lost'] == 'center', status
    completed = replay(path)  # replay's watchdog takes the same backlog the same way
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'the run is reproduced' in completed.stdout
