"""The JSBSim aircraft on our actuators: surface ownership, hinge loads, frames, errors."""

import math

from eha_ros.flight.aircraft import Aircraft, PSF, STATE_INDEX
from eha_ros.flight.config import FlightConfigError, load_flight_config
from flight_configs import variant
import jsbsim
import numpy as np
import pytest


@pytest.fixture
def config():
    return load_flight_config('737_cruise')


@pytest.fixture
def aircraft(config):
    with Aircraft(config) as trimmed:
        yield trimmed


def _angles(config, **values):
    return np.array([values.get(name, 0.0) for name in config.actuator_names])


def _stock_737():
    """Return the wheel's own 737, its FCS channels intact, trimmed as ours is."""
    jsbsim.FGJSBBase().debug_lvl = 0
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_dt(1e-3)
    assert fdm.load_model('737')
    assert fdm.load_ic('cruise_init', True)
    fdm['propulsion/set-running'] = -1
    fdm.run_ic()
    fdm.do_trim(1)
    return fdm


def test_the_trim_is_the_stock_aircraft_s(aircraft):
    stock = _stock_737()
    for prop in ('fcs/elevator-pos-rad', 'fcs/left-aileron-pos-rad', 'attitude/theta-rad',
                 'fcs/throttle-cmd-norm[0]'):
        assert aircraft.fdm[prop] == stock[prop]


def test_the_surface_the_aerodynamics_uses_is_the_actuators(config, aircraft):
    # Ours: the ailerons at +-3 deg through the actuators. The stock 737: the same left
    # aileron deflection reached through its own roll channel (its aerosurface scale maps
    # a command of 1 to 0.35 rad), on top of the trim's command. The aerodynamic rolling
    # moment of the step is the same.
    delta = math.radians(3.0)
    stock = _stock_737()
    stock['fcs/aileron-cmd-norm'] = stock['fcs/aileron-cmd-norm'] + delta / 0.35
    aircraft.step(_angles(config, left_aileron=delta, right_aileron=-delta))
    stock.run()
    assert aircraft.fdm['fcs/left-aileron-pos-rad'] == pytest.approx(
        stock['fcs/left-aileron-pos-rad'], abs=1e-12)
    moment = aircraft.fdm['moments/l-aero-lbsft']
    assert moment == pytest.approx(stock['moments/l-aero-lbsft'], rel=1e-9)
    # And well away from the trim's: the deflection moved it.
    assert abs(moment) > 1e5


def test_the_stock_channels_no_longer_move_the_surfaces(config, aircraft):
    trimmed = aircraft.fdm['fcs/left-aileron-pos-rad']
    aircraft.fdm['fcs/aileron-cmd-norm'] = 1.0
    aircraft.fdm['fcs/elevator-cmd-norm'] = 1.0
    for _ in range(10):
        aircraft.step(_angles(config))
    assert aircraft.fdm['fcs/left-aileron-pos-rad'] == trimmed
    assert aircraft.fdm['fcs/elevator-pos-rad'] == aircraft.trimmed['fcs/elevator-pos-rad']


def test_the_mapping_is_the_configured_combination(config, aircraft):
    left, right = math.radians(4.0), math.radians(-2.0)
    aircraft.step(_angles(config, left_aileron=left, right_aileron=right,
                          left_elevator=0.01, right_elevator=0.03, left_spoiler=math.pi / 4,
                          right_spoiler=0.0))
    fdm, trimmed = aircraft.fdm, aircraft.trimmed
    assert fdm['fcs/left-aileron-pos-rad'] == pytest.approx(
        trimmed['fcs/left-aileron-pos-rad'] + 0.5 * (left - right), abs=1e-15)
    assert fdm['fcs/elevator-pos-rad'] == pytest.approx(
        trimmed['fcs/elevator-pos-rad'] + 0.02, abs=1e-15)
    assert fdm['fcs/speedbrake-pos-norm'] == pytest.approx(0.5, abs=1e-12)  # one of two at 45


def test_a_positive_jsbsim_roll_rate_is_a_positive_flu_x_rate(config, aircraft):
    delta = math.radians(5.0)
    for _ in range(300):
        aircraft.step(_angles(config, left_aileron=delta, right_aileron=-delta))
    state = aircraft.read_state()
    p = aircraft.fdm['velocities/p-rad_sec']
    assert p > 0.01  # right wing going down
    assert state[STATE_INDEX['p_flu']] == p
    assert state[STATE_INDEX['q_flu']] == -aircraft.fdm['velocities/q-rad_sec']
    assert state[STATE_INDEX['r_flu']] == -aircraft.fdm['velocities/r-rad_sec']
    # Level flight: the specific force points up in FLU, about 1 g.
    assert state[STATE_INDEX['az_flu']] == pytest.approx(9.81, rel=0.02)


def test_hinge_loads_follow_the_hinge_formula(config, aircraft):
    fdm = aircraft.fdm
    angles = _angles(config, left_aileron=0.2, right_aileron=-0.1, rudder=0.05,
                     left_spoiler=0.3)
    loads = aircraft.loads(angles)
    qbar = fdm['aero/qbar-psf'] * 47.880259
    for i, name in enumerate(config.actuator_names):
        h = config.hinge[name]
        local = h.incidence.sign * fdm[h.incidence.prop]
        delta = h.ratio * angles[i]
        hinge = qbar * h.area_m2 * h.chord_m * (h.ch0 + h.ch_alpha_per_rad * local
                                                + h.ch_delta_per_rad * delta)
        assert loads[i] == pytest.approx(-h.ratio * hinge, rel=1e-6)
    # A positive deflection against the airflow is resisted (TLD > 0), a negative aided
    # ... until the restoring term turns: the sign follows the deflection.
    assert loads[config.actuator_names.index('left_aileron')] > 0.0
    assert loads[config.actuator_names.index('right_aileron')] < 0.0


def test_hinge_defaults_load_the_actuators_visibly_and_near_stall(config, aircraft):
    # At the cruise's qbar, the trimmed surfaces carry a visible share of their stall
    # torque, and a full deflection approaches it (rate saturation and stall in flight).
    qbar = aircraft.state[STATE_INDEX['qbar_pa']]
    assert qbar == pytest.approx(aircraft.fdm['aero/qbar-psf'] * PSF)
    trim_loads = aircraft.loads(_angles(config))
    for i, name in enumerate(config.actuator_names):
        stall = config.actuator_params[i].stall_torque
        full = config.actuator_params[i].travel_limit_rad
        worst = max(abs(v) for v in (aircraft.loads(_angles(config, **{name: full}))[i],
                                     aircraft.loads(_angles(config, **{name: -full}))[i]))
        assert 0.5 * stall < worst < stall, name
        if name in ('left_aileron', 'right_aileron', 'left_elevator', 'right_elevator'):
            assert abs(trim_loads[i]) > 0.02 * stall, name


@pytest.mark.parametrize('change, message', [
    (lambda d: d.update(aircraft='no_such_plane'), "'no_such_plane' is not a JSBSim aircraft"),
    (lambda d: d['surfaces'].update({'fcs/no-such-pos-rad': {'rudder': 1.0}}),
     "'fcs/no-such-pos-rad' is not a JSBSim property"),
    (lambda d: d['hinge']['rudder'].update(incidence='aero/no-such-angle'),
     "'aero/no-such-angle' is not a JSBSim property"),
    (lambda d: d.update(gated_channels=['Pitch', 'Steering']), "no FCS channel 'Steering'"),
    (lambda d: d.update(initial_conditions='no_such_init'),
     "'no_such_init' is not an initialisation file"),
    (lambda d: d.update(initial_conditions={'altitude_ft': 30000.0, 'airspeed_kt': 60.0}),
     'does not trim'),
])
def test_bad_aircraft_configurations_are_refused(tmp_path, change, message):
    config = load_flight_config(variant(tmp_path, change))
    with pytest.raises(FlightConfigError, match=message.replace('(', r'\(')):
        Aircraft(config)
