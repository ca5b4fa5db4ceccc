"""``ActuatorFleet.advance``: K steps in one kernel call, only the last state kept."""

from eha_ros.model.faults import Faults
from eha_ros.model.fleet import ActuatorFleet
import numpy as np
import pytest


@pytest.mark.parametrize('model_name', ['first_order', 'second_order'])
def test_advance_is_run_without_the_copies(model_name):
    rng = np.random.default_rng(1)
    commands = np.repeat(rng.uniform(-0.3, 0.3, (8, 3)), 50, axis=0)
    loads = np.repeat(rng.uniform(-20, 20, (8, 3)), 50, axis=0)
    fleets = [ActuatorFleet(model_name, n=3) for _ in range(2)]
    for fleet in fleets:
        fleet.set_faults(1, Faults(backlash_rad=0.01, friction_factor=2.0))
    steps = fleets[0].run(commands, loads)
    for a in range(0, 400, 64):
        assert fleets[1].advance(commands[a:a + 64], loads[a:a + 64]) == 0
        assert np.array_equal(fleets[1].measured_angle, steps.measured_angle[
            min(a + 64, 400) - 1])
    assert fleets[1].steps == fleets[0].steps == 400
    for name in ('angle', 'velocity', 'current', 'pressure', 'surface_angle'):
        assert np.array_equal(getattr(fleets[1], name), getattr(fleets[0], name)), name


def test_advance_refuses_inputs_of_the_wrong_shape():
    fleet = ActuatorFleet('first_order', n=2)
    with pytest.raises(ValueError, match=r'shape \(K, 2\)'):
        fleet.advance(np.zeros((5, 3)), np.zeros((5, 3)))
