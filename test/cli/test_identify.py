"""``eha_identify`` as its users run it: on eha_sim's CSV and run file, JSON, plot, errors."""

import json
import subprocess
import sys

from eha_ros.model.faults import FAULT_INFO
import pytest
from ros_helpers import node_env, REPO, run_module

# Friction 2.5 times the nominal, written as the run's parameters (a run file records
# no fault schedule): identified against the nominal set (``--params``).
SINE = ('--command', 'sine:5deg,0.5', '--duration', '4', '--set', 'static_friction_nm=3.75',
        '--set', 'dynamic_friction_nm=2.5')
NOMINAL = 'eha:\n  ros__parameters:\n    preset: reversible\n'


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    directory = tmp_path_factory.mktemp('identify')
    csv, mcap = directory / 'run.csv', directory / 'run.mcap'
    completed = run_module('eha_ros.cli.sim', *SINE, '--csv', csv, '--mcap', mcap)
    assert completed.returncode == 0, completed.stderr
    (directory / 'nominal.yaml').write_text(NOMINAL)
    return directory, csv, mcap


def test_a_csv_gives_the_table_the_json_and_the_plot(runs):
    directory, csv, _ = runs
    report, plot = directory / 'report.json', directory / 'fit.png'
    completed = run_module('eha_ros.cli.identify', csv, '--json', report, '--plot', plot,
                           timeout_s=120)
    assert completed.returncode == 0, completed.stderr
    lines = completed.stdout.splitlines()
    assert lines[0].split()[:3] == ['degradation', 'estimate', '+-']
    (row,) = [line for line in lines if line.startswith('friction_factor')]
    assert 'degraded (>= 1.5)' in row
    data = json.loads(report.read_text())
    assert set(data['estimates']) == set(data['verdicts'])
    assert set(data['estimates']) <= set(FAULT_INFO)
    for name in ('friction_factor', 'leakage_m3_per_s_pa', 'supply_factor', 'valve_bias_a',
                 'torque_motor_factor', 'sensor_bias_rad', 'backlash_rad', 'jam',
                 'spool_stuck'):
        assert {'value', 'uncertainty'} <= set(data['estimates'][name]), name
        assert {'verdict', 'threshold'} <= set(data['verdicts'][name]), name
    assert data['estimates']['friction_factor']['value'] == pytest.approx(2.5, rel=0.05)
    assert data['verdicts']['friction_factor']['verdict'] == 'degraded'
    assert plot.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_the_run_file_of_the_same_run_gives_the_same_estimates(runs):
    directory, csv, mcap = runs
    reports = []
    for source in (csv, mcap):
        report = directory / (source.name + '.json')
        completed = run_module('eha_ros.cli.identify', source, '--json', report, '--params',
                               directory / 'nominal.yaml', timeout_s=120)
        assert completed.returncode == 0, completed.stderr
        reports.append(json.loads(report.read_text())['estimates'])
    for name, estimate in reports[0].items():
        if isinstance(estimate['value'], bool):
            assert reports[1][name]['value'] == estimate['value']
        else:
            assert reports[1][name]['value'] == pytest.approx(
                estimate['value'], rel=1e-6, abs=1e-18), name


def test_bad_input_is_one_line_and_exit_2(runs, tmp_path):
    directory, csv, _ = runs
    header = 't,command,load_torque,measured_angle\n'
    (tmp_path / 'cols.csv').write_text('t,command\n0.001,0\n')
    (tmp_path / 'nan.csv').write_text(header + ''.join(
        f'{k / 1000:.3f},0,0,{"nan" if k == 7 else "0"}\n' for k in range(1, 1500)))
    (tmp_path / 'short.csv').write_text(header + ''.join(
        f'{k / 1000:.3f},0,0,0\n' for k in range(1, 50)))
    (tmp_path / 'params.yaml').write_text('eha:\n  ros__parameters:\n    kp_a_per_rad: -1\n')
    cases = [
        ((tmp_path / 'cols.csv',), 'missing column(s) load_torque, measured_angle'),
        ((tmp_path / 'nan.csv',), 'measured_angle is not finite at sample 6'),
        ((tmp_path / 'short.csv',), 'too short to identify anything'),
        ((tmp_path / 'none.mcap',), 'no such file'),
        ((csv, '--plot', tmp_path / 'fit.pdf'), 'expected a .png'),
        ((csv, '--params', tmp_path / 'params.yaml'), 'kp_a_per_rad'),
        ((csv, '--optimiser', 'newton'), 'invalid choice'),
        ((csv, '--noise=-1e-4'), 'must be >= 0 rad'),
        ((csv, '--noise', 'nan'), 'is not finite'),
    ]
    for args, message in cases:
        completed = run_module('eha_ros.cli.identify', *args)
        assert completed.returncode == 2, (args, completed.stdout, completed.stderr)
        assert message in completed.stderr, (args, completed.stderr)
        assert len(completed.stderr.strip().splitlines()) == 1, completed.stderr
        assert 'Traceback' not in completed.stderr


def test_the_sensor_noise_is_estimated_from_the_run_or_given(tmp_path):
    # White noise of 1e-4 rad injected on the sensor: the estimate (the MAD of the
    # measured angle's second differences) is within 5 % of it; a given level is used as
    # given, and the report says which.
    csv = tmp_path / 'noisy.csv'
    completed = run_module('eha_ros.cli.sim', *SINE, '--fault', 'sensor_noise_rad=1e-4',
                           '--csv', csv)
    assert completed.returncode == 0, completed.stderr
    for extra, source in (((), 'estimated'), (('--noise', '2e-4'), 'given')):
        report = tmp_path / f'{source}.json'
        completed = run_module('eha_ros.cli.identify', csv, '--json', report, *extra,
                               timeout_s=120)
        assert completed.returncode == 0, completed.stderr
        noise = json.loads(report.read_text())['sensor_noise']
        assert noise['source'] == source
        (line,) = [line for line in completed.stdout.splitlines()
                   if line.startswith('sensor noise: ')]
        assert f'({source}' in line
        if extra:
            assert noise['rad'] == 2e-4
        else:
            assert noise['rad'] == pytest.approx(1e-4, rel=0.05)


def test_without_the_optimiser_library_it_says_so_in_one_line(runs):
    _, csv, _ = runs
    code = ('import sys; sys.modules["cma"] = None\n'
            'from eha_ros.cli.identify import main\n'
            f'sys.exit(main([{str(csv)!r}]))\n')
    completed = subprocess.run([sys.executable, '-c', code], cwd=REPO, env=node_env(),
                               capture_output=True, text=True, timeout=60)
    assert completed.returncode == 2
    assert completed.stderr.strip() == ('eha_identify: error: cma is not installed: '
                                        'pip install eha_ros[health] (or pip install cma)')


def test_the_node_and_the_demo_never_load_the_health_layer_or_its_libraries():
    code = ('import sys\n'
            'import eha_ros.cli.node, eha_ros.cli.demo\n'
            'loaded = [m for m in ("cma", "progpy", "eha_ros.health") if m in sys.modules]\n'
            'assert not loaded, loaded\n')
    completed = subprocess.run([sys.executable, '-c', code], cwd=REPO, env=node_env(),
                               capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
