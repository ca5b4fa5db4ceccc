"""Bad and extreme inputs: clear errors, state kept, never a non-finite state."""

import math
import random

from eha_ros import InputError, make_model, MODEL_NAMES, SecondOrderModel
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
