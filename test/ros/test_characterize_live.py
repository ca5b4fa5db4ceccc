"""``eha_characterize --target ros``: the same procedure live against eha_node over DDS.

Under sim time the live run drives /clock in lock-step, so against ``eha_node`` it must
reproduce the offline model's figures exactly (same model, same samples at the same
steps). A reduced sequence keeps it short: each change of input costs one acknowledged
round trip. A missing node and a topic that never answers end with exit status 2 and a
one-line message.
"""

import json
import subprocess
import sys

from eha_ros import preset
from eha_ros.sim.characterization import run_sequence
from eha_ros.sim.characterization_spec import load_spec
from eha_ros.sim.characterization_target import ModelTarget
import pytest
from ros_helpers import node_env, NodeProcess, REPO

SPEC = """description: reduced live sequence
limits:
  no_load_rate_deg_s: {min: 250}
  stall_torque_nm: {min: 40}
  threshold_deg: {max: 0.05}
sequence:
  procedures: [threshold, step, frequency, rate, stall]
  amplitudes_deg: [1]
  frequencies_hz: [10]
  settle_periods: 1
  settle_min_s: 0.05
  measure_periods: 1
  measure_min_s: 0.05
  threshold_steps_deg: [0.1, 0.3]
  threshold_settle_s: 0.3
  threshold_hold_s: 0.2
  rate_hold_s: 0.25
  step_hold_s: 0.3
  stall_ramp_s: 0.01
  stall_hold_s: 0.05
  stall_recover_s: 0.3
  stall_tolerance: 0.05
"""


def _characterize(*args, timeout_s=60.0):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.characterize', *args],
                          cwd=REPO, env=node_env(), capture_output=True, text=True,
                          timeout=timeout_s)


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / 'live.yaml'
    path.write_text(SPEC)
    return str(path)


def test_live_run_under_sim_time_reproduces_the_offline_figures(tmp_path, spec_file):
    with NodeProcess('-r', '__ns:=/char_live', '-p', 'use_sim_time:=true') as node:
        # A topic that never answers: the sim-time node publishes nothing until /clock
        # moves, and a real-time run does not drive /clock.
        silent = _characterize('--spec', spec_file, '--target', 'ros', '--namespace',
                               '/char_live', '--timeout', '2')
        assert silent.returncode == 2, silent.stdout + silent.stderr
        assert silent.stderr.strip().splitlines() == [
            'eha_characterize: error: timed out after 2 s waiting for a message on '
            '/char_live/joint_states']
        live = _characterize('--spec', spec_file, '--target', 'ros', '--namespace',
                             '/char_live', '--sim-time', '--json', str(tmp_path / 'live.json'))
        assert node.process.poll() is None, node.output()
    # threshold_deg <= 0.05 fails (the reversal threshold is about 0.2 deg): status 1.
    assert live.returncode == 1, live.stdout + live.stderr
    assert live.stdout.strip().splitlines()[-1] == 'eha_characterize: FAILED: threshold_deg'
    assert 'timing: ' in live.stdout and 'mode sim time' in live.stdout
    measured = json.loads((tmp_path / 'live.json').read_text())['figures']
    offline = run_sequence(ModelTarget('first_order', preset('reversible')),
                           load_spec(spec_file).sequence).figures
    assert set(measured) == set(offline)
    for name, figure in offline.items():
        assert measured[name]['value'] == figure.value, name
        assert measured[name]['bound'] == figure.bound, name


def test_missing_node_exits_2_with_one_line(spec_file):
    result = _characterize('--spec', spec_file, '--target', 'ros', '--namespace', '/nobody',
                           '--sim-time', '--timeout', '1')
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        'eha_characterize: error: timed out after 1 s waiting for a node subscribing to '
        '/nobody/command (is it running?)']
