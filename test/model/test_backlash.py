"""Backlash between the motor and the surface against its analytic signature, both models.

The surface sits within half the gap b of the motor's angle theta; a load puts it against
the side it pushes it to, no load leaves it where it is until the motor reaches it (the
play operator). The expectations below are that operator, computed here from the motor's
angle, and the loop's steady state with the sensor on either side.
"""

from eha_ros import EhaParameters, ParameterError
from eha_ros.model.faults import Faults
from eha_ros.model.fleet import ActuatorFleet
import numpy as np
import pytest

MODELS = ('first_order', 'second_order')
DT = 1e-3
P = EhaParameters()
GAP = 0.02


def fleet_run(model_name, faults, commands, loads, params=P):
    """Return the ``FleetSteps`` of one actuator with ``faults`` over the inputs."""
    fleet = ActuatorFleet(model_name, params, n=1, dt=DT)
    fleet.set_faults(0, faults)
    commands = np.asarray(commands, dtype=float).reshape(-1, 1)
    loads = np.broadcast_to(np.asarray(loads, dtype=float).reshape(-1, 1), commands.shape)
    return fleet.run(commands, loads.copy())


def sine(steps, amplitude=0.1, hz=0.5):
    return amplitude * np.sin(2 * np.pi * hz * DT * np.arange(steps))


def play(motor, gap, start):
    """Return the play operator of ``motor``: the surface moves only when reached."""
    surface, out = start, np.empty_like(motor)
    for k, angle in enumerate(motor):
        surface = min(max(surface, angle - gap / 2), angle + gap / 2)
        out[k] = surface
    return out


@pytest.mark.parametrize('model_name', MODELS)
def test_a_reversal_without_load_leaves_a_dead_zone_of_the_gap_width(model_name):
    steps = fleet_run(model_name, Faults(backlash_rad=GAP, sensor_at='motor'),
                      sine(2000), 0.0)
    motor, surface = steps.angle[:, 0], steps.surface_angle[:, 0]
    assert np.allclose(surface, play(motor, GAP, 0.0), atol=1e-15, rtol=0)
    # After the top of the sine the surface stays put while the motor travels b back.
    top = int(np.argmax(motor))
    moved = top + int(np.flatnonzero(surface[top:] < surface[top])[0])
    step_travel = abs(motor[moved] - motor[moved - 1])
    assert motor[top] - motor[moved] == pytest.approx(GAP, abs=step_travel)
    assert np.all(surface[top:moved] == surface[top])


@pytest.mark.parametrize('model_name', MODELS)
def test_a_one_signed_load_keeps_the_surface_against_one_side(model_name):
    for load, side in ((20.0, -1.0), (-20.0, 1.0)):
        steps = fleet_run(model_name, Faults(backlash_rad=GAP, sensor_at='motor'),
                          sine(2000), load)
        offset = steps.surface_angle[:, 0] - steps.angle[:, 0]
        assert np.allclose(offset, side * GAP / 2, atol=1e-15, rtol=0)


@pytest.mark.parametrize('model_name', MODELS)
def test_a_load_that_changes_sign_with_the_motion_gives_a_hysteresis_of_the_gap_width(
        model_name):
    commands = sine(2000)
    loads = 20.0 * np.sign(np.gradient(commands))  # opposing the commanded motion
    steps = fleet_run(model_name, Faults(backlash_rad=GAP, sensor_at='motor'),
                      commands, loads)
    offset = steps.surface_angle[:, 0] - steps.angle[:, 0]
    assert np.allclose(offset[loads > 0], -GAP / 2, atol=1e-15, rtol=0)
    assert np.allclose(offset[loads < 0], GAP / 2, atol=1e-15, rtol=0)
    # At one motor angle, the rising and the falling surface differ by the gap.
    assert np.ptp(offset) == pytest.approx(GAP, abs=1e-15)


@pytest.mark.parametrize('model_name', MODELS)
@pytest.mark.parametrize('sensor_at', ['surface', 'motor'])
def test_the_loop_holds_the_side_the_sensor_is_on(model_name, sensor_at):
    # With an integrator and no friction the loop brings the measured angle to the
    # command: the surface's with the sensor on the surface, the motor's on the motor;
    # the load puts the surface b/2 below the motor.
    params = P.replace(ki_a_per_rad_s=0.2)
    faults = Faults(backlash_rad=GAP, sensor_at=sensor_at, friction_factor=0.0)
    steps = fleet_run(model_name, faults, np.full(8000, 0.1), 20.0, params)
    motor, surface = steps.angle[-1, 0], steps.surface_angle[-1, 0]
    assert surface == pytest.approx(motor - GAP / 2, abs=1e-15)
    held = surface if sensor_at == 'surface' else motor
    assert held == pytest.approx(0.1, abs=1e-6)
    assert steps.measured_angle[-1, 0] == held


@pytest.mark.parametrize('model_name', MODELS)
def test_the_gap_ramps_like_the_other_magnitudes(model_name):
    steps = fleet_run(model_name, Faults(backlash_rad=GAP, ramp_s=1.0), np.zeros(1500), 20.0)
    half_gap = steps.angle[:, 0] - steps.surface_angle[:, 0]
    k = np.arange(1, 1501)
    assert np.allclose(half_gap, np.minimum(GAP * k * DT, GAP) / 2, atol=1e-12, rtol=0)


def test_backlash_and_the_sensor_place_are_validated():
    for name, value in (('backlash_rad', -0.01), ('backlash_rad', 0.3),
                        ('backlash_rad', float('nan')), ('sensor_at', 'valve')):
        with pytest.raises(ParameterError) as caught:
            Faults(**{name: value})
        assert caught.value.name == 'fault.' + name
    assert Faults(backlash_rad=GAP).active() == ('backlash_rad',)
    assert Faults(sensor_at='motor').active() == ()
