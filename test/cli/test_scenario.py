"""eha_scenario as a user runs it: bounds of its options, bad scenario files, Ctrl-C."""

import subprocess
import sys

from interrupted_process import assert_interrupted, interrupt_when_working
import pytest
from ros_helpers import node_env, REPO, RosProbe


def scenario(*args, cwd=REPO):
    """Run ``eha_scenario ARGS``; return the completed process (text output)."""
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.scenario', *map(str, args)],
                          cwd=cwd, env=node_env(), capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('args, message', [
    (['paper_fig4', '--rate', '0'], "--rate: must be > 0 Hz (got '0')"),
    (['paper_fig4', '--rate', '1e6'], "--rate: must be <= 100000 Hz (got '1e6')"),
    (['paper_fig4', '--rate', 'nan'], "--rate: 'nan' is not finite"),
    (['paper_fig4', '--wait', 'inf'], "--wait: 'inf' is not finite"),
    (['paper_fig4', '--ack-timeout', '-1'], "--ack-timeout: must be > 0 s (got '-1')"),
    (['no_such_scenario'], "scenario 'no_such_scenario': no such file"),
    (['tracking_sine', '--rate', '2'], 'tracking_sine at --rate 2 Hz: command: a sine of 1 Hz '
     'is not below the Nyquist frequency 1 Hz of a sample every 0.5 s'),
])
def test_a_bad_option_or_scenario_is_one_line_and_status_2(args, message):
    run = scenario(*args)
    assert run.returncode == 2
    lines = run.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith('eha_scenario: error: '), run.stderr
    assert message in lines[0]


def test_an_undecodable_scenario_file_is_one_line_naming_it(tmp_path):
    (tmp_path / 'noise.yaml').write_bytes(b'command: step:1\n\xc3\x28\n')
    run = scenario('noise.yaml', cwd=tmp_path)
    assert run.returncode == 2
    assert run.stderr.splitlines() == [
        'eha_scenario: error: noise.yaml: not UTF-8 text (byte 0xc3 at offset 16)']


def test_ctrl_c_while_waiting_for_the_emulator_exits_2_interrupted():
    with RosProbe() as probe:
        def playing(out, err):  # its publishers are up: it is in its spin loop
            probe.spin()
            return probe.node.count_publishers('/command') > 0
        status, out, err = interrupt_when_working(
            'eha_ros.cli.scenario', ['paper_fig4', '--wait', 120], playing, env=node_env(),
            cwd=REPO)
    assert_interrupted(status, err, 'eha_scenario')
