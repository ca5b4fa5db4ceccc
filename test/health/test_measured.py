"""Reading a measured run for identification: CSV, run files, and what is refused.

The runs are written by ``eha_sim`` (its CSV and its run file of the same run), so the
reader is checked against files it did not write.
"""

from eha_ros.health.measured import MeasuredRunError, nominal_parameters, read_measured
from eha_ros.model.parameters import preset
import numpy as np
import pytest
from ros_helpers import run_module


@pytest.fixture(scope='module')
def sim_run(tmp_path_factory):
    directory = tmp_path_factory.mktemp('measured')
    csv, mcap = directory / 'run.csv', directory / 'run.mcap'
    completed = run_module('eha_ros.cli.sim', '--command', 'step:5deg@0.1', '--load',
                           'const:3', '--duration', '1.0', '--preset', 'irreversible',
                           '--csv', csv, '--mcap', mcap)
    assert completed.returncode == 0, completed.stderr
    return csv, mcap


def test_a_csv_and_the_run_file_of_the_same_run_read_the_same(sim_run):
    csv, mcap = sim_run
    from_csv, from_file = read_measured(str(csv)), read_measured(str(mcap))
    assert from_csv.dt == pytest.approx(1e-3) and from_file.dt == 1e-3
    assert len(from_csv.command) == len(from_file.command) == 1000
    assert np.array_equal(from_csv.command, from_file.command)
    assert np.array_equal(from_csv.load, from_file.load)
    assert np.array_equal(from_csv.samples, from_file.samples)
    for name in ('measured_angle', 'current', 'pressure'):
        assert np.array_equal(from_csv.signals[name], from_file.signals[name]), name
    # The run file knows its preset; a CSV takes the default unless told.
    assert from_file.params == preset('irreversible')
    assert from_csv.params == preset('reversible')
    assert read_measured(str(csv), preset('irreversible')).params == preset('irreversible')


def write(path, text):
    path.write_text(text)
    return str(path)


def test_bad_input_is_one_clear_error(tmp_path, sim_run):
    rows = '\n'.join(f'{k * 1e-3:.3f},0.1,0,0.05' for k in range(1, 2001))
    cases = {
        'missing column': (write(tmp_path / 'a.csv', 't,command,load_torque\n0.001,0,0\n'),
                           'missing column(s) measured_angle'),
        'NaN sample': (write(tmp_path / 'b.csv', 't,command,load_torque,measured_angle\n'
                             + rows.replace('0.05', 'nan', 1)),
                       'measured_angle is not finite at sample 0'),
        'too short': (write(tmp_path / 'c.csv', 't,command,load_torque,measured_angle\n'
                            + '\n'.join(rows.splitlines()[:100])), 'too short'),
        'not numbers': (write(tmp_path / 'd.csv', 't,command,load_torque,measured_angle\n'
                              'a,b,c,d\n'), 'line 2: not a row of numbers'),
        'uneven time': (write(tmp_path / 'e.csv', 't,command,load_torque,measured_angle\n'
                              + rows.replace('0.500,', '0.5004,')), 'not uniform'),
        'no file': (str(tmp_path / 'none.csv'), 'no such file'),
        'not a run file': (write(tmp_path / 'f.mcap', 'hello'), 'f.mcap'),
    }
    for name, (path, message) in cases.items():
        with pytest.raises(MeasuredRunError) as caught:
            read_measured(path)
        text = str(caught.value)
        assert message in text and '\n' not in text, (name, text)


def test_nominal_parameters_come_from_a_preset_and_named_values():
    assert nominal_parameters({}) == preset('reversible')
    got = nominal_parameters({'preset': 'irreversible', 'kp_a_per_rad': 0.06,
                              'fault.jam': True, 'rate_hz': 1000})
    assert got == preset('irreversible').replace(kp_a_per_rad=0.06)
