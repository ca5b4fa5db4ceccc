"""eha_scenario plays a scenario onto command and load_torque; make demo's two processes."""

import os
import subprocess
import sys

from eha_ros.sim.scenario import load_scenario
from ros_helpers import node_env, NodeProcess, REPO, RosProbe, STALLING_SUBSCRIBER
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


def test_the_demo_runs_node_and_player_over_dds_and_exits_zero(tmp_path):
    plot = tmp_path / 'demo.png'
    result = subprocess.run(
        [sys.executable, '-m', 'eha_ros.cli.demo', '--plot', str(plot),
         '--record-dir', str(tmp_path / 'runs')], cwd=REPO,
        env=node_env(), capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'eha_scenario exit 0, eha_node exit 0' in result.stdout
    assert 'settle time' in result.stdout and 'late ticks' in result.stdout
    assert os.path.getsize(plot) > 10_000
    # the node recorded the run, and replaying it reproduced every output exactly
    assert len(os.listdir(tmp_path / 'runs')) == 1
    assert 'result: every output bit-identical to the recording' in result.stdout
