"""eha_demo: its summary of a run, and the demo itself, run as a user runs it."""

import math
import os
import subprocess
import sys

from eha_ros import make_model
from eha_ros.cli.demo import _peak_text, summarize
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import simulate
from interrupted_process import assert_interrupted, interrupt_when_working
import pytest
from ros_helpers import DOMAIN_ID, node_env, REPO


def test_a_run_that_settles_gives_its_settle_time_and_peak_error():
    case = load_scenario('paper_fig4')  # 20 deg step at 0 s, the load from 0.5 s
    final = case.command.value(case.duration_s)
    times = [k * 0.01 for k in range(150)]
    # Inside the 2 % band from 0.2 s on, 0.1 % off the command until the load, then 1 %.
    angles = [final * (0.5 if t < 0.2 else 0.999 if t < 0.5 else 0.99) for t in times]
    settle, peak, band = summarize(case, times, angles)
    assert band == 0.02 * abs(final)
    assert math.isclose(settle, 0.2) and math.isclose(peak, 0.01 * abs(final))
    assert _peak_text(settle, peak) == f'{math.degrees(peak):.3f} deg'


def test_a_run_that_never_settles_says_so_and_has_no_peak_error():
    case = load_scenario('paper_fig4')
    times = [k * 0.01 for k in range(150)]
    settle, peak, _ = summarize(case, times, [0.0] * len(times))
    assert settle is None and math.isnan(peak)
    assert _peak_text(settle, peak) == 'none (not settled)'


def run_demo(tmp_path, *args):
    """Run ``eha_demo ARGS`` as a process into ``tmp_path``; return it (text output)."""
    return subprocess.run(
        [sys.executable, '-m', 'eha_ros.cli.demo', '--plot', str(tmp_path / 'demo.png'),
         '--record-dir', str(tmp_path / 'runs'), '--domain-id', str(DOMAIN_ID), *args],
        cwd=REPO, env=node_env(),
        capture_output=True, text=True, timeout=240)


def offline_summary(name):
    """Return the demo's settle-time and peak-error lines for eha_sim's run of ``name``."""
    case = load_scenario(name)
    model = make_model(case.model, case.params(), case.dt_s)
    result = simulate(model, case.command, case.load, case.duration_s, case.faults)
    settle, peak, band = summarize(case, list(result.t), list(result.measured_angle))
    return (f'  settle time (2 % band, {math.degrees(band):.3f} deg): {settle:.3f} s',
            f'  peak error after settling: {_peak_text(settle, peak)}')


def test_the_lock_step_demo_gives_the_offline_model_figures_and_replays_the_run(tmp_path):
    done = run_demo(tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    for line in offline_summary('paper_fig4'):
        assert line in lines
    assert ("  verdict: lock-step on sim time: the node's 1500 steps over DDS are "
            'bit-identical to the offline model (eha_sim)') in lines
    assert 'eha_node exit 0' in lines
    assert os.path.getsize(tmp_path / 'demo.png') > 10_000
    assert len(os.listdir(tmp_path / 'runs')) == 1
    assert 'the run is reproduced (steps 1-1500)' in done.stdout


def test_the_lock_step_demo_of_the_aircraft_summarizes_every_actuator(tmp_path):
    done = run_demo(tmp_path, '--aircraft')
    assert done.returncode == 0, done.stdout + done.stderr
    for name in load_scenario('aircraft_manoeuvre').names():
        assert f'  {name}: settle time' in done.stdout
    assert 'bit-identical to the offline model' in done.stdout
    assert 'the run is reproduced' in done.stdout


@pytest.mark.serial
def test_the_real_time_demo_gives_a_verdict_that_matches_its_exit_status(tmp_path):
    done = run_demo(tmp_path, '--real-time')
    verdicts = [line for line in done.stdout.splitlines() if line.startswith('  verdict: ')]
    assert len(verdicts) == 1, done.stdout + done.stderr
    held = verdicts[0].startswith('  verdict: real time held')
    assert held or verdicts[0].startswith('  verdict: real time MISSED')
    assert done.returncode == (0 if held else 1), done.stdout + done.stderr
    assert 'eha_scenario exit 0, eha_node exit 0' in done.stdout
    assert 'the run is reproduced' in done.stdout


@pytest.mark.parametrize('args, message', [
    (['--scenario', 'no_such_scenario'], 'not one of ' + ', '.join(sorted(
        name[:-len('.yaml')] for name in os.listdir(os.path.join(REPO, 'config', 'scenarios'))
        if name.endswith('.yaml')))),
    (['--scenario', 'noise.yaml'], 'noise.yaml: not UTF-8 text (byte 0xfe at offset 0)'),
    (['--domain-id', '233'], "--domain-id: must be in [0, 232] (got '233')"),
    (['--domain-id', '-1'], "--domain-id: must be in [0, 232] (got '-1')"),
    (['--domain-id', 'x'], "--domain-id: 'x' is not an integer"),
])
def test_bad_input_exits_2_with_one_line_and_starts_nothing(tmp_path, args, message):
    (tmp_path / 'noise.yaml').write_bytes(b'\xfe\xff' * 64)
    done = subprocess.run([sys.executable, '-m', 'eha_ros.cli.demo', *args], cwd=tmp_path,
                          env=node_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith('eha_demo: error: '), done.stderr
    assert message in lines[0]
    assert sorted(os.listdir(tmp_path)) == ['noise.yaml']


def test_ctrl_c_during_the_run_stops_the_node_and_exits_2_interrupted(tmp_path):
    status, out, err = interrupt_when_working(
        'eha_ros.cli.demo', ['--plot', tmp_path / 'demo.png', '--record-dir',
                             tmp_path / 'runs', '--domain-id', DOMAIN_ID],
        lambda out, err: '/clock started' in out + err, env=node_env(), cwd=REPO)
    assert_interrupted(status, out + err, 'eha_demo')
    # The node it started was stopped (SIGINT), and closed its run; no plot was written.
    assert 'eha_demo: error: interrupted' == err.splitlines()[-1], err
    assert not (tmp_path / 'demo.png').exists()


def test_help_lists_the_scenarios():
    done = subprocess.run([sys.executable, '-m', 'eha_ros.cli.demo', '--help'], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    assert 'paper_fig4' in done.stdout and 'aircraft_manoeuvre' in done.stdout
