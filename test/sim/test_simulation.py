"""eha_ros.sim.simulation: the time convention, the record, the CSV and the run metrics."""

import csv
import math

from eha_ros import make_model
from eha_ros.model.outputs import OUTPUTS
from eha_ros.sim.profiles import parse_profile
from eha_ros.sim.simulation import (CSV_COLUMNS, MAX_STEPS, run_metrics, SETTLE_BAND,
                                    simulate, SimulationResult, step_count)
import numpy as np
import pytest

# Every output of the outputs table: (result field, ActuatorState attribute).
RECORDED = tuple((row.name, row.attribute) for row in OUTPUTS)


@pytest.mark.parametrize('model_name', ['first_order', 'second_order'])
def test_rows_are_the_steps_with_inputs_sampled_at_the_start(model_name):
    dt = 2e-3
    command = parse_profile('sine:5deg,3@0.01+step:2deg@0.1')
    load = parse_profile('ramp:20@0.05')
    result = simulate(make_model(model_name, dt=dt), command, load, 0.3)
    assert result.steps == 150 and result.model == model_name and result.dt == dt
    k = np.arange(150)
    assert np.array_equal(result.t, (k + 1) * dt)
    assert result.command.tolist() == [command.value(i * dt) for i in k]
    assert result.load_torque.tolist() == [load.value(i * dt) for i in k]
    # The record is the state after each step of the same model stepped by hand.
    reference = make_model(model_name, dt=dt)
    for i in k:
        state = reference.step(command.value(i * dt), load.value(i * dt))
        assert [getattr(result, name)[i] for name, _ in RECORDED] == [
            getattr(state, attribute) for _, attribute in RECORDED]
    assert result.stuck.dtype == bool and result.aiding.dtype == bool


@pytest.mark.parametrize('model_name', ['first_order', 'second_order'])
def test_a_step_at_t_acts_in_the_row_that_starts_at_t(model_name):
    dt = 1e-3
    result = simulate(make_model(model_name, dt=dt), parse_profile('step:10deg@0.01'),
                      parse_profile('const:0'), 0.02)
    # Row 9 ends at t = 0.01 s: the step has not been applied yet, nothing moved.
    assert result.t[9] == 10 * dt and result.command[9] == 0.0
    assert result.angle[9] == 0.0 and result.current[9] == 0.0
    # Row 10 is the step [0.01, 0.011): the command is there and the actuator responds.
    assert result.command[10] == math.radians(10.0) and result.current[10] > 0.0


def test_step_count():
    assert step_count(1.5, 1e-3) == 1500
    assert step_count(0.3, 2e-3) == 150
    assert step_count(1e-3, 1e-3) == 1
    for duration in (0.0, -1.0, math.nan, math.inf, 4e-4):
        with pytest.raises(ValueError, match='duration'):
            step_count(duration, 1e-3)
    with pytest.raises(ValueError, match='limit'):
        step_count((MAX_STEPS + 1) * 1e-3, 1e-3)


def test_cost_is_measured():
    result = simulate(make_model('first_order'), parse_profile('step:1deg'),
                      parse_profile('const:0'), 0.05)
    assert result.wall_time_s > 0.0 and result.substeps == 1
    assert result.duration_s == 50 * 1e-3
    assert result.real_time_factor == result.duration_s / result.wall_time_s
    second = simulate(make_model('second_order'), parse_profile('step:1deg'),
                      parse_profile('const:0'), 0.01)
    assert second.substeps == make_model('second_order').substeps > 1


def test_csv_columns_are_the_inputs_and_the_outputs_table():
    assert CSV_COLUMNS[:11] == ('t', 'command', 'load_torque', 'angle', 'velocity',
                                'motor_torque', 'friction_torque', 'stuck', 'spool_position',
                                'pressure', 'current')  # the documented CSV's columns kept
    assert CSV_COLUMNS[11:] == ('measured_angle',)  # then what the table added since
    assert set(CSV_COLUMNS[3:]) == {row.name for row in OUTPUTS if row.csv}


def test_csv_has_the_header_and_reads_back_bit_exactly(tmp_path):
    result = simulate(make_model('first_order'), parse_profile('step:20deg'),
                      parse_profile('sine:10,2@0.05'), 0.1)
    path = tmp_path / 'run.csv'
    result.write_csv(path)
    with open(path, newline='') as stream:
        rows = list(csv.reader(stream))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 1 + result.steps
    for index, name in enumerate(CSV_COLUMNS):
        column = [row[index] for row in rows[1:]]
        if name == 'stuck':
            assert set(column) <= {'0', '1'}
            assert [c == '1' for c in column] == result.stuck.tolist()
        else:
            assert [float(c) for c in column] == getattr(result, name).tolist()


def synthetic(angle, command, load=None, dt=1e-3):
    """Return a SimulationResult built from given arrays, to check the metrics by hand."""
    angle = np.asarray(angle, dtype=float)
    n = len(angle)
    zeros = np.zeros(n)
    return SimulationResult(
        model='first_order', dt=dt, substeps=1, wall_time_s=0.5, t=(np.arange(n) + 1.0) * dt,
        command=np.asarray(command, dtype=float),
        load_torque=zeros if load is None else np.asarray(load, dtype=float), angle=angle,
        velocity=zeros, motor_torque=zeros, friction_torque=zeros, stuck=zeros > 0,
        aiding=zeros > 0, spool_position=zeros, pressure=zeros, current=zeros,
        measured_angle=angle, applied_command=np.asarray(command, dtype=float),
        applied_load=zeros if load is None else np.asarray(load, dtype=float))


def test_metrics_of_a_first_order_lag():
    # theta = A*(1 - exp(-t/tau)) enters the 2 % band at t = tau*ln(1/0.02), never leaves.
    dt, tau, amplitude = 1e-3, 0.03, 0.5
    t = (np.arange(1000) + 1.0) * dt
    metrics = run_metrics(synthetic(amplitude * (1.0 - np.exp(-t / tau)),
                                    np.full(1000, amplitude)))
    expected = t[np.argmax(t >= tau * math.log(1.0 / SETTLE_BAND))]
    assert metrics.settle_time_s == pytest.approx(expected, abs=1e-12)
    assert metrics.overshoot_rad == 0.0
    assert metrics.final_angle_rad == amplitude * (1.0 - math.exp(-1.0 / tau))
    assert metrics.peak_error_rad == pytest.approx(amplitude * math.exp(-expected / tau))
    assert metrics.steps == 1000 and metrics.real_time_factor == 1.0 / 0.5


def test_metrics_with_overshoot_a_later_load_and_a_delayed_step():
    # Step of -1 rad at row 100, a 10 % overshoot at row 150, in band from row 200, a
    # load from row 500 that drives a 0.3 rad error at row 700.
    angle = np.zeros(1000)
    angle[100:] = -1.0
    angle[150] = -1.1
    angle[199] = -0.97
    angle[700] = -0.7
    command = np.where(np.arange(1000) >= 100, -1.0, 0.0)
    load = np.where(np.arange(1000) >= 500, 5.0, 0.0)
    metrics = run_metrics(synthetic(angle, command, load))
    assert metrics.settle_time_s == pytest.approx(0.201 - 0.100)
    assert metrics.overshoot_rad == pytest.approx(0.1)
    assert metrics.peak_error_rad == pytest.approx(0.3)


def test_metrics_without_a_settled_step():
    t = (np.arange(500) + 1.0) * 1e-3
    sine = run_metrics(synthetic(np.sin(t), np.sin(t - 1e-3)))
    assert sine.settle_time_s is None and sine.overshoot_rad is None
    assert sine.peak_error_rad == pytest.approx(np.max(np.abs(np.sin(t - 1e-3) - np.sin(t))))
    short = run_metrics(synthetic(np.linspace(0.0, 0.5, 500), np.full(500, 1.0)))
    assert short.settle_time_s is None and short.overshoot_rad == 0.0
    assert short.peak_error_rad == 1.0
