"""The fit of the catalogue's degradations against injected truth, on the manoeuvre.

The truth runs are made by the offline simulator (``eha_sim``'s ``simulate`` with its
fault schedule, on the scenario ``identification``), written as the CSV ``eha_sim --csv``
writes and read back: the identifier sees only the file. Sensor noise of 1e-4 rad
(seeded) is on every run. Tolerances: 5 % of the injected magnitude (10 % for
backlash), the targets of docs/prognostics.md, "Accuracy".
"""

from eha_ros import make_model
from eha_ros.health.identification import identify, Population, SEARCH, sensor_noise
from eha_ros.health.measured import MeasuredRun, read_measured
from eha_ros.health.progpy_model import track
from eha_ros.health.verdicts import THRESHOLDS, verdicts_right
from eha_ros.model.faults import Faults
from eha_ros.sim.fault_schedule import FaultSchedule
from eha_ros.sim.profiles import parse_profile
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import simulate
import numpy as np
import pytest

NOISE = ['sensor_noise_rad=1e-4', 'seed=3']
HEALTHY = {'friction_factor': 1.0, 'leakage_m3_per_s_pa': 0.0, 'supply_factor': 1.0,
           'valve_bias_a': 0.0, 'torque_motor_factor': 1.0, 'sensor_bias_rad': 0.0,
           'backlash_rad': 0.0}


def truth_run(tmp_path, faults, command=None, load=None, duration_s=None, noise=NOISE):
    """Write the manoeuvre (or the given profiles) with ``faults`` as a CSV; read it."""
    case = load_scenario('identification')
    model = make_model(case.model, case.params(), case.dt_s)
    result = simulate(model, parse_profile(command) if command else case.command,
                      parse_profile(load) if load else case.load,
                      duration_s or case.duration_s, FaultSchedule.parse(faults + noise))
    path = tmp_path / 'truth.csv'
    result.write_csv(str(path))
    return read_measured(str(path))


def assert_others_healthy(result, name):
    # The supply shows only once its stall torque nears the manoeuvre's load: above,
    # the run cannot tell it (docs/prognostics.md, "Identifiability").
    for other, healthy in HEALTHY.items():
        if other != name:
            allowed = ('healthy', 'not identified') if other == 'supply_factor' else (
                'healthy',)
            assert result.verdicts[other]['verdict'] in allowed, (other, result.estimates)
    for other in ('jam', 'spool_stuck'):
        assert result.estimates[other]['value'] is False


@pytest.mark.parametrize('name, value, tolerance', [
    ('friction_factor', 2.0, 0.05),
    ('leakage_m3_per_s_pa', 6e-14, 0.05),
    ('supply_factor', 0.75, 0.05),
    ('valve_bias_a', 5e-4, 0.05),
    ('torque_motor_factor', 0.7, 0.05),
    ('sensor_bias_rad', 5e-3, 0.05),
    ('backlash_rad', 5e-3, 0.10),
])
def test_a_single_degradation_is_estimated_within_its_target_with_the_right_verdict(
        tmp_path, name, value, tolerance):
    result = identify(truth_run(tmp_path, [f'{name}={value}']))
    estimate = result.estimates[name]
    assert estimate['value'] == pytest.approx(value, rel=tolerance), result.estimates
    assert estimate['identified']
    assert result.verdicts[name]['verdict'] == 'degraded'
    assert_others_healthy(result, name)
    # The fit explains the run down to the sensor noise.
    assert result.residual['measured_angle']['rms'] < 3e-4


def test_a_failed_supply_is_not_taken_for_leakage(tmp_path):
    # At 0.6 the stall torque is below the manoeuvre's 35 N*m load: the load drives the
    # surface back, and the noise in the loop moves the stall's pressure transients by
    # milliseconds. Weighed by its range the pressure's spikes outweighed the angle and
    # bought a leakage of about 5e-14 (degraded) on a run without any.
    result = identify(truth_run(tmp_path, ['supply_factor=0.6']))
    assert result.estimates['supply_factor']['value'] == pytest.approx(0.6, rel=0.05)
    assert result.verdicts['supply_factor']['verdict'] == 'failed'
    assert_others_healthy(result, 'supply_factor')


def test_friction_leakage_and_backlash_at_once_are_each_within_their_targets(tmp_path):
    # Friction and backlash both make a dead zone in the slow ramp, and the sensor noise
    # inside the loop dithers both: the fit must simulate its candidates with that
    # noise to find each at its value.
    injected = {'friction_factor': 2.0, 'leakage_m3_per_s_pa': 6e-14, 'backlash_rad': 3e-3}
    result = identify(truth_run(tmp_path, [f'{k}={v}' for k, v in injected.items()]))
    for name, value in injected.items():
        tolerance = 0.10 if name == 'backlash_rad' else 0.05
        assert result.estimates[name]['value'] == pytest.approx(value, rel=tolerance), name
        assert result.estimates[name]['identified'], name
    assert verdicts_right(result.verdicts, injected), result.verdicts


@pytest.mark.parametrize('noise', [1e-4, 3e-4])
def test_the_sensor_noise_is_estimated_from_the_measured_angle(tmp_path, noise):
    run = truth_run(tmp_path, ['friction_factor=2.0'], duration_s=6.0,
                    noise=[f'sensor_noise_rad={noise}', 'seed=5'])
    assert sensor_noise(run) == pytest.approx(noise, rel=0.05)
    population = Population(run)
    assert population.noise_rad == sensor_noise(run)
    # The loop of every candidate is given a noise of that level in its command.
    assert np.std(run.command - population.command) == pytest.approx(
        population.noise_rad, rel=0.05)


def test_a_run_without_noise_is_fitted_without_it(tmp_path):
    run = truth_run(tmp_path, ['friction_factor=2.0'], duration_s=6.0, noise=[])
    assert sensor_noise(run) < 1e-8  # rounding of the CSV's numbers alone
    assert np.max(np.abs(Population(run).command - run.command)) < 1e-7


def test_three_fits_of_growing_friction_predict_its_time_to_failure(tmp_path):
    # Friction grows linearly, 1.5, 2.0, 2.5 at 0, 10 and 20 h: it reaches its failed
    # threshold (3.0) at 30 h, 10 h after the last run. Each run fitted, the three
    # estimates tracked by ProgPy: the prediction within 10 % of 10 h.
    assert THRESHOLDS['friction_factor'][1] == 3.0
    values, sigmas = [], []
    for friction in (1.5, 2.0, 2.5):
        estimate = identify(truth_run(tmp_path, [f'friction_factor={friction}'])
                            ).estimates['friction_factor']
        values.append(estimate['value'])
        sigmas.append(estimate['uncertainty'])
    tracked = track('friction_factor', [0.0, 10.0, 20.0], values, sigmas, rate_noise=1e-3,
                    horizon=100.0)
    assert tracked['reached'] == 1.0
    assert tracked['time_to_failure'] == pytest.approx(10.0, rel=0.1)


@pytest.mark.parametrize('name, onset_s', [('jam', 8.0), ('spool_stuck', 9.0)])
def test_a_jam_or_a_stuck_spool_is_found_with_its_onset(tmp_path, name, onset_s):
    result = identify(truth_run(tmp_path, [f'{name}=true@{onset_s}']))
    assert result.estimates[name]['value'] is True
    # A stuck spool shows once the loop asks the spool to move: in a steady ramp
    # (the manoeuvre's from 7.5 s) its onset is not seen, so it is found at or before.
    earliest = 7.5 if name == 'spool_stuck' else onset_s - 0.1
    assert earliest <= result.estimates[name]['onset_s'] <= onset_s + 0.1
    assert result.verdicts[name]['verdict'] == 'failed'
    other = 'spool_stuck' if name == 'jam' else 'jam'
    assert result.estimates[other]['value'] is False
    for continuous in HEALTHY:
        assert result.verdicts[continuous]['verdict'] == 'not identified'


def test_a_slow_sine_cannot_separate_leakage_and_says_so(tmp_path):
    # Measuring the angle alone, a slow sine without load shows leakage only through
    # the friction torque's droop, which friction growth gives too: the report must
    # say so and name the manoeuvre that separates them; the manoeuvre does.
    run = truth_run(tmp_path, ['leakage_m3_per_s_pa=6e-14'], command='sine:5deg,0.5',
                    load='const:0', duration_s=4.0)
    run.signals = {'measured_angle': run.signals['measured_angle']}
    result = identify(run, discrete=False)
    assert not result.estimates['leakage_m3_per_s_pa']['identified']
    assert result.verdicts['leakage_m3_per_s_pa']['verdict'] == 'not identified'
    assert 'leakage_m3_per_s_pa' in result.identifiability['unresolved']
    assert 'identification.yaml' in result.identifiability['advice'][0]
    on_manoeuvre = truth_run(tmp_path, ['leakage_m3_per_s_pa=6e-14'])
    on_manoeuvre.signals = {'measured_angle': on_manoeuvre.signals['measured_angle']}
    estimate = identify(on_manoeuvre, discrete=False).estimates['leakage_m3_per_s_pa']
    assert estimate['identified'] and estimate['value'] == pytest.approx(6e-14, rel=0.05)


def test_the_population_is_one_fleet_and_a_member_is_the_scalar_model(tmp_path):
    # Each candidate of a population gives what the model alone gives with its faults,
    # on the population's command (the run's, less the noise its loop is given).
    run = truth_run(tmp_path, [], duration_s=1.0)
    population = Population(run)
    rng = np.random.default_rng(0)
    candidates = rng.uniform(0.0, 1.0, (3, len(SEARCH)))
    predicted = population.simulate([population.faults(u) for u in candidates])
    for u, row in zip(candidates, predicted):
        model = make_model('first_order', run.params, run.dt)
        model.faults = population.faults(u)
        angles = np.array([model.step(c, t).measured_angle
                           for c, t in zip(population.command, run.load)])
        assert np.array_equal(row[:len(population.samples)], angles[population.samples])


def test_the_optimisers_agree_on_a_run(tmp_path):
    run = truth_run(tmp_path, ['friction_factor=2.0'], duration_s=10.0)
    values = [identify(run, optimiser=name, discrete=False).estimates['friction_factor']
              ['value'] for name in ('cma', 'de')]
    assert values == pytest.approx([2.0, 2.0], rel=0.05)


def test_a_run_of_constant_inputs_is_fitted_without_failing():
    # Nothing moves, nothing is measured but zeros: the fit ends with finite numbers.
    steps = 1000
    run = MeasuredRun(dt=1e-3, command=np.zeros(steps), load=np.zeros(steps),
                      samples=np.arange(steps), signals={'measured_angle': np.zeros(steps)},
                      params=make_model('first_order').params, source='constant')
    result = identify(run, discrete=False, maxiter=5)
    assert np.isfinite(result.cost)
    for estimate in result.estimates.values():
        assert np.isfinite(estimate['value']) and np.isfinite(estimate['uncertainty'])
    assert isinstance(Faults(**{k: e['value'] for k, e in result.estimates.items()}), Faults)
