"""The command watchdog's three safe states, on a real fleet, counted in steps."""

from eha_ros.model.command_watchdog import arrival_steps_done, CommandWatchdog
from eha_ros.model.faults import Faults
from eha_ros.model.fleet import ActuatorFleet
from eha_ros.model.parameters import ParameterError, preset
import numpy as np
import pytest

DT = 1e-3


def run(fleet, watchdog, commands, steps):
    """Step ``steps`` times with no new command; return ``{step: actuators engaged}``."""
    loads = np.zeros(fleet.n)
    engaged = {}
    for k in range(steps):
        now = watchdog.before_step(k, commands, fleet)
        if now:
            engaged[k] = now
        fleet.step(commands, loads)
    return engaged


def test_hold_engages_at_the_timeout_with_the_measured_angle_and_the_next_command_resumes():
    fleet = ActuatorFleet('first_order', [preset('reversible')] * 2, dt=DT)
    watchdog = CommandWatchdog(2, DT, 0.1, 'hold')
    commands = np.array([0.2, 0.1])
    # Actuator 0 commanded at steps 0 and 50, actuator 1 never: 100 steps without a
    # command engage it (step 100 for actuator 1, 150 for actuator 0), not one earlier.
    angles = []
    engaged = {}
    for k in range(160):
        if k == 50:
            watchdog.commanded([0], k, fleet)
        if k in (100, 150):
            angles.append(fleet.measured_angle.copy())
        now = watchdog.before_step(k, commands, fleet)
        if now:
            engaged[k] = now
        fleet.step(commands, np.zeros(2))
    assert engaged == {100: [1], 150: [0]}
    assert commands[1] == angles[0][1] and commands[0] == angles[1][0]  # held there
    watchdog.commanded([0], 160, fleet)
    assert watchdog.engaged.tolist() == [False, True]


def test_center_commands_zero_and_bypass_opens_the_valve_then_restores_the_faults():
    fleet = ActuatorFleet('first_order', [preset('reversible')], dt=DT)
    own = Faults(friction_factor=2.0)
    fleet.set_faults(0, own)
    watchdog = CommandWatchdog(1, DT, 0.05, 'center')
    commands = np.array([0.2])
    run(fleet, watchdog, commands, 60)
    assert commands[0] == 0.0 and watchdog.engaged[0]
    watchdog.commanded([0], 60, fleet)
    watchdog.configure(0.05, 'bypass')
    run(fleet, watchdog, commands, 120)
    assert watchdog.engaged[0] and fleet.faults[0] == own.replace(bypass=True)
    # A fault set while bypassed is kept apart and the bypass stays.
    watchdog.set_faults(fleet, 0, own.replace(friction_factor=3.0))
    assert fleet.faults[0] == own.replace(friction_factor=3.0, bypass=True)
    watchdog.commanded([0], 200, fleet)
    assert not watchdog.engaged[0] and fleet.faults[0] == own.replace(friction_factor=3.0)


def test_off_by_default_and_bad_settings_are_refused():
    fleet = ActuatorFleet('first_order', [preset('reversible')], dt=DT)
    watchdog = CommandWatchdog(1, DT)
    assert run(fleet, watchdog, np.array([0.1]), 1000) == {}
    for timeout, action, name in ((-1.0, 'hold', 'command_timeout_s'),
                                  (float('nan'), 'hold', 'command_timeout_s'),
                                  (0.1, 'park', 'on_command_loss')):
        with pytest.raises(ParameterError, match=name):
            watchdog.configure(timeout, action)


def test_the_arrival_steps_take_the_age_in_whole_steps_off_and_never_go_below_zero():
    assert arrival_steps_done(100, 0, DT) == 100
    assert arrival_steps_done(100, 999_999, DT) == 100  # under one step: the take's
    assert arrival_steps_done(100, 1_000_000, DT) == 99
    assert arrival_steps_done(100, 37_500_000, DT) == 63
    assert arrival_steps_done(100, -5_000_000, DT) == 100  # a clock step back: no age
    assert arrival_steps_done(10, 10 ** 12, DT) == 0
    assert arrival_steps_done(np.array([5, 100]), np.array([2_000_000, 0]), DT).tolist() \
        == [3, 100]


def test_a_backlog_taken_late_does_not_feed_the_timer():
    """The last command arrived at step 100 but was taken at 250: the timer runs from 100."""
    fleet = ActuatorFleet('first_order', [preset('reversible')], dt=DT)
    watchdog = CommandWatchdog(1, DT, 0.2, 'hold')  # 200 steps
    commands = np.array([0.0])
    engaged = {}
    for k in range(400):
        if k == 100:
            watchdog.commanded([0], k, fleet)
        if k == 250:  # a command that arrived at step 120, taken now
            commands[0] = 0.05
            watchdog.commanded([0], arrival_steps_done(k, 130_000_000, DT), fleet)
        now = watchdog.before_step(k, commands, fleet)
        if now:
            engaged[k] = now
        fleet.step(commands, np.zeros(1))
    assert engaged == {320: [0]}  # 200 steps after the arrival at 120, not after 250


def test_a_command_older_than_the_timeout_puts_the_actuator_back_before_the_next_step():
    fleet = ActuatorFleet('first_order', [preset('reversible')], dt=DT)
    watchdog = CommandWatchdog(1, DT, 0.1, 'hold')  # 100 steps
    commands = np.array([0.0])
    assert run(fleet, watchdog, commands, 150) == {100: [0]}
    held = commands[0]
    commands[0] = 0.3  # arrived 120 steps ago: stale when taken
    watchdog.commanded([0], arrival_steps_done(150, 120_000_000, DT), fleet)
    assert watchdog.before_step(150, commands, fleet) == [0]
    assert commands[0] == fleet.measured_angle[0] and commands[0] != 0.3
    assert held == commands[0]


@pytest.mark.parametrize('action', ['hold', 'center', 'bypass'])
def test_a_stale_command_leaves_an_engaged_actuator_in_the_safe_state_a_fresh_one_resumes(
        action):
    """A command that arrived a timeout or more before it was taken does not resume it."""
    fleet = ActuatorFleet('first_order', [preset('reversible')], dt=DT)
    watchdog = CommandWatchdog(1, DT, 0.1, action)
    commands = np.array([0.2])
    assert run(fleet, watchdog, commands, 120) == {100: [0]}
    safe, faults = commands[0], fleet.faults[0]
    # Taken at 120 steps done, arrived at 20: 100 steps old, the timeout exactly.
    commands[0] = 0.3  # what apply_input wrote
    watchdog.commanded([0], 20, fleet, commands, taken_steps=120)
    assert watchdog.engaged[0] and commands[0] == safe and fleet.faults[0] == faults
    assert watchdog.before_step(120, commands, fleet) == []  # engaged once, not again
    # 99 steps old: fresh; it resumes normal operation with its own value.
    commands[0] = 0.3
    watchdog.commanded([0], 21, fleet, commands, taken_steps=120)
    assert not watchdog.engaged[0] and commands[0] == 0.3
    assert fleet.faults[0] == Faults()
