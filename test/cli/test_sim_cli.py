"""eha_sim end to end, as a subprocess: the CSV, scenarios, determinism and bad arguments."""

import csv
import math
import os
import subprocess
import sys

from eha_ros.recording.run_file import read_run
from eha_ros.sim.fleet_simulation import csv_columns
from eha_ros.sim.profiles import parse_profile
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import CSV_COLUMNS, MAX_STEPS, step_count
from interrupted_process import assert_interrupted, interrupt_when_working
import numpy as np
import pytest
from sim_cli_process import eha_sim, PACKAGE_ROOT


def read_csv(path):
    """Return the header and the rows (as float lists) of a CSV file."""
    with open(path, newline='') as stream:
        rows = list(csv.reader(stream))
    return tuple(rows[0]), np.array([[float(v) for v in row] for row in rows[1:]])


def column(rows, name):
    return rows[:, CSV_COLUMNS.index(name)]


def test_csv_has_one_row_per_step_with_the_profiles(tmp_path):
    command, load = 'sine:5deg,3@0.01+step:2deg@0.1', 'ramp:20@0.05+const:-1@0.2'
    run = eha_sim('--duration', 0.3, '--dt', 2e-3, '--command', command, '--load', load,
                  '--csv', 'run.csv', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ''
    header, rows = read_csv(tmp_path / 'run.csv')
    assert header == CSV_COLUMNS
    assert rows.shape == (150, len(CSV_COLUMNS))
    dt = 2e-3
    k = np.arange(150)
    assert np.array_equal(column(rows, 't'), (k + 1) * dt)
    assert column(rows, 'command').tolist() == [parse_profile(command).value(i * dt) for i in k]
    assert column(rows, 'load_torque').tolist() == [parse_profile(load).value(i * dt) for i in k]
    assert set(column(rows, 'stuck')) <= {0.0, 1.0}
    for word in ('first_order', 'reversible', 'steps: 150', 'settle time', 'overshoot',
                 'final angle', 'wall time', 'real-time factor'):
        assert word in run.stdout


def test_defaults_are_the_20_deg_step_without_load(tmp_path):
    run = eha_sim('--csv', 'run.csv', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    _, rows = read_csv(tmp_path / 'run.csv')
    assert len(rows) == 1500
    assert np.all(column(rows, 'command') == math.radians(20.0))
    assert np.all(column(rows, 'load_torque') == 0.0)


def test_paper_scenario_runs_with_its_profiles(tmp_path):
    run = eha_sim('--scenario', 'paper_fig4', '--csv', 'run.csv', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert 'paper_fig4' in run.stdout
    _, rows = read_csv(tmp_path / 'run.csv')
    assert len(rows) == 1500
    start = column(rows, 't') - 1e-3
    expected = np.where(start >= 0.5, 10.0 * np.sin(2.0 * np.pi * 2.0 * (start - 0.5)), 0.0)
    assert np.allclose(column(rows, 'load_torque'), expected, rtol=0.0, atol=1e-9)
    assert np.all(column(rows, 'command') == math.radians(20.0))


def test_options_override_the_scenario(tmp_path):
    run = eha_sim('--scenario', 'paper_fig4', '--duration', 0.2, '--model', 'second_order',
                  '--set', 'travel_limit_rad=10deg', '--csv', 'run.csv', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert 'second_order' in run.stdout and 'sub-steps' in run.stdout
    _, rows = read_csv(tmp_path / 'run.csv')
    assert len(rows) == 200
    # The 20 deg command is beyond the 10 deg stop set on the command line.
    assert np.max(np.abs(column(rows, 'angle'))) <= math.radians(10.0)
    assert np.max(column(rows, 'angle')) == pytest.approx(math.radians(10.0), abs=1e-12)


@pytest.mark.parametrize('model', ['first_order', 'second_order'])
def test_two_runs_write_byte_identical_csvs(tmp_path, model):
    for name in ('a.csv', 'b.csv'):
        run = eha_sim('--scenario', 'paper_fig4', '--model', model, '--csv', name,
                      cwd=tmp_path)
        assert run.returncode == 0, run.stderr
    assert (tmp_path / 'a.csv').read_bytes() == (tmp_path / 'b.csv').read_bytes()


BAD_ARGUMENTS = [
    (['--bogus', '1'], '--bogus'),
    (['--model', 'third_order'], 'third_order'),
    (['--command', 'step:abc'], 'abc'),
    (['--load', 'sine:10'], 'sine'),
    (['--set', 'no_such_parameter=1'], 'no_such_parameter'),
    (['--set', 'kp_a_per_rad'], 'NAME=VALUE'),
    (['--set', 'kp_a_per_rad=1deg'], 'kp_a_per_rad'),
    (['--set', 'dynamic_friction_nm=2'], 'dynamic_friction_nm'),
    (['--set', 'opposing_efficiency=0'], 'opposing_efficiency'),
    (['--dt', '0'], 'dt'),
    (['--dt', '-1e-3'], 'dt'),
    (['--dt', 'nan'], 'dt'),
    (['--duration', '0'], 'duration'),
    (['--duration', 'inf'], 'not finite'),
    (['--dt', '2'], 'must be <= 1 s'),
    # A sine at or above the Nyquist frequency of the step would be played aliased.
    (['--command', 'sine:1deg,500'], 'command: a sine of 500 Hz is not below the Nyquist '
     'frequency 500 Hz of a sample every 0.001 s'),
    (['--load', 'const:1+sine:2,60', '--dt', '0.01'], 'load: a sine of 60 Hz'),
    (['--scenario', 'tracking_sine', '--dt', '0.5'], 'Nyquist frequency 1 Hz'),
    # Above the memory limit (MAX_RUN_BYTES), refused before anything is allocated.
    (['--duration', '1e5'], 'the limit is 1 GiB, 2097152 steps'),
    (['--scenario', 'aircraft_manoeuvre', '--duration', '2000'], 'steps of 7 actuators'),
    (['--csv', 'no_such_dir/run.csv'], 'no_such_dir'),
    (['--csv', '.'], 'directory'),
    (['--plot', 'run.svg'], '.png'),
    (['--scenario', 'no_such_scenario'], 'no_such_scenario'),
    (['--figure', 'fig4'], '--plot'),
    (['--figure', 'fig9', '--plot', 'f.png'], 'fig9'),
    (['--figure', 'fig4', '--plot', 'f.png', '--preset', 'irreversible'], '--preset'),
    (['--figure', 'inertia_sweep', '--plot', 'f.png', '--model', 'first_order'], '--model'),
    (['--fault', 'friction_factor=-1'], 'fault.friction_factor'),
    (['--fault', 'jam=true@later'], 'time'),
    (['--fault', 'oscillation_hz=900'], 'oscillation_hz'),
    (['--fault', 'jam=true', '--mcap', 'run.mcap'], '--mcap'),
    (['--figure', 'faults', '--plot', 'f.png', '--fault', 'jam=true'], '--fault'),
    (['--set', 'rudder.kp_a_per_rad=0.1'], 'rudder.kp_a_per_rad'),
    (['--scenario', 'aircraft_manoeuvre', '--command', 'step:1'], '--command'),
    (['--scenario', 'aircraft_manoeuvre', '--fault', 'jam=true'], '--fault'),
    (['--scenario', 'aircraft_manoeuvre', '--set', 'nose_wheel.kp_a_per_rad=0.1'],
     'nose_wheel.kp_a_per_rad'),
    (['--scenario', 'aircraft_manoeuvre', '--set', 'rudder.static_friction_nm=0.1'],
     'rudder.dynamic_friction_nm'),
    (['--scenario', 'aircraft_manoeuvre', '--figure', 'fig4', '--plot', 'f.png'],
     'several actuators'),
]


@pytest.mark.parametrize('arguments, named', BAD_ARGUMENTS)
def test_bad_arguments_give_one_line_and_status_2(tmp_path, arguments, named):
    (tmp_path / 'kept.csv').write_text('precious\n')
    # Where a run case has no --csv of its own, an existing CSV must survive the failure.
    extra = [] if {'--csv', '--figure'} & set(arguments) else ['--csv', 'kept.csv']
    run = eha_sim(*arguments, *extra, cwd=tmp_path)
    assert run.returncode == 2
    assert run.stdout == ''
    lines = run.stderr.splitlines()
    assert len(lines) == 1, run.stderr
    assert lines[0].startswith('eha_sim: error: ')
    assert named in lines[0]
    # Nothing was written or clobbered.
    assert (tmp_path / 'kept.csv').read_text() == 'precious\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['kept.csv']


def test_faults_change_the_run_and_are_printed(tmp_path):
    run = eha_sim('--fault', 'sensor_bias_rad=0.01@0.2', '--fault', 'friction_factor=0',
                  '--set', 'ki_a_per_rad_s=0.5', '--duration', '6', '--csv', 'f.csv',
                  cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert 'fault: sensor_bias_rad = 0.01 from 0.2 s' in run.stdout
    _, rows = read_csv(tmp_path / 'f.csv')
    # The loop holds the measured angle at the command: the true one settles 0.01 rad low.
    assert column(rows, 'angle')[-1] == pytest.approx(math.radians(20.0) - 0.01, abs=1e-6)


def test_bad_scenario_file_is_one_line(tmp_path):
    (tmp_path / 'broken.yaml').write_text('command: step:20deg\nmodel: [unclosed\n')
    run = eha_sim('--scenario', 'broken.yaml', cwd=tmp_path)
    assert run.returncode == 2
    assert len(run.stderr.splitlines()) == 1 and 'broken.yaml' in run.stderr


def test_an_undecodable_scenario_or_params_file_is_one_line_naming_it(tmp_path):
    (tmp_path / 'noise.yaml').write_bytes(bytes(range(128, 256)) * 4)
    (tmp_path / 'latin1.yaml').write_bytes('eha:\n  ros__parameters:\n    joint_name: '
                                           'gouverne_\xe9\n'.encode('latin-1'))
    (tmp_path / 'uses_it.yaml').write_text('params_file: latin1.yaml\ncommand: step:1deg\n')
    for name, problem in (('noise.yaml', 'noise.yaml: not UTF-8 text (byte 0x80 at offset 0)'),
                          ('uses_it.yaml', 'latin1.yaml: not UTF-8 text (byte 0xe9')):
        run = eha_sim('--scenario', name, cwd=tmp_path)
        assert run.returncode == 2
        assert run.stdout == '' and len(run.stderr.splitlines()) == 1, run.stderr
        assert problem in run.stderr


def test_a_scenario_file_sampling_its_sine_too_slowly_is_refused(tmp_path):
    (tmp_path / 'fast.yaml').write_text('command: sine:1deg,30\ndt_s: 0.02\n')
    (tmp_path / 'several.yaml').write_text(
        'actuators:\n  a: {command: step:1}\n  b:\n    command: step:1\n'
        '    load: sine:1,700\n')
    for name, message in (('fast.yaml', 'command: a sine of 30 Hz'),
                          ('several.yaml', 'actuators.b.load: a sine of 700 Hz')):
        run = eha_sim('--scenario', name, cwd=tmp_path)
        assert run.returncode == 2 and len(run.stderr.splitlines()) == 1, run.stderr
        assert f'{name}: {message} is not below the Nyquist frequency' in run.stderr


def test_the_memory_limit_is_exact_to_the_step(tmp_path):
    # 2097152 steps of one actuator fit the limit, one more does not. Checked, not run:
    # the check comes before --figure's missing --plot is reported.
    run = eha_sim('--duration', 2097.152, '--figure', 'fig4', cwd=tmp_path)
    assert run.returncode == 2 and 'needs --plot' in run.stderr, run.stderr
    run = eha_sim('--duration', 2097.153, '--figure', 'fig4', cwd=tmp_path)
    assert run.returncode == 2 and 'is 2097153 steps' in run.stderr, run.stderr


def test_ctrl_c_during_a_run_exits_2_interrupted_and_writes_nothing(tmp_path):
    # Two million second-order steps: far longer than the test waits for.
    status, out, err = interrupt_when_working(
        'eha_ros.cli.sim', ['--model', 'second_order', '--duration', 2000, '--csv', 'run.csv'],
        lambda out, err: 'steps: 2000000 x dt' in out, cwd=tmp_path)
    assert_interrupted(status, err, 'eha_sim')
    assert len(err.splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


def test_library_imports_need_no_matplotlib(tmp_path):
    code = ('import sys, eha_ros.cli.sim, eha_ros.sim.simulation, eha_ros.sim.figures; '
            'print("matplotlib" in sys.modules)')
    env = dict(os.environ, PYTHONPATH=PACKAGE_ROOT)
    run = subprocess.run([sys.executable, '-c', code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == 'False'


AIRCRAFT = ('left_aileron', 'right_aileron', 'left_elevator', 'right_elevator', 'rudder',
            'left_spoiler', 'right_spoiler')


def eha_replay(*args, cwd):
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [PACKAGE_ROOT, env.get('PYTHONPATH')]))
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', *map(str, args)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_a_scenario_of_several_actuators_writes_one_csv_a_plot_and_a_run_file(tmp_path):
    run = eha_sim('--scenario', 'aircraft_manoeuvre', '--duration', 1.2, '--set',
                  'right_aileron.static_friction_nm=2.0', '--csv', 'run.csv', '--plot',
                  'run.png', '--mcap', 'run.mcap', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert '7 actuators' in run.stdout
    for name in AIRCRAFT:
        assert f'{name}: settle time' in run.stdout
    header, rows = read_csv(tmp_path / 'run.csv')
    assert header == csv_columns(AIRCRAFT)
    assert rows.shape == (1200, len(header))
    scenario = load_scenario('aircraft_manoeuvre')
    for i, name in enumerate(AIRCRAFT):
        command, load = scenario.profiles()[i]
        start = rows[:, 0] - 1e-3
        assert np.allclose(rows[:, header.index(f'{name}/command')],
                           [command.value(t) for t in start], rtol=0.0, atol=1e-12)
        assert np.allclose(rows[:, header.index(f'{name}/load_torque')],
                           [load.value(t) for t in start], rtol=0.0, atol=1e-12)
    assert os.path.getsize(tmp_path / 'run.png') > 10_000
    # The run file is a node's of seven actuators: eha_replay reproduces it bit for bit.
    info = read_run(str(tmp_path / 'run.mcap')).info
    assert info.actuators == list(AIRCRAFT) and info.format == 4
    assert info.parameters['right_aileron.static_friction_nm'] == 2.0
    assert info.parameters['rudder.inertia_kg_m2'] == 0.002
    replay = eha_replay('run.mcap', cwd=tmp_path)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert 'the run is reproduced' in replay.stdout
    what_if = eha_replay('run.mcap', '--set', 'rudder.static_friction_nm=3', cwd=tmp_path)
    assert what_if.returncode == 0, what_if.stdout + what_if.stderr
    assert 'rudder.static_friction_nm=3.0' in what_if.stdout


def test_a_fleet_run_is_bounded_by_its_actuators_not_by_one_actuator(tmp_path):
    # Two actuators for 2.5 million steps: 0.6 GiB as a fleet, within the limit, though
    # more steps than one actuator's run may take; checked, not run.
    (tmp_path / 'two.yaml').write_text('actuators:\n  a: {command: step:1}\n'
                                       '  b: {command: step:2}\n')
    assert step_count(2500.0, 1e-3, 2) == 2_500_000 > MAX_STEPS
    run = eha_sim('--scenario', 'two.yaml', '--duration', 2500, '--figure', 'fig4',
                  cwd=tmp_path)
    assert run.returncode == 2 and '--figure needs --plot' in run.stderr, run.stderr
