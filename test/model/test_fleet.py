"""The fleet gives bit-identically the scalar model's numbers, and its run() its step()'s."""

import bit_reference
from eha_ros import EhaParameters, FirstOrderModel, InputError, preset
from eha_ros.model.faults import Faults
from eha_ros.model.fleet import ActuatorFleet, FirstOrderFleet
import numpy as np
import pytest

FIELDS = ('angle', 'velocity', 'spool_position', 'integral', 'current', 'pressure',
          'motor_torque', 'friction_torque', 'stuck', 'aiding', 'current_saturated',
          'spool_on_stop', 'pressure_saturated', 'end_stop')


def assert_fleet_equals_models(fleet, models, step):
    for name in FIELDS:
        expected = np.array([getattr(m.state, name) for m in models])
        actual = getattr(fleet, name)
        assert np.array_equal(actual, expected.astype(actual.dtype)), (step, name)


def test_fleet_with_per_actuator_parameters_equals_scalar_models():
    rng = np.random.default_rng(2026)
    sets = bit_reference.random_parameter_sets(rng, 24)
    fleet = FirstOrderFleet(sets, dt=1e-3)
    models = [FirstOrderModel(p, 1e-3) for p in sets]
    # Commands held for 150 steps (steps, reversals, end stops), loads varying every step.
    commands = np.repeat(rng.uniform(-0.8, 0.8, (8, len(sets))), 150, axis=0)
    loads = rng.uniform(-45.0, 45.0, commands.shape)
    seen_stuck = seen_moving = False
    for k in range(len(commands)):
        fleet.step(commands[k], loads[k])
        for i, model in enumerate(models):
            model.step(float(commands[k, i]), float(loads[k, i]))
        assert_fleet_equals_models(fleet, models, k)
        seen_stuck |= bool(fleet.stuck.any())
        seen_moving |= bool((~fleet.stuck).any())
    assert seen_stuck and seen_moving
    assert set(np.unique(fleet.end_stop)) <= {-1, 0, 1}


def test_fleet_with_shared_parameters_equals_scalar_models():
    fleet = FirstOrderFleet(EhaParameters(), n=5, dt=2e-3)
    models = [FirstOrderModel(EhaParameters(), 2e-3) for _ in range(5)]
    commands = np.array([0.0, 0.1, -0.3, 0.6, -0.6])
    for k in range(400):
        loads = 10.0 * np.sin(k / 20.0 + np.arange(5))
        fleet.step(commands, loads)
        for i, model in enumerate(models):
            model.step(float(commands[i]), float(loads[i]))
    assert_fleet_equals_models(fleet, models, 400)


def test_fleet_rejects_non_finite_inputs_and_bad_sizes():
    fleet = FirstOrderFleet(EhaParameters(), n=3)
    fleet.step(0.1, 0.0)
    before = fleet.angle.copy()
    with pytest.raises(InputError):
        fleet.step([0.1, np.nan, 0.1], 0.0)
    assert np.array_equal(fleet.angle, before)
    with pytest.raises(ValueError):
        fleet.step([0.1, 0.2], 0.0)
    with pytest.raises(ValueError, match='n'):
        FirstOrderFleet(EhaParameters(), n=0)


def test_fleet_actuators_whose_step_is_not_finite_keep_their_state_and_the_step_counts():
    huge = preset('reversible', spool_max_m=1.5e308, current_max_a=1e308)
    fleet = FirstOrderFleet([EhaParameters(), huge, EhaParameters()], dt=1e-3)
    fleet.spool_position[1] = 1e308  # XS + I overflows at the first step of actuator 1
    fleet.integral[1] = 1e308
    with pytest.raises(FloatingPointError, match='1 of 3'):
        fleet.step(0.2, 0.0)
    assert fleet.steps == 1
    assert fleet.spool_position[1] == 1e308 and fleet.angle[1] == 0.0
    model = FirstOrderModel(EhaParameters(), 1e-3)
    model.step(0.2, 0.0)
    assert fleet.angle[0] == fleet.angle[2] == model.state.angle != 0.0


def test_scalar_models_take_int_and_numpy_inputs():
    model = FirstOrderModel(EhaParameters(), 1e-3)
    reference = FirstOrderModel(EhaParameters(), 1e-3)
    for command, load in ((1, 0), (np.float32(0.5), np.int64(2)), (np.float64(-0.25), 3)):
        state = model.step(command, load)
        assert state.as_dict() == reference.step(float(command), float(load)).as_dict()
        assert type(state.angle) is float and type(state.stuck) is bool


@pytest.mark.parametrize('model_name', ['first_order', 'second_order'])
def test_run_gives_what_step_gives_row_by_row_bit_for_bit(model_name):
    """ActuatorFleet.run (one compiled call for K steps) against step() called K times."""
    rng = np.random.default_rng(11)
    sets = bit_reference.random_parameter_sets(rng, 4)
    stepped, ran = (ActuatorFleet(model_name, sets, dt=1e-3) for _ in range(2))
    for fleet in (stepped, ran):  # a ramped friction fault and seeded sensor noise
        fleet.set_faults(1, Faults(friction_factor=4.0, ramp_s=0.1))
        fleet.set_faults(3, Faults(sensor_noise_rad=1e-3, seed=5))
    commands = np.repeat(rng.uniform(-0.6, 0.6, (6, 4)), 100, axis=0)
    loads = rng.uniform(-30.0, 30.0, commands.shape)
    after = ran.run(commands, loads)
    assert len(after) == len(commands) and not after.failed_count.any()
    for k in range(len(commands)):
        stepped.step(commands[k], loads[k])
        for name in FIELDS + ('measured_angle', 'flapper_position'):
            assert np.array_equal(getattr(after, name)[k], getattr(stepped, name)), (k, name)
    assert np.array_equal(ran._floats, stepped._floats, equal_nan=True)
    assert np.array_equal(ran._flags, stepped._flags) and ran.steps == stepped.steps == 600


def test_run_keeps_the_state_of_failing_actuators_and_counts_them_per_step():
    huge = preset('reversible', spool_max_m=1.5e308, current_max_a=1e308)
    stepped, ran = (FirstOrderFleet([EhaParameters(), huge, EhaParameters()], dt=1e-3)
                    for _ in range(2))
    for fleet in (stepped, ran):
        fleet.spool_position[1] = 1e308  # actuator 1 overflows at every step
        fleet.integral[1] = 1e308
    commands, loads = np.full((5, 3), 0.2), np.zeros((5, 3))
    after = ran.run(commands, loads)
    assert after.failed_count.tolist() == [1] * 5
    for k in range(5):
        with pytest.raises(FloatingPointError):
            stepped.step(commands[k], loads[k])
        assert np.array_equal(after.angle[k], stepped.angle)
    assert after.spool_position[:, 1].tolist() == [1e308] * 5
    assert ran.failed.tolist() == stepped.failed.tolist() == [False, True, False]


def test_run_refuses_non_finite_inputs_and_wrong_shapes_and_steps_nothing():
    fleet = FirstOrderFleet(EhaParameters(), n=2)
    commands = np.full((4, 2), 0.1)
    commands[3, 1] = np.inf
    with pytest.raises(InputError):
        fleet.run(commands, np.zeros((4, 2)))
    assert fleet.steps == 0 and not fleet.angle.any()
    with pytest.raises(ValueError, match='shape'):
        fleet.run(np.zeros((4, 3)), np.zeros((4, 3)))
    assert len(fleet.run(np.zeros((0, 2)), np.zeros((0, 2)))) == 0 and fleet.steps == 0
