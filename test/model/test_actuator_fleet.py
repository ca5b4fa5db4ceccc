"""``ActuatorFleet`` runs either model's kernel over N actuators, bit for bit the scalar one."""

from eha_ros import EhaParameters, make_model, ParameterError, preset
from eha_ros.model.faults import Faults
from eha_ros.model.fleet import ActuatorFleet, FirstOrderFleet
from eha_ros.model.second_order import SecondOrderModel
import numpy as np
import pytest

MODELS = ('first_order', 'second_order')
SETS = (EhaParameters(), preset('irreversible'),
        EhaParameters(kp_a_per_rad=0.08, static_friction_nm=3.0, dynamic_friction_nm=2.0),
        preset('reversible', inertia_kg_m2=3e-3, ki_a_per_rad_s=0.0))


def assert_same(fleet, models, k):
    for i, model in enumerate(models):
        expected, actual = model.state.as_dict(), fleet.state(i).as_dict()
        for name, value in expected.items():
            got = actual[name]
            assert type(got) is type(value), (k, i, name)
            assert got == value or (got != got and value != value), (k, i, name, got, value)


def inputs(k):
    commands = np.array([0.2, -0.3, 0.45, -0.05]) * (1 if (k // 300) % 2 == 0 else -1)
    loads = np.array([10.0, -25.0, 5.0 * np.sin(k / 40.0), 30.0])
    return commands, loads


@pytest.mark.parametrize('model_name', MODELS)
def test_a_fleet_of_four_equals_four_scalar_models_with_params_and_faults_replaced(model_name):
    fleet = ActuatorFleet(model_name, list(SETS), dt=1e-3)
    models = [make_model(model_name, p, 1e-3) for p in SETS]
    replaced = EhaParameters(kp_a_per_rad=0.03, supply_pressure_pa=15e6)
    faults = Faults(friction_factor=2.0, sensor_bias_rad=0.01, ramp_s=0.1)
    for k in range(900):
        if k == 250:
            fleet.set_params(1, replaced)
            models[1].params = replaced
        if k == 400:
            fleet.set_faults(2, faults)
            models[2].faults = faults
        commands, loads = inputs(k)
        fleet.step(commands, loads)
        for i, model in enumerate(models):
            model.step(float(commands[i]), float(loads[i]))
        if k % 50 == 0 or k in (250, 251, 400, 401):
            assert_same(fleet, models, k)
    assert_same(fleet, models, 900)
    assert fleet.params == (SETS[0], replaced, SETS[2], SETS[3])
    assert fleet.faults[2] == faults and fleet.faults[0] == Faults()
    assert not fleet.failed.any()
    assert fleet.measured_angle[2] != fleet.angle[2]  # the sensor bias is there


def test_the_fleet_holds_one_parameter_row_per_actuator_even_when_shared():
    fleet = ActuatorFleet(SecondOrderModel, EhaParameters(), n=3)
    assert fleet._params.shape[0] == 3
    fleet.set_params(0, preset('irreversible'))
    assert fleet.params[1] == fleet.params[2] == EhaParameters()
    assert fleet.params[0] == preset('irreversible')
    assert fleet.name == 'second_order'


def test_a_refused_set_changes_nothing():
    fleet = ActuatorFleet('second_order', EhaParameters(), n=2, dt=1e-3)
    before = fleet._params.copy()
    with pytest.raises(ParameterError) as refused:
        fleet.set_params(1, EhaParameters(inertia_kg_m2=1e-7))
    assert refused.value.name == 'inertia_kg_m2'
    with pytest.raises(ParameterError, match='fault.oscillation_hz'):
        fleet.set_faults(0, Faults(oscillation_amplitude=0.001, oscillation_hz=600.0))
    with pytest.raises(ParameterError, match='fault.bypass_damping'):
        fleet.set_faults(0, Faults(bypass=True, bypass_damping_nm_s_per_rad=1e3))
    assert np.array_equal(fleet._params, before)
    assert fleet.faults == (Faults(), Faults())
    with pytest.raises(ParameterError, match='model'):
        ActuatorFleet('third_order', EhaParameters(), n=1)
    with pytest.raises(IndexError):
        fleet.set_faults(2, Faults())


def test_failed_marks_the_actuators_whose_step_was_refused():
    huge = preset('reversible', spool_max_m=1.5e308, current_max_a=1e308)
    fleet = FirstOrderFleet([EhaParameters(), huge, EhaParameters()], dt=1e-3)
    fleet.spool_position[1] = 1e308
    fleet.integral[1] = 1e308
    with pytest.raises(FloatingPointError):
        fleet.step(0.2, 0.0)
    assert fleet.failed.tolist() == [False, True, False]
    fleet.spool_position[1] = fleet.integral[1] = 0.0
    fleet.step(0.2, 0.0)
    assert not fleet.failed.any()
