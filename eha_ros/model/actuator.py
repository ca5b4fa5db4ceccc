"""The interface both actuator models share."""

import math

from .parameters import EhaParameters
from .state import ActuatorState

__all__ = ['ActuatorModel', 'InputError', 'COMMAND_LIMIT_RAD', 'LOAD_LIMIT_NM']

# Finite inputs are clipped to these magnitudes so that every product in a step stays
# finite. Both are far beyond anything physical (the stops are within one turn, the stall
# torque is tens of N*m), so the clip never changes a realistic run.
COMMAND_LIMIT_RAD = 1.0e6
LOAD_LIMIT_NM = 1.0e9


class InputError(ValueError):
    """A command or load that the model refuses (NaN or infinite); the state is unchanged."""


class ActuatorModel:
    """One EHA stepped at a fixed ``dt`` [s] by ``step(command_rad, load_torque_nm)``.

    ``state`` (an ``ActuatorState``) holds every state and output after the last step;
    ``steps`` counts steps since ``reset`` and ``time_s = steps*dt``. ``params`` may be
    replaced between two steps; it takes effect at the next one.
    """

    name = ''

    def __init__(self, params=None, dt=1.0e-3):
        """Create the model at rest at angle 0 with ``params`` (defaults) and step ``dt``."""
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0.0 < dt <= 1.0):
            raise ValueError(f'dt: must be in (0, 1] s (got {dt!r})')
        self.dt = float(dt)
        self.params = EhaParameters() if params is None else params
        self.reset()

    @property
    def params(self):
        """The ``EhaParameters`` in use."""
        return self._params

    @params.setter
    def params(self, params):
        if not isinstance(params, EhaParameters):
            raise TypeError(f'params: must be EhaParameters (got {type(params).__name__})')
        self._params = params
        self._configure(params)

    def _configure(self, params):
        """Cache whatever the step needs from ``params``."""

    def reset(self, angle=0.0, spool_position=0.0, velocity=0.0, integral=0.0):
        """Put the actuator at rest (or moving at ``velocity``) and zero the step count."""
        for name, value in (('angle', angle), ('spool_position', spool_position),
                            ('velocity', velocity), ('integral', integral)):
            if not math.isfinite(value):
                raise InputError(f'{name}: must be finite (got {value!r})')
        limit = self._params.travel_limit_rad
        self.state = ActuatorState(min(max(angle, -limit), limit), velocity,
                                   spool_position, integral)
        self.steps = 0

    @property
    def time_s(self):
        """Model time [s] since ``reset``: steps*dt, so it never drifts."""
        return self.steps * self.dt

    def step(self, command_rad, load_torque_nm):
        """Advance one ``dt`` with command Com [rad] and load TLD [N*m]; return ``state``.

        TLD > 0 resists positive rotation. NaN or infinite inputs raise ``InputError``
        and leave the state untouched; finite inputs are clipped to
        +-``COMMAND_LIMIT_RAD`` and +-``LOAD_LIMIT_NM``.
        """
        if not (math.isfinite(command_rad) and math.isfinite(load_torque_nm)):
            raise InputError(
                f'command {command_rad!r} rad / load {load_torque_nm!r} N*m: must be finite')
        command = min(max(command_rad, -COMMAND_LIMIT_RAD), COMMAND_LIMIT_RAD)
        load = min(max(load_torque_nm, -LOAD_LIMIT_NM), LOAD_LIMIT_NM)
        self._advance(command, load)
        self.steps += 1
        return self.state

    def _advance(self, command, load):
        """Integrate one dt; implemented by each model, which ends with ``_commit``."""
        raise NotImplementedError

    def _commit(self, *, angle, velocity, spool_position, integral, error, current,
                flapper_position, pressure, friction_torque, stuck, aiding,
                current_saturated, spool_on_stop, pressure_saturated, end_stop):
        """Store a step's results in ``state``; a non-finite one is refused, the old kept."""
        if not math.isfinite(angle + velocity + spool_position + integral + friction_torque):
            raise FloatingPointError(f'{self.name} step gave a non-finite state; state kept')
        s = self.state
        s.angle = angle
        s.velocity = velocity
        s.spool_position = spool_position
        s.integral = integral
        s.error = error
        s.current = current
        s.flapper_position = flapper_position
        s.pressure = pressure
        s.motor_torque = self._params.displacement_m3_per_rad * pressure
        s.friction_torque = friction_torque
        s.stuck = stuck
        s.aiding = aiding
        s.current_saturated = current_saturated
        s.spool_on_stop = spool_on_stop
        s.pressure_saturated = pressure_saturated
        s.end_stop = end_stop
