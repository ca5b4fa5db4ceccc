"""``eha_characterize --target ros``: the same procedure live against eha_node over DDS.

Under sim time the live run drives /clock in lock-step, so against ``eha_node`` it must
reproduce the offline model's figures exactly (same model, same samples at the same
steps). A reduced sequence keeps it short: each change of input costs one acknowledged
round trip. A missing node and a topic that never answers end with exit status 2 and a
one-line message.
"""

import json

from eha_ros import preset
from eha_ros.ros.characterization_target import LATE_MAX_KEPT_MS, LATE_SHARE_KEPT, timing_kept
from eha_ros.sim.characterization import run_sequence
from eha_ros.sim.characterization_spec import load_spec
from eha_ros.sim.characterization_target import ModelTarget
import pytest
from ros_helpers import NodeProcess, RosProbe, run_module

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
    return run_module('eha_ros.cli.characterize', *args, timeout_s=timeout_s)


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / 'live.yaml'
    path.write_text(SPEC)
    return str(path)


def test_live_run_under_sim_time_reproduces_the_offline_figures(tmp_path, spec_file):
    with NodeProcess('-r', '__ns:=/char_live', '-p', 'use_sim_time:=true') as node, \
            RosProbe() as probe:
        # The node up (its command input seen), then a topic that never answers: the
        # sim-time node publishes nothing until /clock moves, and a real-time run does not
        # drive /clock.
        probe.wait_for(lambda: probe.node.count_subscribers('/char_live/command') > 0, 30.0,
                       'the node subscribing to /char_live/command')
        # (8 s: the timeout covers the new process's discovery of the node as well.)
        silent = _characterize('--spec', spec_file, '--target', 'ros', '--namespace',
                               '/char_live', '--timeout', '8')
        assert silent.returncode == 2, silent.stdout + silent.stderr
        assert silent.stderr.strip().splitlines() == [
            'eha_characterize: error: timed out after 8 s waiting for a message on '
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


REAL_TIME_SPEC = """description: real-time live run
limits:
  no_load_rate_deg_s: {min: 250}
sequence:
  procedures: [step, rate]
  step_hold_s: 0.3
  rate_hold_s: 0.25
"""


# Serial: a real-time run whose sends are timed against the wall clock (late sends).
@pytest.mark.serial
def test_live_run_in_real_time_measures_and_reports_its_timing(tmp_path):
    # In real time the figures depend on the machine's timing, so this checks that the
    # procedure runs against a node on its own clock, measures every figure and reports
    # the timing it achieved; the figures' values are checked under sim time above.
    spec = tmp_path / 'real_time.yaml'
    spec.write_text(REAL_TIME_SPEC)
    with NodeProcess('-r', '__ns:=/char_rt', '-p', 'record:=false') as node:
        live = _characterize('--spec', str(spec), '--target', 'ros', '--namespace',
                             '/char_rt', '--json', str(tmp_path / 'rt.json'))
        assert node.process.poll() is None, node.output()
    assert live.returncode in (0, 1), live.stdout + live.stderr
    timing = [line for line in live.stdout.splitlines() if line.startswith('timing: ')]
    assert len(timing) == 1 and 'mode real time' in timing[0], live.stdout
    assert 'late_sends' in timing[0] and 'joint_states_gap_max_ms' in timing[0]
    document = json.loads((tmp_path / 'rt.json').read_text())
    achieved = document['timing']
    assert achieved['timing_kept'] == timing_kept(achieved, sim_time=False)
    if not achieved['timing_kept']:
        # The machine stalled the sender (seen: 66 % of the samples late, the worst by
        # 658 ms, and a no-load rate of 5.7 deg/s): the run says its figures are not
        # judged, and does not pass.
        assert live.returncode == 1 and 'did not keep its timing' in live.stdout, live.stdout
        assert document['passed'] is False
        return
    for name in ('no_load_rate_deg_s', 'rate_positive_deg_s', 'rate_negative_deg_s',
                 'step_rise_time_s', 'step_settling_time_s'):
        assert document['figures'][name]['value'] > 0.0, name


def test_a_real_time_run_keeps_its_timing_up_to_its_bounds():
    counters = {'samples': 3300, 'late_sends': 165, 'send_late_max_ms': LATE_MAX_KEPT_MS}
    assert LATE_SHARE_KEPT * 3300 == 165 and timing_kept(counters, sim_time=False)
    assert not timing_kept(dict(counters, late_sends=166), sim_time=False)
    assert not timing_kept(dict(counters, send_late_max_ms=50.1), sim_time=False)
    # Under sim time every sample lands on its step: lateness does not matter.
    assert timing_kept(dict(counters, late_sends=3300, send_late_max_ms=1e3), sim_time=True)
