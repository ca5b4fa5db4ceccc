"""The reset between test cases: the actuators as a fleet just built and given its faults."""

from eha_ros.model.command_watchdog import CommandWatchdog
from eha_ros.model.faults import Faults
from eha_ros.model.fleet import ActuatorFleet
from eha_ros.model.parameters import preset
from eha_ros.model.reset import reset_actuators
import numpy as np
import pytest

DT = 1e-3
# A ramped friction growth, a noisy biased sensor with its own seed, backlash: faults
# whose ramps, noise sequence and play all carry state from one step to the next.
FAULTS = [Faults(friction_factor=3.0, ramp_s=0.2),
          Faults(sensor_noise_rad=1e-3, sensor_bias_rad=0.01, seed=7),
          Faults(backlash_rad=0.004)]


def _inputs(steps, n):
    t = np.arange(steps) * DT
    commands = np.outer(0.2 * np.sin(2 * np.pi * 3 * t), np.ones(n))
    loads = np.outer(8.0 * np.cos(2 * np.pi * 5 * t), np.linspace(1.0, -1.0, n))
    return commands, loads


def _fleet(model):
    fleet = ActuatorFleet(model, [preset('reversible')] * len(FAULTS), dt=DT)
    for i, faults in enumerate(FAULTS):
        fleet.set_faults(i, faults)
    return fleet


@pytest.mark.parametrize('model', ['first_order', 'second_order'])
def test_after_a_reset_every_output_is_the_fresh_fleets_bit_for_bit(model):
    fresh = _fleet(model)
    commands, loads = _inputs(600, fresh.n)
    expected = fresh.run(commands, loads)

    used = _fleet(model)
    watchdog = CommandWatchdog(used.n, DT, 0.05, 'bypass')
    held_commands, held_loads = np.full(used.n, 0.3), np.full(used.n, -5.0)
    used.run(*_inputs(1234, used.n))  # a case: moving, loaded, stuck, ramps under way
    watchdog.before_step(1234, held_commands, used)  # timed out: bypassed
    assert watchdog.engaged.all() and all(f.bypass for f in used.faults)

    reset_actuators(used, watchdog, held_commands, held_loads)

    assert used.steps == 1234  # the count goes on
    assert not watchdog.engaged.any() and list(used.faults) == FAULTS
    assert (watchdog.last_command == 1234).all()
    assert not held_commands.any() and not held_loads.any()
    after = used.run(commands, loads)
    for name in ('angle', 'measured_angle', 'velocity', 'motor_torque', 'friction_torque',
                 'current', 'pressure', 'spool_position', 'stuck', 'aiding'):
        np.testing.assert_array_equal(getattr(after, name), getattr(expected, name), name)


def test_deactivation_puts_every_actuator_in_the_safe_state_at_once():
    fleet = ActuatorFleet('first_order', [preset('reversible')] * 2, dt=DT)
    commands = np.array([0.2, -0.1])
    fleet.run(np.tile(commands, (300, 1)), np.zeros((300, 2)))
    watchdog = CommandWatchdog(2, DT, 0.0, 'hold')  # the timeout off: the action still holds
    assert watchdog.engage_all(commands, fleet) == [0, 1]
    np.testing.assert_array_equal(commands, fleet.measured_angle)
    assert watchdog.engage_all(commands, fleet) == []  # engaged already
    watchdog.commanded([1], 300, fleet)
    assert watchdog.engaged.tolist() == [True, False]
