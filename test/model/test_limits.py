"""What a model runs: the step and sub-step limits, check_runnable, refused sets change nothing."""

import math

from eha_ros import EhaParameters, make_model, MODEL_NAMES, ParameterError, SecondOrderModel
from eha_ros.model.fleet import FirstOrderFleet
from eha_ros.model.limits import (MAX_RATE_HZ, MAX_STEP_S, MAX_SUBSTEPS, max_substeps,
                                  MAX_SUBSTEPS_PER_S, MIN_STEP_S)
from eha_ros.model.runnable import check_runnable
import numpy as np
import pytest

CEQ = EhaParameters().equivalent_damping
MAX_FLOAT = 1.7976931348623157e308


def refusal(model_name, params, dt=1e-3, offline_runs=False):
    """Return the ParameterError of check_runnable, checking make_model raises the same.

    ``offline_runs``: the refusal is the real-time bound on the step, which make_model
    (an offline model) does not apply.
    """
    with pytest.raises(ParameterError) as checked:
        check_runnable(model_name, params, dt)
    if offline_runs:
        make_model(model_name, params, dt).step(0.1, 0.0)
    else:
        with pytest.raises(ParameterError) as built:
            make_model(model_name, params, dt)
        assert str(built.value) == str(checked.value)
    return checked.value


def assert_runs(model_name, params, dt=1e-3, steps=100):
    """Check both ways that the set is runnable, and run it with extreme inputs."""
    check_runnable(model_name, params, dt)
    model = make_model(model_name, params, dt)
    for k in range(steps):
        state = model.step((-1.0) ** k * 10.0 ** (k % 9), (-1.0) ** (k // 3) * 10.0 ** (k % 11))
        assert all(math.isfinite(v) for v in state.as_dict().values()
                   if isinstance(v, float)), k


def test_the_limits_are_the_documented_numbers():
    assert MIN_STEP_S == 1e-5 and MAX_RATE_HZ == 1e5 and MAX_STEP_S == 1.0
    assert MAX_SUBSTEPS == 10_000 and MAX_SUBSTEPS_PER_S == 1e7
    assert max_substeps(1e-3) == 10_000 and max_substeps(1e-5) == 100
    assert max_substeps(1.0) == 10_000 and max_substeps(1.0 / 3000.0) == 3333


# The issue's values: each is refused naming the parameter, or runs.
@pytest.mark.parametrize('model_name', MODEL_NAMES)
@pytest.mark.parametrize('name, value', [
    ('spool_rate_gain_per_s', 1.0e308),  # ZeroDivisionError in the spool's constants
    ('spool_rate_gain_per_s', MAX_FLOAT),
    ('spool_rate_gain_per_s', 5e-324),
    ('flapper_stiffness_nm_per_m', 5e-324),
    ('flapper_stiffness_nm_per_m', 1.0e308),
    ('feedback_stiffness_nm_per_m', 1.0e308),  # OverflowError
    ('feedback_stiffness_nm_per_m', MAX_FLOAT),
    ('displacement_m3_per_rad', 1.0e308),
    ('displacement_m3_per_rad', MAX_FLOAT),
    ('flow_gain_m2_per_s', 1.0e-300),
    ('flow_gain_m2_per_s', 5e-324),
])
def test_the_issues_values_are_refused_naming_the_parameter(model_name, name, value):
    params = EhaParameters()
    try:
        params = params.replace(**{name: value})
    except ParameterError as error:  # already a rule of the parameter set
        refused = error
    else:
        refused = refusal(model_name, params)
    assert refused.name == name
    assert str(refused).startswith(f'parameter {name}: must be ')
    assert repr(value) in str(refused)


@pytest.mark.parametrize('value', [5e-324, 1e-300, 1e-9])
def test_a_tiny_inertia_is_refused_by_the_second_order_model_and_runs_in_the_first(value):
    params = EhaParameters().replace(inertia_kg_m2=value)
    refused = refusal('second_order', params)
    assert refused.name == 'inertia_kg_m2'
    assert 'sub-steps' in refused.rule and f'{MAX_SUBSTEPS}' in refused.rule
    assert_runs('first_order', params)  # J is not in the first-order model


def test_an_inertia_asking_27_million_substeps_is_refused_with_the_combination():
    refused = refusal('second_order', EhaParameters().replace(inertia_kg_m2=1.0e-9))
    assert refused.name == 'inertia_kg_m2'
    for part in ('Ceq = 27.7', 'dt = 0.001 s', '27700000 sub-steps', '10000 allowed',
                 '>= about 2.77e-06 kg*m^2'):
        assert part in str(refused), part


@pytest.mark.parametrize('model_name', MODEL_NAMES)
@pytest.mark.parametrize('rate', [1.0e9, 1.0e6, 100_001.0])
def test_a_step_beyond_the_real_time_rate_limit_is_refused_naming_dt(model_name, rate):
    # An offline model may take such steps (a fine reference run); a node may not.
    params = EhaParameters().replace(inertia_kg_m2=1e-2)  # 1 sub-step
    refused = refusal(model_name, params, 1.0 / rate, offline_runs=True)
    assert refused.name == 'dt'
    assert '100000 Hz' in str(refused) and '1e-05' in str(refused)


@pytest.mark.parametrize('model_name', MODEL_NAMES)
@pytest.mark.parametrize('rate', [0.5, math.inf, math.nan, 0.0])
def test_a_step_no_model_can_take_is_refused_naming_dt(model_name, rate):
    refused = refusal(model_name, EhaParameters(), 1.0 / rate if rate else math.inf)
    assert refused.name == 'dt'


@pytest.mark.parametrize('model_name', MODEL_NAMES)
@pytest.mark.parametrize('rate', [MAX_RATE_HZ, 1.0])
def test_the_rate_limits_themselves_are_accepted(model_name, rate):
    params = EhaParameters().replace(inertia_kg_m2=1e-2)  # 28 sub-steps at 1 Hz
    assert_runs(model_name, params, 1.0 / rate, steps=5)


def test_the_fleet_refuses_the_same_step_and_names_the_actuator():
    with pytest.raises(ParameterError, match='dt'):
        FirstOrderFleet(EhaParameters(), n=2, dt=2.0)
    bad = EhaParameters().replace(flapper_stiffness_nm_per_m=1e308)  # tau_sv far too long
    with pytest.raises(ParameterError, match=r'flapper_stiffness_nm_per_m.*\(actuator 1\)'):
        FirstOrderFleet([EhaParameters(), bad], dt=1e-3)


@pytest.mark.parametrize('dt', [1e-3, 1e-5, 1.0])
def test_the_substep_limit_is_inclusive_and_refusal_names_the_inertia(dt):
    allowed = max_substeps(dt)
    at_limit = EhaParameters().replace(inertia_kg_m2=CEQ * dt / allowed)
    model = make_model('second_order', at_limit, dt)
    assert model.substeps == allowed
    beyond = at_limit.replace(inertia_kg_m2=at_limit.inertia_kg_m2 * 0.999)
    refused = refusal('second_order', beyond, dt)
    assert refused.name == 'inertia_kg_m2'
    assert f'more than the {allowed} allowed' in refused.rule


def test_a_combination_names_the_term_farthest_from_its_default():
    # Ceq 1e308: the damping, not the default J, makes the sub-step vanish.
    refused = refusal('second_order', EhaParameters().replace(motor_damping_nm_s_per_rad=1e308))
    assert refused.name == 'motor_damping_nm_s_per_rad'
    assert 'J/Ceq' in refused.rule and 'sub-steps' in refused.rule


def test_an_explicit_max_substep_is_checked_against_the_same_limit():
    with pytest.raises(ParameterError, match='max_substep_s') as refused:
        SecondOrderModel(EhaParameters(), 1e-3, max_substep_s=1e-8)
    assert '100000 sub-steps' in str(refused.value)
    with pytest.raises(ParameterError, match='max_substep_s'):
        check_runnable('second_order', EhaParameters(), 1e-3, max_substep_s=1e-8)
    assert SecondOrderModel(EhaParameters(), 1e-3, max_substep_s=1e-7).substeps == 10_000
    with pytest.raises(ParameterError, match='max_substep_s'):
        SecondOrderModel(max_substep_s=math.nan)


def test_a_spool_too_slow_for_the_step_is_refused():
    # tau_sv = 4e302 s: exp(-dt/tau_sv) is 1 and the mean-decay factor would be 0.
    refused = refusal('first_order', EhaParameters().replace(flapper_stiffness_nm_per_m=1e308))
    assert refused.name == 'flapper_stiffness_nm_per_m' and 'tau_sv' in refused.rule
    # 1e4 s is 1e7 steps of 1 ms: accepted.
    assert_runs('first_order', EhaParameters().replace(spool_rate_gain_per_s=4e-4), steps=5)


def test_check_runnable_refuses_an_unknown_model_and_a_wrong_type():
    with pytest.raises(ParameterError) as refused:
        check_runnable('third_order', EhaParameters(), 1e-3)
    assert refused.value.name == 'model'
    with pytest.raises(TypeError, match='params'):
        check_runnable('first_order', {'kp_a_per_rad': 1.0}, 1e-3)
    for model_name in MODEL_NAMES:
        assert check_runnable(model_name, EhaParameters(), 1e-3) is None


def snapshot(model):
    """Return everything a refused assignment must leave as it was."""
    return (model.state.as_dict(), model.params, model.steps, model._row.copy(),
            model._floats.copy(), model._flags.copy(), getattr(model, 'substeps', None),
            getattr(model, 'substep_s', None))


def assert_same(before, after):
    for a, b in zip(before, after):
        if isinstance(a, np.ndarray):
            assert a.tobytes() == b.tobytes()
        else:
            assert a == b


@pytest.mark.parametrize('model_name, changes', [
    ('second_order', {'inertia_kg_m2': 1e-9}),
    ('second_order', {'inertia_kg_m2': 5e-324}),
    ('second_order', {'motor_damping_nm_s_per_rad': 1e308}),
    ('first_order', {'flapper_stiffness_nm_per_m': 1e308}),
    ('second_order', {'flapper_stiffness_nm_per_m': 1e308}),
])
def test_a_refused_assignment_leaves_the_model_in_use_untouched(model_name, changes):
    model, twin = make_model(model_name), make_model(model_name)
    for k in range(50):
        model.step(0.2, 5.0)
        twin.step(0.2, 5.0)
    before = snapshot(model)
    with pytest.raises(ParameterError) as refused:
        model.params = model.params.replace(**changes)
    assert refused.value.name in changes
    with pytest.raises(TypeError):
        model.params = changes
    assert_same(before, snapshot(model))
    for k in range(20):  # and it carries on exactly as a model never refused anything
        assert model.step(0.1, -3.0).as_dict() == twin.step(0.1, -3.0).as_dict()


def test_an_accepted_assignment_updates_the_substeps():
    model = make_model('second_order')
    assert model.substeps == 28
    model.params = model.params.replace(inertia_kg_m2=1e-5)
    assert model.substeps == math.ceil(1e-3 / (1e-5 / CEQ) * (1 - 1e-12))
    assert model.substep_s == model.dt / model.substeps
