"""The example law: its allocation to the actuators and the sense of each axis."""

import math

from eha_ros.flight.config import load_flight_config
from eha_ros.flight.frames import orientation_enu_flu
from eha_ros.flight.law import allocation, FlightLaw
import numpy as np
import pytest


@pytest.fixture
def config():
    return load_flight_config()


def _command(config, law, name):
    return law.commands[config.actuator_names.index(name)]


def test_allocation_gives_each_axis_property_its_deflection(config):
    matrix = allocation(config)
    names = config.actuator_names
    column = dict(zip(names, matrix[:, 0]))
    assert column['left_aileron'] == 1.0 and column['right_aileron'] == -1.0
    assert dict(zip(names, matrix[:, 1]))['left_elevator'] == 1.0
    assert dict(zip(names, matrix[:, 2]))['rudder'] == 1.0
    assert not matrix[names.index('left_spoiler')].any()


def test_each_axis_acts_in_the_right_sense(config):
    level = orientation_enu_flu(0.0, 0.0, 0.0)
    law = FlightLaw(config)
    # Bank reference right: left aileron down (positive), right up; nose-up pitch
    # reference: elevator trailing edge up (negative).
    law.update(level, (0, 0, 0), (0, 0, 9.81), math.radians(10.0), math.radians(2.0))
    assert _command(config, law, 'left_aileron') > 0.0 > _command(config, law, 'right_aileron')
    assert _command(config, law, 'left_elevator') < 0.0
    # A roll rate to the right (FLU x > 0) alone: opposed.
    law = FlightLaw(config)
    law.update(level, (0.1, 0, 0), (0, 0, 9.81), 0.0, 0.0)
    assert _command(config, law, 'left_aileron') < 0.0
    # A yaw rate to the right (FRD r > 0 is FLU z < 0): positive rudder (the 737's Cndr
    # < 0: nose left) damps it.
    law = FlightLaw(config)
    law.update(level, (0, 0, -0.1), (0, 0, 9.81), 0.0, 0.0)
    assert _command(config, law, 'rudder') > 0.0


def test_commands_are_limited(config):
    law = FlightLaw(config)
    law.update(orientation_enu_flu(0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 9.81), 3.0, -3.0)
    g = config.law
    assert np.isclose(_command(config, law, 'left_aileron'), g.aileron_limit_rad)
    assert np.isclose(_command(config, law, 'left_elevator'), g.elevator_limit_rad)
