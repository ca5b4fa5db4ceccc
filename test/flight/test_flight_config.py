"""Flight params files and scenarios: what they hold and how a bad one is refused."""

from eha_ros.flight.config import AngleSource, FlightConfigError, HingeModel, load_flight_config
from eha_ros.flight.scenario import flight_scenario_names, load_flight_scenario
from eha_ros.sim.scenario import load_scenario
from flight_configs import scenario_file, variant
import pytest


def test_the_actuators_are_the_node_s_from_its_params_file():
    config = load_flight_config()
    # The same parameter sets the node computes from config/aircraft.yaml (the aircraft
    # manoeuvre scenario reads that file through the same rules).
    node = load_scenario('aircraft_manoeuvre')
    assert config.actuator_names == node.names()
    assert config.actuator_params == node.parameter_sets()
    assert config.law_divider() == 10


def test_hinge_model_sign_and_magnitude_at_a_known_point():
    # H = qbar*S*c*(Ch0 + Cha*alpha + Chd*delta), delta = ratio*theta; TLD = -ratio*H.
    h = HingeModel(ratio=2.0, area_m2=0.1, chord_m=0.2, ch0=0.01, ch_alpha_per_rad=-0.3,
                   ch_delta_per_rad=-0.5, incidence=AngleSource('aero/alpha-rad'))
    qbar, alpha, theta = 10000.0, 0.05, 0.1
    expected_h = 10000.0 * 0.1 * 0.2 * (0.01 - 0.3 * 0.05 - 0.5 * 0.2)
    assert h.hinge_moment(qbar, alpha, 0.2) == pytest.approx(expected_h, rel=1e-15)
    assert h.load_torque(qbar, alpha, theta) == pytest.approx(-2.0 * expected_h, rel=1e-15)
    assert h.load_torque(qbar, alpha, theta) > 0.0  # resists the positive deflection
    assert h.load_torque(qbar, 0.0, -0.5) < 0.0     # and a negative one the other way


def test_angle_sources_read_a_sign():
    assert AngleSource.parse('-aero/beta-rad') == AngleSource('aero/beta-rad', -1.0)
    assert AngleSource.parse('aero/alpha-rad') == AngleSource('aero/alpha-rad', 1.0)


@pytest.mark.parametrize('change, message', [
    (lambda d: d['surfaces']['fcs/rudder-pos-rad'].update(tail_wheel=1.0),
     "'tail_wheel' is not an actuator of the actuators file"),
    (lambda d: d['hinge'].update(nose_gear=d['hinge']['rudder']),
     "'nose_gear' is not an actuator"),
    (lambda d: d['hinge'].pop('rudder'), "no model for actuator 'rudder'"),
    (lambda d: d['hinge']['rudder'].update(area_m2=-1.0), 'area_m2: must be a number > 0'),
    (lambda d: d.update(colour='red'), "unknown key 'colour'"),
    (lambda d: d.update(rate=500.0), "differs from the actuators file's rate"),
    (lambda d: d['law'].update(roll_axis='fcs/flap-pos-norm'), 'is not one of the surfaces'),
    (lambda d: d.update(actuators_file='no_such_params.yaml'), 'no such file'),
])
def test_bad_flight_params_files_are_refused(tmp_path, change, message):
    with pytest.raises(FlightConfigError, match=message):
        load_flight_config(variant(tmp_path, change))


def test_every_shipped_scenario_loads():
    names = flight_scenario_names()
    assert {'bank_doublet', 'pitch_steps', 'coordinated_turn', 'jammed_aileron',
            'elevator_pressure_loss', 'rudder_oscillation'} <= set(names)
    for name in names:
        scenario = load_flight_scenario(name)
        assert scenario.steps() == round(scenario.duration_s * 1000)


@pytest.mark.parametrize('change, message', [
    (lambda d: d.update(faults={'nose_gear': ['jam=true@1']}), "'nose_gear' is not an actuator"),
    (lambda d: d.update(faults={'rudder': ['wobble=3@1']}), "unknown fault 'wobble'"),
    (lambda d: d.update(faults={'rudder': 'jam=true@1'}), 'must be a list'),
    (lambda d: d.update(bank='step:20deg@-1'), 'start time must be >= 0'),
    (lambda d: d.update(duration_s=0), 'duration_s: must be in'),
])
def test_bad_flight_scenarios_are_refused(tmp_path, change, message):
    with pytest.raises(FlightConfigError, match=message):
        load_flight_scenario(scenario_file(tmp_path, 'jammed_aileron', change))
