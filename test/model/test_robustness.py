"""Bad and extreme inputs: clear errors, state kept, never a non-finite state."""

import math
import random

from eha_ros import (EhaParameters, InputError, make_model, MODEL_NAMES, ParameterError,
                     SecondOrderModel)
from eha_ros.model.parameters import PARAMETER_INFO
from eha_ros.model.runnable import check_runnable
import pytest

FINITE_EXTREMES = (0.0, -0.0, 5e-324, -5e-324, 1e-300, 1.0, -1.0, 1e3, -1e3, 1e12, -1e12,
                   1e300, -1e300, 1.7976931348623157e308, -1.7976931348623157e308)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_random_finite_inputs_never_give_a_non_finite_state(name):
    rng = random.Random(7)
    model = make_model(name, dt=1e-3)
    limit = model.params.travel_limit_rad
    for _ in range(3000):
        if rng.random() < 0.3:
            command, load = rng.choice(FINITE_EXTREMES), rng.choice(FINITE_EXTREMES)
        else:
            command = rng.uniform(-10.0, 10.0) * 10.0 ** rng.randint(-3, 8)
            load = rng.uniform(-100.0, 100.0) * 10.0 ** rng.randint(-3, 10)
        state = model.step(command, load)
        for field, value in state.as_dict().items():
            if isinstance(value, float):
                assert math.isfinite(value), (field, command, load)
        assert -limit <= state.angle <= limit


@pytest.mark.parametrize('name', MODEL_NAMES)
@pytest.mark.parametrize('bad', (math.nan, math.inf, -math.inf))
def test_non_finite_inputs_are_rejected_and_the_state_is_kept(name, bad):
    model = make_model(name, dt=1e-3)
    for _ in range(50):
        model.step(0.2, 5.0)
    before, steps = model.state.as_dict(), model.steps
    with pytest.raises(InputError, match='finite'):
        model.step(bad, 0.0)
    with pytest.raises(InputError, match='finite'):
        model.step(0.2, bad)
    assert model.state.as_dict() == before
    assert model.steps == steps
    model.step(0.2, 5.0)  # and it carries on
    assert model.steps == steps + 1


def test_invalid_model_construction_is_rejected():
    with pytest.raises(ValueError, match='dt'):
        make_model('first_order', dt=0.0)
    with pytest.raises(ValueError, match='dt'):
        make_model('first_order', dt=math.nan)
    with pytest.raises(ParameterError, match='dt'):
        make_model('second_order', dt=2.0)  # beyond the 1 s step
    with pytest.raises(ValueError, match='model'):
        make_model('third_order')
    with pytest.raises(TypeError, match='params'):
        make_model('first_order', params={'kp_a_per_rad': 1.0})
    with pytest.raises(ValueError, match='max_substep_s'):
        SecondOrderModel(max_substep_s=0.0)
    with pytest.raises(InputError, match='angle'):
        make_model('first_order').reset(angle=math.nan)


def test_parameters_replaced_between_steps_take_effect_at_the_next_step():
    model = make_model('first_order', dt=1e-3)
    model.params = model.params.replace(kp_a_per_rad=0.0, ki_a_per_rad_s=0.0)
    assert model.step(0.3, 0.0).current == 0.0
    model.params = model.params.replace(kp_a_per_rad=0.01)
    assert model.step(0.3, 0.0).current == pytest.approx(0.003)


# Values at the edges of the float range, each accepted by the rules of its parameter.
MAGNITUDES = (5e-324, 1e-320, 1e-300, 1e-200, 1e-100, 1e-30, 1e100, 1e200, 1e300, 1e308,
              1.7976931348623157e308)
ADVERSARIAL = [(name, value) for name in (
    'spool_rate_gain_per_s', 'flapper_stiffness_nm_per_m', 'feedback_stiffness_nm_per_m',
    'displacement_m3_per_rad', 'flow_gain_m2_per_s', 'inertia_kg_m2', 'pressure_gain_pa_per_m',
    'motor_damping_nm_s_per_rad', 'torque_motor_gain_nm_per_a', 'flapper_max_m',
    'current_max_a', 'supply_pressure_pa', 'spool_max_m', 'kp_a_per_rad', 'kd_a_s_per_rad',
    'travel_limit_rad') for value in (5e-324, 1e-300, 1e300, 1e308)
    if not (name == 'travel_limit_rad' and value > 1.0)] + [
    ('opposing_efficiency', 5e-324), ('opposing_efficiency', 1e-300),
    ('aiding_efficiency', -1e308), ('aiding_efficiency', -1.7976931348623157e308),
    ('static_friction_nm', 1e308), ('ki_a_per_rad_s', 1e308)]


def random_extreme_parameters(rng):
    """Return a dict of parameter values, a few at extreme magnitudes, each within its rule."""
    values = EhaParameters().as_dict()
    for name in rng.sample(list(PARAMETER_INFO), rng.randint(1, 4)):
        default = values[name]
        if name == 'opposing_efficiency':
            value = rng.choice((5e-324, 1e-300, 1e-30, 1e-3, 1.0))
        elif name == 'aiding_efficiency':
            value = rng.choice((-1.7976931348623157e308, -1e300, -1e30, -1.0, 0.0, 1.0))
        elif name == 'travel_limit_rad':
            value = rng.choice((5e-324, 1e-300, 1e-30, 3.14))
        elif rng.random() < 0.7:
            value = rng.choice(MAGNITUDES)
        else:
            value = abs(default or 1.0) * 10.0 ** rng.uniform(-12.0, 12.0)
        values[name] = value
    if values['dynamic_friction_nm'] > values['static_friction_nm']:
        values['dynamic_friction_nm'] = values['static_friction_nm']
    return values


def assert_runs_or_fails_cleanly(model, rng, steps=100):
    """Step ``model``: FloatingPointError (state kept) is the only error, states stay finite."""
    for _ in range(steps):
        if rng.random() < 0.3:
            command, load = rng.choice(FINITE_EXTREMES), rng.choice(FINITE_EXTREMES)
        else:
            command = rng.uniform(-10.0, 10.0) * 10.0 ** rng.randint(-3, 8)
            load = rng.uniform(-100.0, 100.0) * 10.0 ** rng.randint(-3, 10)
        try:
            state = model.step(command, load)
        except FloatingPointError:
            state = model.state
        for field, value in state.as_dict().items():
            if isinstance(value, float):
                assert math.isfinite(value), (field, command, load, model.params)


@pytest.mark.parametrize('name', MODEL_NAMES)
@pytest.mark.parametrize('parameter, value', ADVERSARIAL)
def test_adversarial_parameter_values_are_refused_naming_one_or_run(name, parameter, value):
    rng = random.Random(hash((name, parameter, value)) & 0xffff)
    try:
        params = EhaParameters().replace(**{parameter: value})
        model = make_model(name, params, 1e-3)
    except ParameterError as error:
        assert error.name in PARAMETER_INFO, error
        assert str(error).startswith(f'parameter {error.name}: must be '), error
        if name == 'first_order' or parameter != 'inertia_kg_m2':
            assert error.name == parameter, error
        return
    assert_runs_or_fails_cleanly(model, rng)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_random_extreme_parameter_sets_are_refused_or_run_cleanly(name):
    rng = random.Random(2026 if name == 'first_order' else 1926)
    refused = ran = 0
    for _ in range(250):
        values = random_extreme_parameters(rng)
        dt = rng.choice((1e-5, 1e-3, 1e-3, 0.02, 1.0))
        try:
            params = EhaParameters(**values)
            check_runnable(name, params, dt)
        except ParameterError as error:
            assert error.name in PARAMETER_INFO or error.name == 'dt', error
            with pytest.raises(ParameterError):  # make_model refuses it too
                make_model(name, EhaParameters(**values), dt)
            refused += 1
            continue
        assert_runs_or_fails_cleanly(make_model(name, params, dt), rng)
        ran += 1
    assert refused > 20 and ran > 20, (refused, ran)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_random_extreme_sets_assigned_at_runtime_are_refused_untouched_or_run(name):
    rng = random.Random(7 if name == 'first_order' else 8)
    model = make_model(name, dt=1e-3)
    for _ in range(100):
        try:
            params = EhaParameters(**random_extreme_parameters(rng))
        except ParameterError:
            continue
        before, in_use, steps = model.state.as_dict(), model.params, model.steps
        try:
            model.params = params
        except ParameterError:
            assert (model.state.as_dict(), model.params, model.steps) == (before, in_use, steps)
            model.step(0.1, 1.0)
            continue
        assert_runs_or_fails_cleanly(model, rng, steps=20)
        model.params = EhaParameters()
