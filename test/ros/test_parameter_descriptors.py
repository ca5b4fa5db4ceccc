"""The descriptor of every physical parameter says what the library's validation enforces.

Built from the library's tables, without a node: probed at and beyond each end of the
descriptor's range, the validation accepts a value only within the range, refuses an end
exactly when the library's interval leaves it open, and refuses with a rule the
descriptor's ``additional_constraints`` state.
"""

import math

from eha_ros import EhaParameters, ParameterError
from eha_ros.model.parameters import PARAMETER_INFO, PARAMETER_ORDER, PARAMETER_RANGES
from eha_ros.ros.parameter_descriptors import physical_descriptor
import pytest
from rcl_interfaces.msg import ParameterType


def refusal(name, value):
    """Return the ``ParameterError`` of ``name`` = ``value``, or None if it is accepted.

    A parameter that must be >= another is probed with that one at its lowest value.
    """
    changes = {name: value}
    for lesser, greater in PARAMETER_ORDER:
        if name == greater:
            changes[lesser] = PARAMETER_RANGES[lesser].low
    try:
        EhaParameters().replace(**changes)
    except ParameterError as error:
        return error
    return None


@pytest.mark.parametrize('name', list(PARAMETER_INFO))
def test_the_descriptor_range_and_constraints_are_what_validation_enforces(name):
    descriptor = physical_descriptor(name, f'left.{name}')
    assert descriptor.name == f'left.{name}'
    assert descriptor.type == ParameterType.PARAMETER_DOUBLE
    (interval,) = descriptor.floating_point_range
    low, high = interval.from_value, interval.to_value
    bounds = PARAMETER_RANGES[name]
    assert (low, high, interval.step) == (bounds.low, bounds.high, 0.0)
    assert refusal(name, getattr(EhaParameters(), name)) is None
    for end, closed, outward, other in ((low, bounds.low_closed, -math.inf, high),
                                        (high, bounds.high_closed, math.inf, low)):
        if math.isinf(end):
            continue
        within = end - math.copysign(1e-3 * min(1.0, abs(other - end)), outward)
        assert refusal(name, within) is None, (name, within)
        at_end = refusal(name, end)
        assert (at_end is None) == closed, (name, end)
        beyond = refusal(name, math.nextafter(end, outward))
        assert beyond is not None, (name, end)
        for error in filter(None, (at_end, beyond)):
            assert error.name == name and error.rule in descriptor.additional_constraints


@pytest.mark.parametrize('lesser, greater', PARAMETER_ORDER)
def test_the_descriptors_state_the_order_rules(lesser, greater):
    error = refusal(lesser, math.nextafter(getattr(EhaParameters(), greater), math.inf))
    assert error.name == lesser
    assert error.rule in physical_descriptor(lesser).additional_constraints
    assert f'>= {lesser}' in physical_descriptor(greater).additional_constraints
