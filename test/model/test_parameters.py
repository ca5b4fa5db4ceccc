"""Parameter sets: defaults, presets, derived quantities and validation."""

import math

from eha_ros import EhaParameters, ParameterError, preset
from eha_ros.model.parameters import PARAMETER_INFO
import pytest


def test_every_parameter_documents_symbol_unit_and_meaning():
    assert list(PARAMETER_INFO) == list(EhaParameters().as_dict())
    for name, (symbol, unit, description) in PARAMETER_INFO.items():
        assert symbol and unit and description, name


def test_derived_quantities_follow_their_equations():
    p = EhaParameters()
    ceq = p.motor_damping_nm_s_per_rad + (
        p.pressure_gain_pa_per_m / p.flow_gain_m2_per_s * p.displacement_m3_per_rad ** 2)
    assert p.equivalent_damping == pytest.approx(ceq)
    assert p.equivalent_damping == pytest.approx(27.7)  # Ceq of the defaults, docs/parameters.md
    assert p.stall_torque == pytest.approx(41.4)
    assert p.second_order_dt_limit == pytest.approx(2e-3 / 27.7)
    assert p.servo_time_constant == pytest.approx(4e-3, rel=1e-3)


def test_presets_differ_only_in_the_efficiencies():
    reversible, irreversible = preset('reversible'), preset('irreversible')
    changed = {n for n in PARAMETER_INFO
               if getattr(reversible, n) != getattr(irreversible, n)}
    assert changed == {'opposing_efficiency', 'aiding_efficiency'}
    assert irreversible.aiding_efficiency <= 0.0 < reversible.aiding_efficiency
    assert preset('reversible') == EhaParameters()


@pytest.mark.parametrize('name, value, rule', [
    ('pressure_gain_pa_per_m', 0.0, '> 0'),
    ('flow_gain_m2_per_s', -0.02, '> 0'),
    ('torque_motor_gain_nm_per_a', -3.0, '> 0'),
    ('spool_max_m', 0.0, '> 0'),
    ('inertia_kg_m2', 0.0, '> 0'),
    ('motor_damping_nm_s_per_rad', -0.1, '> 0'),
    ('kp_a_per_rad', -0.05, '>= 0'),
    ('static_friction_nm', -1.0, '>= 0'),
    ('dynamic_friction_nm', 2.0, 'static_friction_nm'),
    ('opposing_efficiency', 0.0, '(0, 1]'),
    ('opposing_efficiency', 1.2, '(0, 1]'),
    ('aiding_efficiency', 1.01, '<= 1'),
    ('travel_limit_rad', 4.0, '< pi'),
    ('supply_pressure_pa', math.nan, 'finite'),
    ('spool_max_m', math.inf, 'finite'),
    ('current_max_a', 'x', 'real number'),
    ('current_max_a', True, 'real number'),
])
def test_impossible_values_are_rejected_naming_parameter_and_rule(name, value, rule):
    with pytest.raises(ParameterError) as raised:
        EhaParameters().replace(**{name: value})
    assert raised.value.name == name
    assert rule in raised.value.rule
    assert name in str(raised.value)


def test_unknown_parameter_and_preset_are_rejected():
    with pytest.raises(ParameterError, match='no_such_gain'):
        EhaParameters().replace(no_such_gain=1.0)
    with pytest.raises(ParameterError, match='preset'):
        preset('sticky')


def test_boundary_values_are_accepted():
    p = EhaParameters().replace(opposing_efficiency=1.0, aiding_efficiency=1.0,
                                static_friction_nm=0.0, dynamic_friction_nm=0.0,
                                kp_a_per_rad=0.0, ki_a_per_rad_s=0.0)
    assert p.opposing_efficiency == 1.0
    assert preset('irreversible', aiding_efficiency=-5.0).aiding_efficiency == -5.0
