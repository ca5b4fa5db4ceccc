"""The offline aircraft loop: it tracks, it is deterministic, the faults act as they must."""

import math

from eha_ros.flight.loop import fly
from eha_ros.flight.report import (fault_effects, format_effects, format_summary, step_times,
                                   summary)
from eha_ros.flight.scenario import load_flight_scenario
import numpy as np
import pytest


def _flight(name, duration_s):
    scenario = load_flight_scenario(name)
    scenario.duration_s = duration_s
    return scenario


def _at(run, name, t):
    return math.degrees(run.law_output(name)[round(t / run.dt) - 1])


def test_the_law_tracks_bank_and_pitch():
    run = fly(_flight('bank_doublet', 4.5))
    assert _at(run, 'bank_rad', 4.4) == pytest.approx(20.0, abs=1.5)
    assert _at(run, 'pitch_rad', 4.4) == pytest.approx(_at(run, 'pitch_ref_rad', 4.4), abs=0.5)
    run = fly(_flight('pitch_steps', 5.0))
    assert _at(run, 'pitch_rad', 4.9) == pytest.approx(_at(run, 'pitch_ref_rad', 4.9), abs=0.5)
    assert abs(_at(run, 'bank_rad', 4.9)) < 0.5
    figures = summary(run)
    assert figures['surfaces']['left_elevator']['peak_load_nm'] > 1.0
    assert len(format_summary(run, figures)) == 1 + len(run.names)


def test_two_flights_are_bit_identical():
    first, second = (fly(_flight('coordinated_turn', 1.5)) for _ in range(2))
    for name in ('state', 'command', 'load', 'angle', 'true_angle', 'law'):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name


def test_a_jammed_aileron_stays_put_and_the_bank_follows_more_slowly():
    faulty = _flight('jammed_aileron', 4.5)
    healthy_run, faulty_run = fly(faulty.healthy()), fly(faulty)
    left = faulty.config.actuator_names.index('left_aileron')
    right = faulty.config.actuator_names.index('right_aileron')
    jam = round(0.5 / faulty.config.dt)
    held = faulty_run.true_angle[jam:, left]
    assert np.all(held == held[0]) and abs(held[0]) < math.radians(0.2)
    assert np.ptp(healthy_run.true_angle[jam:, left]) > math.radians(10.0)
    # The bank still reaches 90 % of the step, later; the right aileron works harder.
    (healthy_time,), (faulty_time,) = (step_times(run, 'bank') for run in
                                       (healthy_run, faulty_run))
    assert faulty_time is not None and faulty_time > 1.2 * healthy_time
    assert _at(faulty_run, 'bank_rad', 4.4) == pytest.approx(20.0, abs=2.0)
    assert np.max(np.abs(faulty_run.true_angle[:, right])) > \
        np.max(np.abs(healthy_run.true_angle[:, right]))
    lines = format_effects(fault_effects(faulty_run, healthy_run))
    assert any(line.strip().startswith('left_aileron (from 0.5 s)') for line in lines)


def test_a_supply_pressure_loss_slows_the_elevators_and_the_pitch():
    faulty = _flight('elevator_pressure_loss', 5.0)
    healthy_run, faulty_run = fly(faulty.healthy()), fly(faulty)
    effects = fault_effects(faulty_run, healthy_run)
    (healthy_time,), (faulty_time,) = effects['pitch_90pct_times_s']
    assert faulty_time > 1.5 * healthy_time
    for name in ('left_elevator', 'right_elevator'):
        entry = effects['actuators'][name]
        assert entry['faulty_travel_deg'] < 0.5 * entry['healthy_travel_deg']
    assert effects['pitch_rms_error_deg'][1] > effects['pitch_rms_error_deg'][0]


def test_an_oscillating_rudder_shows_in_the_yaw_rate():
    faulty = _flight('rudder_oscillation', 6.0)
    healthy_run, faulty_run = fly(faulty.healthy()), fly(faulty)
    entry = fault_effects(faulty_run, healthy_run)['actuators']['rudder']
    healthy_amplitude, faulty_amplitude = entry['yaw_rate_amplitude_deg_s']
    assert entry['oscillation_hz'] == 1.5
    assert faulty_amplitude > 0.5 and faulty_amplitude > 20.0 * healthy_amplitude
