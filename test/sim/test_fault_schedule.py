"""Fault specs and schedules: parsing, errors, and faults applied at their step in a run."""

from eha_ros import make_model
from eha_ros.model.faults import Faults
from eha_ros.sim.fault_schedule import (FaultEvent, FaultSchedule, FaultScheduleError,
                                        parse_fault_spec)
from eha_ros.sim.profiles import parse_profile
from eha_ros.sim.scenario import load_scenario, ScenarioError
from eha_ros.sim.simulation import simulate
import numpy as np
import pytest


def test_specs_parse_name_value_time_and_ramp():
    assert parse_fault_spec('friction_factor=3@2.0~5') == FaultEvent('friction_factor', 3.0,
                                                                     2.0, 5.0)
    assert parse_fault_spec('jam=true@0.8') == FaultEvent('jam', True, 0.8, 0.0)
    assert parse_fault_spec(' runaway = -1 ') == FaultEvent('runaway', -1, 0.0, 0.0)
    assert parse_fault_spec('leakage_m3_per_s_pa=1e-13~0.1') == FaultEvent(
        'leakage_m3_per_s_pa', 1e-13, 0.0, 0.1)
    assert parse_fault_spec('oscillation_mode=solid').value == 'solid'


@pytest.mark.parametrize('spec, says', [
    ('friction_factor', 'NAME=VALUE'),
    ('friction_factor=', 'NAME=VALUE'),
    ('wobble=1', "unknown fault 'wobble'"),
    ('friction_factor=-3', 'in [0, 1000]'),
    ('jam=maybe', 'true or false'),
    ('runaway=0.5', 'an integer'),
    ('jam=true@-1', 'time must be a finite time >= 0'),
    ('jam=true@soon', 'time'),
    ('friction_factor=2~nan', 'ramp'),
    ('friction_factor=2@1@2', 'NAME=VALUE'),
    ('oscillation_at=valve', 'current, sensor'),
])
def test_bad_specs_are_refused_with_a_clear_message(spec, says):
    with pytest.raises(FaultScheduleError) as refused:
        parse_fault_spec(spec)
    assert says in str(refused.value) and repr(spec) in str(refused.value)


def test_events_apply_at_the_step_of_their_time_in_order():
    schedule = FaultSchedule.parse(['jam=true@0.0105', 'friction_factor=2@0.002~1',
                                    'jam=false@0.0105'])
    assert [e.name for e in schedule.events] == ['friction_factor', 'jam', 'jam']
    steps = schedule.by_step(1e-3)
    assert sorted(steps) == [2, 10]  # round(10.5) = 10
    faults = FaultSchedule.apply(Faults(), steps[2])
    assert faults.friction_factor == 2.0 and faults.ramp_s == 1.0
    assert FaultSchedule.apply(faults, steps[10]).jam is False


def test_a_simulated_run_takes_each_fault_at_its_step():
    schedule = FaultSchedule.parse(['jam=true@0.25'])
    result = simulate(make_model('first_order'), parse_profile('ramp:1'),
                      parse_profile('const:0'), 0.5, schedule)
    free = simulate(make_model('first_order'), parse_profile('ramp:1'),
                    parse_profile('const:0'), 0.5)
    k = 250  # the step starting at 0.25 s is jammed: row 249 is the last free one
    assert np.array_equal(result.angle[:k], free.angle[:k])
    assert np.all(result.angle[k - 1:] == result.angle[k - 1])
    assert free.angle[-1] > result.angle[-1]


def test_check_refuses_a_schedule_the_model_cannot_run():
    schedule = FaultSchedule.parse(['oscillation_amplitude=0.001', 'oscillation_hz=800@1'])
    with pytest.raises(FaultScheduleError, match='oscillation_hz at 1 s'):
        schedule.check('first_order', make_model('first_order').params, 1e-3)
    schedule.check('first_order', make_model('first_order').params, 1e-4)


def test_scenario_files_take_a_faults_list(tmp_path):
    path = tmp_path / 'jammed.yaml'
    path.write_text('command: step:10deg\nfaults: [jam=true@0.5, friction_factor=2@0.1~0.2]\n')
    scenario = load_scenario(str(path))
    assert [e.name for e in scenario.faults.events] == ['friction_factor', 'jam']
    path.write_text('command: step:10deg\nfaults: [jam=sometimes]\n')
    with pytest.raises(ScenarioError, match='jammed.yaml.*true or false'):
        load_scenario(str(path))
    path.write_text('command: step:10deg\nfaults: jam=true\n')
    with pytest.raises(ScenarioError, match='a list'):
        load_scenario(str(path))
