"""Scenarios of several actuators: the format, the params file, the errors, the fleet run."""

import os

from eha_ros import make_model
from eha_ros.model.actuators import Actuators
from eha_ros.model.parameters import preset
from eha_ros.sim.config_files import config_dir
from eha_ros.sim.fleet_simulation import csv_columns, simulate_fleet
from eha_ros.sim.profiles import parse_profile
from eha_ros.sim.scenario import load_scenario, read_params_file, ScenarioError
from eha_ros.sim.simulation import simulate
import numpy as np
import pytest

AIRCRAFT = ['left_aileron', 'right_aileron', 'left_elevator', 'right_elevator', 'rudder',
            'left_spoiler', 'right_spoiler']


def write(tmp_path, text, name='case.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def run(scenario):
    """Run a scenario as eha_sim does: one model, or one fleet of its actuators."""
    if not scenario.actuators:
        model = make_model(scenario.model, scenario.params(), scenario.dt_s)
        return simulate(model, scenario.command, scenario.load, scenario.duration_s,
                        scenario.faults)
    return simulate_fleet(scenario.model, scenario.names(), scenario.parameter_sets(),
                          scenario.profiles(), scenario.duration_s, scenario.dt_s,
                          scenario.fault_sets())


@pytest.mark.parametrize('name', sorted(
    f[:-5] for f in os.listdir(os.path.join(config_dir(), 'scenarios')) if f.endswith('.yaml')))
def test_every_shipped_scenario_loads_and_runs(name):
    scenario = load_scenario(name)
    result = run(scenario)
    assert result.steps == round(scenario.duration_s / scenario.dt_s)
    assert np.all(np.isfinite(result.angle))


def test_the_aircraft_manoeuvre_runs_the_params_files_actuators_with_its_parameters():
    scenario = load_scenario('aircraft_manoeuvre')
    assert scenario.names() == tuple(AIRCRAFT)
    assert scenario.params_file == os.path.join(config_dir(), 'aircraft.yaml')
    assert (scenario.model, scenario.dt_s, scenario.duration_s) == ('first_order', 1e-3, 3.0)
    # Exactly what the node computes from the file: Actuators.parameter_values of its values.
    _, values = read_params_file('aircraft.yaml')
    actuators = Actuators(values['actuators'])
    assert scenario.parameter_sets() == actuators.parameter_sets(
        actuators.parameter_values(values))
    sets = dict(zip(AIRCRAFT, scenario.parameter_sets()))
    assert sets['rudder'].inertia_kg_m2 == 0.002
    assert sets['left_spoiler'].aiding_efficiency < 0.0 < sets['left_aileron'].aiding_efficiency
    # The roll doublet is in opposite senses, the spoilers deploy, the loads oppose.
    left, right = scenario.actuators[0], scenario.actuators[1]
    for t in (0.5, 1.5, 2.5):
        assert left.command.value(t) == -right.command.value(t)
    assert scenario.actuators[5].command.value(2.0) > 0.0 < scenario.actuators[5].load.value(2.0)


def test_actuators_are_ordered_as_written_and_take_the_top_level_defaults(tmp_path):
    scenario = load_scenario(write(tmp_path, """
command: step:2deg@0.1
load: const:1
preset: irreversible
parameters: {static_friction_nm: 2.0, rudder.kp_a_per_rad: 0.04}
duration_s: 0.2
actuators:
  rudder: {command: 'sine:5deg,1'}
  elevator: {load: const:-2, preset: reversible, parameters: {inertia_kg_m2: 0.002}}
  aileron:
"""))
    assert scenario.names() == ('rudder', 'elevator', 'aileron')
    assert scenario.profiles() == (
        (parse_profile('sine:5deg,1'), parse_profile('const:1')),
        (parse_profile('step:2deg@0.1'), parse_profile('const:-2')),
        (parse_profile('step:2deg@0.1'), parse_profile('const:1')))
    rudder, elevator, aileron = scenario.parameter_sets()
    assert (rudder.kp_a_per_rad, elevator.kp_a_per_rad) == (0.04, 0.05)
    assert rudder.static_friction_nm == elevator.static_friction_nm == 2.0
    assert elevator.inertia_kg_m2 == 0.002 and aileron.inertia_kg_m2 == 0.001
    assert rudder.aiding_efficiency < 0.0 < elevator.aiding_efficiency


def test_a_one_actuator_scenario_is_as_it_was(tmp_path):
    scenario = load_scenario('paper_fig4')
    assert scenario.actuators == () and scenario.params_file == ''
    assert scenario.parameter_sets() == (scenario.params(),)
    # A params file of one actuator (no actuators list) keeps it a one-actuator scenario.
    scenario = load_scenario(write(tmp_path, 'params_file: eha.yaml\ncommand: step:1deg\n'
                                   'parameters: {kp_a_per_rad: 0.06}\n'))
    assert scenario.actuators == () and scenario.params_file.endswith('eha.yaml')
    assert scenario.params() == preset('reversible', kp_a_per_rad=0.06)


def test_each_actuator_of_a_fleet_run_is_bit_identical_to_its_run_alone():
    scenario = load_scenario('aircraft_manoeuvre')
    scenario.duration_s = 1.0
    together = run(scenario)
    assert together.command.shape == (1000, 7)
    for i, params in enumerate(scenario.parameter_sets()):
        command, load = scenario.profiles()[i]
        alone = simulate(make_model(scenario.model, params, scenario.dt_s), command, load,
                         scenario.duration_s)
        mine = together.result(i)
        for name in ('command', 'load_torque', 'angle', 'motor_torque', 'pressure', 'stuck'):
            assert np.array_equal(getattr(mine, name), getattr(alone, name)), (i, name)
    assert csv_columns(['a'])[:4] == ('t', 'a/command', 'a/load_torque', 'a/angle')


def test_a_params_file_with_a_wildcard_section_and_a_path(tmp_path):
    write(tmp_path, """/**:
  ros__parameters:
    actuators: [b, a]
    rate: 500
    a: {static_friction_nm: 2.5}
""", 'node.yaml')
    scenario = load_scenario(write(tmp_path, """
params_file: node.yaml
command: step:1deg
actuators: {a: {command: step:3deg}}
"""))
    assert scenario.names() == ('b', 'a')  # the file's order: the node's
    assert scenario.dt_s == 1 / 500.0
    assert scenario.parameter_sets()[1].static_friction_nm == 2.5
    assert scenario.profiles()[0][0] == parse_profile('step:1deg')


@pytest.mark.parametrize('text, words', [
    ('actuators: {a: {command: step:1, gain: 2}}', "actuators.a: unknown key 'gain'"),
    ('actuators: {a: {command: sine:1}}', 'actuators.a.command'),
    ('actuators: {a: {load: const:1}}', 'actuators.a: no command'),
    ('actuators: {2b: {command: step:1}, a: {command: step:1}}', 'actuators'),
    ('actuators: [a, b]', 'actuators: must be a mapping'),
    ('actuators:\n  a: {command: step:1}\n  a: {command: step:2}', "'a' is given twice"),
    ('actuators: {a: {command: step:1}, b: {command: step:1}}\nfaults: [jam=true@0.1]',
     'faults'),
    ('actuators: {a: {command: step:1}, b: {command: step:1}}\n'
     'parameters: {c.kp_a_per_rad: 1.0}', 'c.kp_a_per_rad'),
    ('actuators: {a: {command: step:1}, b: {command: step:1, '
     'parameters: {static_friction_nm: 0.1}}}', 'b.dynamic_friction_nm'),
    ('actuators: {a: {command: step:1}, b: {command: step:1, preset: sticky}}', 'b.preset'),
    ('params_file: aircraft.yaml\nactuators: {nose_wheel: {command: step:1}}', 'nose_wheel'),
    ('params_file: no_such_file.yaml\ncommand: step:1', 'no_such_file.yaml'),
    ('params_file: broken.yaml\ncommand: step:1', 'does not parse'),
    ('params_file: other.yaml\ncommand: step:1', 'ros__parameters'),
])
def test_bad_scenarios_of_several_actuators_are_rejected_naming_the_problem(
        tmp_path, text, words):
    write(tmp_path, 'eha: {ros__parameters: [unclosed\n', 'broken.yaml')
    write(tmp_path, 'other_node: {ros__parameters: {rate: 10.0}}\n', 'other.yaml')
    with pytest.raises(ScenarioError, match=words.replace('.', r'\.')):
        load_scenario(write(tmp_path, text))
