"""The parameter table: validation enforces each range and order rule, at and beyond its ends."""

import math

from eha_ros import EhaParameters, ParameterError
from eha_ros.model.parameters import (
    order_rule, PARAMETER_INFO, PARAMETER_ORDER, PARAMETER_RANGES, parameter_rule)
import pytest


def changes_for(name, value):
    """Return the changes that set ``name`` to ``value``, its order partners out of the way.

    A parameter that must be >= another is probed with that one at its lowest value.
    """
    changes = {name: value}
    for lesser, greater in PARAMETER_ORDER:
        if name == greater:
            changes[lesser] = PARAMETER_RANGES[lesser].low
    return changes


def probes(name):
    """Return ``[(value, accepted)]``: each finite end of ``name``'s range, at and beyond it.

    At the end, the value is accepted when the end is closed; the nearest double beyond it
    is refused, and one a little within it is accepted.
    """
    bounds = PARAMETER_RANGES[name]
    found = []
    for end, closed, outward, other in (
            (bounds.low, bounds.low_closed, -math.inf, bounds.high),
            (bounds.high, bounds.high_closed, math.inf, bounds.low)):
        if math.isinf(end):
            continue
        inward = end - math.copysign(1e-3 * min(1.0, abs(other - end)), outward)
        found += [(end, closed), (math.nextafter(end, outward), False), (inward, True)]
    return found


def refusal(changes):
    try:
        EhaParameters().replace(**changes)
    except ParameterError as error:
        return error
    return None


def test_the_table_covers_every_parameter_with_a_nonempty_range():
    assert list(PARAMETER_RANGES) == list(PARAMETER_INFO) == list(EhaParameters().as_dict())
    for name, bounds in PARAMETER_RANGES.items():
        assert bounds.low < bounds.high and bounds.rule, name
        assert getattr(EhaParameters(), name) in bounds, name
    for lesser, greater in PARAMETER_ORDER:
        assert lesser in PARAMETER_INFO and greater in PARAMETER_INFO


@pytest.mark.parametrize('name', list(PARAMETER_RANGES))
def test_validation_enforces_each_range_at_and_beyond_its_ends(name):
    bounds = PARAMETER_RANGES[name]
    for value, accepted in probes(name):
        assert (value in bounds) == accepted, (name, value)
        error = refusal(changes_for(name, value))
        if accepted:
            assert error is None, (name, value, error)
        else:
            assert error is not None, (name, value)
            assert (error.name, error.rule) == (name, bounds.rule)
            assert str(error).startswith(f'parameter {name}: must be {bounds.rule}')
    for value, rule in ((math.inf, 'finite'), (-math.inf, 'finite'), (math.nan, 'finite'),
                        ('1', 'a real number'), (True, 'a real number')):
        error = refusal({name: value})
        assert (error.name, error.rule) == (name, rule)


@pytest.mark.parametrize('lesser, greater', PARAMETER_ORDER)
def test_validation_enforces_each_order_rule(lesser, greater):
    greater_value = getattr(EhaParameters(), greater)
    assert refusal({lesser: greater_value}) is None
    error = refusal({lesser: math.nextafter(greater_value, math.inf)})
    assert (error.name, error.rule) == (lesser, order_rule(lesser, greater))
    assert order_rule(lesser, greater) in parameter_rule(lesser)
    assert lesser in parameter_rule(greater)


def test_the_rule_texts_say_the_ends():
    assert parameter_rule('kp_a_per_rad') == '>= 0'
    assert parameter_rule('current_max_a') == '> 0'
    assert parameter_rule('dynamic_friction_nm') == '>= 0, <= static_friction_nm (TFRd0 <= TFRs0)'
    assert parameter_rule('static_friction_nm') == '>= 0, >= dynamic_friction_nm'
    assert '(0, 1]' in parameter_rule('opposing_efficiency')
    assert '<= 1' in parameter_rule('aiding_efficiency')
    assert '> 0' in parameter_rule('travel_limit_rad')
    assert '< pi' in parameter_rule('travel_limit_rad')
