"""eha_replay --csv/--plot --start/--end --actuator: the window, the actuator, the angles.

The runs are recorded offline (the real model, the real recorder): the seven surfaces
of aircraft_manoeuvre with a position sensor bias on the rudder (its measured angle is
not its true one), and the one-actuator paper_fig4 run. The truth the exports are
checked against is the offline simulation itself.
"""

import csv
import math
import os
import subprocess
import sys

from eha_ros import make_model
from eha_ros.cli import replay as replay_cli
from eha_ros.health.measured import read_measured
from eha_ros.recording.run_recorder import record_simulation
from eha_ros.sim.fleet_simulation import simulate_fleet
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import CSV_COLUMNS, CSV_HEADER, simulate
from matplotlib.figure import Figure
import numpy as np
import pytest
from ros_helpers import node_env, REPO

BIAS_RAD = 0.01
START_S, END_S = 0.5, 1.25


def replay(*args):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', *map(str, args)],
                          cwd=REPO, env=node_env(), capture_output=True, text=True,
                          timeout=120)


@pytest.fixture(scope='module')
def aircraft(tmp_path_factory):
    """Return (run path, the offline FleetResult) of the seven surfaces, rudder biased."""
    case = load_scenario('aircraft_manoeuvre')
    names = case.names()
    faults = list(case.fault_sets())
    rudder = names.index('rudder')
    faults[rudder] = faults[rudder].replace(sensor_bias_rad=BIAS_RAD)
    result = simulate_fleet(case.model, names, case.parameter_sets(), case.profiles(),
                            case.duration_s, case.dt_s, tuple(faults))
    parameters = dict(case.run_parameters(), **{'rudder.fault.sensor_bias_rad': BIAS_RAD})
    path = tmp_path_factory.mktemp('aircraft') / 'run.mcap'
    recorder = record_simulation(os.fspath(path), result, preset=case.preset,
                                 parameters=parameters)
    assert recorder.error is None
    return path, result


@pytest.fixture(scope='module')
def single(tmp_path_factory):
    """Return (run path, the offline SimulationResult) of paper_fig4."""
    case = load_scenario('paper_fig4')
    result = simulate(make_model(case.model, case.params(), case.dt_s), case.command,
                      case.load, case.duration_s)
    path = tmp_path_factory.mktemp('single') / 'run.mcap'
    record_simulation(os.fspath(path), result, preset=case.preset, params=case.params())
    return path, result


def read_csv(path):
    with open(path, newline='') as stream:
        rows = list(csv.reader(stream))
    return rows[0], np.array(rows[1:], dtype=float)


def test_the_csv_holds_the_window_of_the_named_actuator_s_columns(aircraft, tmp_path):
    path, truth = aircraft
    out = tmp_path / 'rudder.csv'
    done = replay(path, '--actuator', 'rudder', '--csv', out, '--start', START_S,
                  '--end', END_S)
    assert done.returncode == 0, done.stdout + done.stderr
    header, rows = read_csv(out)
    assert header == ['t'] + [f'rudder/{name}' for name in CSV_COLUMNS[1:]]
    t = rows[:, 0]
    assert START_S <= t.min() and t.max() <= END_S
    assert (t[0], t[-1]) == (START_S, END_S)  # steps 500 and 1250 end there
    assert len(t) == round((END_S - START_S) / truth.dt) + 1
    steps = np.round(t / truth.dt).astype(int) - 1  # row k of the run is step k + 1
    rudder = truth.names.index('rudder')
    column = {name: rows[:, header.index(name)] for name in header}
    np.testing.assert_array_equal(column['rudder/angle'], truth.angle[steps, rudder])
    np.testing.assert_array_equal(column['rudder/measured_angle'],
                                  truth.measured_angle[steps, rudder])
    np.testing.assert_array_equal(column['rudder/command'], truth.command[steps, rudder])
    # the true angle and what the biased sensor reads, each in its column
    np.testing.assert_allclose(column['rudder/measured_angle'] - column['rudder/angle'],
                               BIAS_RAD, atol=1e-12)
    # eha_identify reads one actuator's named columns
    measured = read_measured(os.fspath(out))
    np.testing.assert_array_equal(measured.signals['measured_angle'],
                                  truth.measured_angle[steps, rudder])


def test_another_actuator_exports_its_own_values(aircraft, tmp_path):
    path, truth = aircraft
    out = tmp_path / 'left_aileron.csv'
    done = replay(path, '--actuator', 'left_aileron', '--csv', out, '--start', 1.0)
    assert done.returncode == 0, done.stdout + done.stderr
    header, rows = read_csv(out)
    assert header[1:] == [f'left_aileron/{name}' for name in CSV_COLUMNS[1:]]
    i = truth.names.index('left_aileron')
    kept = truth.t >= 1.0
    np.testing.assert_array_equal(rows[:, 0], truth.t[kept])
    np.testing.assert_array_equal(rows[:, header.index('left_aileron/angle')],
                                  truth.angle[kept, i])
    np.testing.assert_array_equal(rows[:, header.index('left_aileron/measured_angle')],
                                  rows[:, header.index('left_aileron/angle')])  # no fault


def test_a_one_actuator_export_keeps_eha_sim_s_layout(single, tmp_path):
    path, truth = single
    out = tmp_path / 'window.csv'
    done = replay(path, '--csv', out, '--end', 0.2)
    assert done.returncode == 0, done.stdout + done.stderr
    with open(out) as stream:
        assert stream.readline() == CSV_HEADER
    _, rows = read_csv(out)
    kept = truth.t <= 0.2
    np.testing.assert_array_equal(rows[:, 0], truth.t[kept])
    np.testing.assert_array_equal(rows[:, CSV_COLUMNS.index('angle')], truth.angle[kept])


def test_the_plot_names_the_actuator_the_window_and_each_angle(aircraft, tmp_path,
                                                               monkeypatch, capsys):
    path, _ = aircraft
    saved = []
    save = Figure.savefig

    def keep(figure, *args, **kwargs):
        saved.append(figure)
        return save(figure, *args, **kwargs)
    monkeypatch.setattr(Figure, 'savefig', keep)
    status = replay_cli.main([os.fspath(path), '--actuator', 'rudder', '--plot',
                              os.fspath(tmp_path / 'rudder.png'), '--start', str(START_S),
                              '--end', str(END_S)])
    assert status == 0, capsys.readouterr()
    (figure,) = saved
    assert (tmp_path / 'rudder.png').stat().st_size > 0
    title = figure.get_suptitle()
    assert 'actuator rudder' in title and f't {START_S:g} to {END_S:g} s' in title
    angle_axes = figure.axes[0]
    labels = [line.get_label() for line in angle_axes.get_lines()]
    assert labels == ['command Com', 'true angle θ', 'measured angle']
    true_line, measured_line = angle_axes.get_lines()[1:]
    for line in (true_line, measured_line):
        x = line.get_xdata()
        assert START_S <= min(x) and max(x) <= END_S
    # the bias, in degrees, between the measured and the true line
    np.testing.assert_allclose(measured_line.get_ydata() - true_line.get_ydata(),
                               math.degrees(BIAS_RAD), atol=1e-9)


@pytest.mark.parametrize('window, message', [
    (('--start', '1', '--end', '0.5'), '--start 1 s must be before --end 0.5 s'),
    (('--start', '1', '--end', '1'), '--start 1 s must be before --end 1 s'),
    (('--start', '-0.1'), '--start: must be >= 0 s of model time'),
    (('--end', '0'), '--end: must be > 0 s of model time'),
    (('--start', 'nan'), "argument --start: 'nan' is not finite"),
    (('--end', 'inf'), "argument --end: 'inf' is not finite"),
    (('--end', '5'), '--end 5 s: after the end of the run (3 s of model time)'),
    (('--start', '3.5'), '--start 3.5 s: after the end of the run (3 s of model time)'),
    (('--start', '1.0001', '--end', '1.0004'), 'no model step of the run ends between'),
])
def test_a_bad_window_exits_2_in_one_line_and_leaves_no_csv(aircraft, tmp_path, window,
                                                            message):
    path, _ = aircraft
    out = tmp_path / 'out.csv'
    done = replay(path, '--actuator', 'rudder', '--csv', out, *window)
    assert done.returncode == 2, done.stdout + done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert done.stderr.startswith('eha_replay: error: ') and message in done.stderr
    assert not out.exists()


def test_a_window_without_an_export_is_a_usage_error(single):
    path, _ = single
    done = replay(path, '--start', '0.1')
    assert done.returncode == 2
    assert done.stderr.strip() == ('eha_replay: error: --start and --end choose the rows of '
                                   '--csv/--plot: add one')


def test_a_run_of_several_still_needs_the_actuator_named(aircraft, tmp_path):
    path, _ = aircraft
    done = replay(path, '--csv', tmp_path / 'x.csv', '--start', '0.5')
    assert done.returncode == 2
    assert '--csv/--plot export one actuator: add --actuator NAME' in done.stderr
