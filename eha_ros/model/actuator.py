"""The interface both actuator models share."""

import math
from typing import Optional

import numpy as np

from ._jit import JIT_ENABLED, njit
from .faults import Faults, HEALTHY
from .layout import (
    ANGLE, ERROR, INTEGRAL, new_arrays, NO_FAILED_AFTER, NO_FLAGS_AFTER, NO_FLOATS_AFTER,
    place_faults, SPOOL, STATE_TYPES, STUCK, VELOCITY)
from .limits import check_faults, check_row, check_step, COMMAND_LIMIT_RAD, LOAD_LIMIT_NM
from .parameters import EhaParameters
from .state import ActuatorState

__all__ = ['ActuatorModel', 'InputError', 'COMMAND_LIMIT_RAD', 'LOAD_LIMIT_NM', 'clip_inputs']


class InputError(ValueError):
    """A command or load that the model refuses (NaN or infinite); the state is unchanged."""


@njit
def clip_inputs(command: float, load: float) -> tuple:
    """Return Com [rad] and TLD [N*m] clipped to +-COMMAND_LIMIT_RAD and +-LOAD_LIMIT_NM."""
    return (min(max(command, -COMMAND_LIMIT_RAD), COMMAND_LIMIT_RAD),
            min(max(load, -LOAD_LIMIT_NM), LOAD_LIMIT_NM))


def _python_typed(kernel):
    """Wrap a model's step kernel run as pure Python so that it returns Python scalars."""
    def typed(*args):
        status, *fields = kernel(*args)
        return (int(status), *(kind(value) for kind, value in zip(STATE_TYPES, fields)))
    return typed


class ActuatorModel:
    """One EHA stepped at a fixed ``dt`` [s] by ``step(command_rad, load_torque_nm)``.

    ``state`` (an ``ActuatorState``) holds every state and output after the last step;
    ``steps`` counts steps since ``reset`` (a step refused as non-finite counts too, so
    ``time_s = steps*dt`` follows the caller's clock). ``params`` may be replaced between
    two steps; it takes effect at the next one. Construction and every assignment first
    check that the model can run the set at its ``dt`` (``limits``; ``runnable.
    check_runnable`` is the same check without a model): a refused set raises
    ``ParameterError`` and changes nothing. ``faults`` (a ``faults.Faults``, healthy by
    default) may be replaced the same way; the faults take effect, and their ramps start,
    at the next step.

    The step itself is the model's compiled kernel (``_kernel``, see
    ``first_order_kernel``) run on one actuator; ``state`` mirrors its arrays (``layout``)
    after each step.
    """

    name = ''
    _kernel = None

    def __init__(self, params: Optional[EhaParameters] = None, dt: float = 1.0e-3) -> None:
        """Create the model at rest at angle 0 with ``params`` (defaults) and step ``dt``.

        :raises ParameterError: ``dt`` out of [``MIN_STEP_S``, ``MAX_STEP_S``], or a set
            the model cannot run (see ``params`` and ``limits``).
        :raises TypeError: ``params`` is not an ``EhaParameters``.
        """
        self.dt = check_step(dt)
        kernel = type(self)._kernel
        self._step = kernel if JIT_ENABLED else _python_typed(kernel)
        self._floats, self._flags = new_arrays(1)
        self._command, self._load = np.zeros((1, 1)), np.zeros((1, 1))  # one step's row
        self._faults = HEALTHY
        self.params = EhaParameters() if params is None else params
        self.reset()

    @property
    def params(self) -> EhaParameters:
        """The ``EhaParameters`` in use.

        Assigning a set checks first that the model can run it at its ``dt`` (``limits``:
        derived constants, sub-steps, a trial step on a copy of the state); a refused set
        raises ``ParameterError`` and leaves the model exactly as it was.
        """
        return self._params

    @params.setter
    def params(self, params: EhaParameters) -> None:
        row, facts = self.checked_row(params, self.dt, **self._row_options())
        check_faults(self.name, self._faults, params, self.dt, row)
        self._row = np.array([row])
        self._params = params
        for name, value in facts.items():
            setattr(self, name, value)

    @property
    def faults(self) -> Faults:
        """The ``faults.Faults`` injected (healthy by default).

        Assigning a set checks it against the model's parameters and step first
        (``limits.check_faults``: a refused set raises ``ParameterError`` and changes
        nothing); it takes effect at the next step, where its magnitudes start their
        ramps from their present values (over ``ramp_s``; at once when 0).
        """
        return self._faults

    @faults.setter
    def faults(self, faults: Faults) -> None:
        if not isinstance(faults, Faults):
            raise TypeError(f'faults: must be Faults (got {type(faults).__name__})')
        check_faults(self.name, faults, self._params, self.dt, self._row[0])
        place_faults(self._floats, self._flags, 0, faults, self.dt)
        self._faults = faults

    @classmethod
    def checked_row(cls, params: EhaParameters, dt: float, **options: Optional[float]) -> tuple:
        """Return ``(row, facts)`` for ``params`` at step ``dt`` [s] once it is runnable.

        ``row`` is the model's ``layout.parameter_row``, ``facts`` the attributes it sets
        with it (the second-order ``substeps`` and ``substep_s``); ``options`` are the
        model's own (``max_substep_s`` of the second-order model). Builds nothing.

        :raises ParameterError: naming the parameter (or ``dt``) and the rule it broke.
        :raises TypeError: ``params`` is not an ``EhaParameters``.
        """
        if not isinstance(params, EhaParameters):
            raise TypeError(f'params: must be EhaParameters (got {type(params).__name__})')
        dt = check_step(dt)
        return check_row(cls._kernel, params, lambda p: cls._row(p, dt, **options))

    @classmethod
    def _row(cls, params: EhaParameters, dt: float, **options) -> tuple:
        """Return ``(layout.parameter_row, facts)`` of ``params`` for this model's step."""
        raise NotImplementedError

    def _row_options(self) -> dict:
        """Return the options of ``checked_row`` this model was built with."""
        return {}

    def reset(self, angle: float = 0.0, spool_position: float = 0.0, velocity: float = 0.0,
              integral: float = 0.0) -> None:
        """Put the actuator at rest (or moving at ``velocity``) and zero the step count.

        The faults stay injected, at their full magnitudes (no ramp under way).
        """
        for name, value in (('angle', angle), ('spool_position', spool_position),
                            ('velocity', velocity), ('integral', integral)):
            if not math.isfinite(value):
                raise InputError(f'{name}: must be finite (got {value!r})')
        limit = self._params.travel_limit_rad
        state = ActuatorState(min(max(angle, -limit), limit), velocity, spool_position,
                              integral)
        self._floats[:, 0] = 0.0
        self._flags[:, 0] = 0
        self._floats[ANGLE, 0] = state.angle
        self._floats[VELOCITY, 0] = state.velocity
        self._floats[SPOOL, 0] = state.spool_position
        self._floats[INTEGRAL, 0] = state.integral
        self._floats[ERROR, 0] = math.nan  # no previous step
        self._flags[STUCK, 0] = state.stuck
        place_faults(self._floats, self._flags, 0, self._faults, self.dt, restart=True)
        self.state = state
        self.steps = 0

    @property
    def time_s(self) -> float:
        """Model time [s] since ``reset``: steps*dt, so it never drifts."""
        return self.steps * self.dt

    def step(self, command_rad: float, load_torque_nm: float) -> ActuatorState:
        """Advance one ``dt`` with command Com [rad] and load TLD [N*m]; return ``state``.

        TLD > 0 resists positive rotation. NaN or infinite inputs raise ``InputError``
        and leave the state untouched; finite inputs are clipped to
        +-``COMMAND_LIMIT_RAD`` and +-``LOAD_LIMIT_NM``. A step whose result is not
        finite raises ``FloatingPointError``, keeps the state and still counts in
        ``steps``.
        """
        self._command[0, 0] = command_rad
        self._load[0, 0] = load_torque_nm
        result = self._step(self._floats, self._flags, self._row, self._command, self._load, 0,
                            NO_FLOATS_AFTER, NO_FLAGS_AFTER, NO_FAILED_AFTER)
        if result[0]:
            self._refuse(result[0], command_rad, load_torque_nm)
        s = self.state
        (_, s.angle, s.velocity, s.spool_position, s.integral, s.error, s.motor_torque,
         s.friction_torque, s.stuck, s.aiding, s.pressure, s.current, s.flapper_position,
         s.current_saturated, s.spool_on_stop, s.pressure_saturated, s.end_stop,
         s.measured_angle, s.applied_command, s.applied_load) = result
        self.steps += 1
        return s

    def _refuse(self, status, command_rad, load_torque_nm):
        """Raise the error of a refused step (kernel status -1: inputs, 1: result)."""
        if status < 0:
            raise InputError(
                f'command {command_rad!r} rad / load {load_torque_nm!r} N*m: must be finite')
        self.steps += 1
        raise FloatingPointError(f'{self.name} step gave a non-finite state; state kept')
