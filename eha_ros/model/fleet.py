"""N actuators of one model stepped at once, for parameter sweeps and fleets.

``ActuatorFleet`` runs the very step the scalar model runs, its compiled kernel
(``FirstOrderModel._kernel`` or ``SecondOrderModel._kernel``), over its N actuators in
one call (the model runs it at N = 1), so actuator i of a fleet gives bit-identically the
numbers a scalar model with actuator i's parameters, faults and inputs gives. Each
actuator has its own parameter row (one per actuator, even when all are equal), so
``set_params(i, ...)`` and ``set_faults(i, ...)`` touch actuator i alone. State and
outputs are arrays of shape (N,) named as the fields of ``ActuatorState``; like the
scalar model's state, each step updates them in place (copy one to keep a step's
values). ``FirstOrderFleet`` is the first-order case.
"""

import math
from typing import Optional, Sequence, Tuple, Type, Union

import numpy as np

from .actuator import ActuatorModel, InputError
from .faults import Faults, HEALTHY
from .first_order import FirstOrderModel
from .layout import (
    AIDING, ANGLE, CURRENT, CURRENT_SATURATED, END_STOP, ERROR, FAILED, FAULTED, FLAPPER,
    FRICTION, INTEGRAL, MEASURED, MOTOR_TORQUE, new_arrays, place_faults, PRESSURE,
    PRESSURE_SATURATED, SPOOL, SPOOL_ON_STOP, STUCK, SUBSTEPS, VELOCITY)
from .limits import check_faults, check_step
from .parameters import EhaParameters, ParameterError
from .second_order import SecondOrderModel
from .state import ActuatorState

__all__ = ['ActuatorFleet', 'FirstOrderFleet', 'SATURATION_FLAGS']

# The rows of ``ActuatorFleet.saturation_flags``.
SATURATION_FLAGS = ('current_saturated', 'spool_on_stop', 'pressure_saturated', 'end_stop')

_MODELS = {model.name: model for model in (FirstOrderModel, SecondOrderModel)}


class ActuatorFleet:
    """``n`` EHAs of one model sharing one ``dt`` [s]; parameters shared or per actuator.

    ``model_name_or_class`` is ``first_order``, ``second_order`` or the model class.
    ``params`` is one ``EhaParameters`` for all, or a sequence of ``n`` of them (a
    sweep). ``step(commands_rad, loads_nm)`` takes scalars or arrays of shape (n,).
    Arrays of shape (n,): ``angle``, ``velocity``, ``spool_position``, ``integral``,
    ``error`` (None before the first step), ``current``, ``pressure``, ``motor_torque``,
    ``friction_torque``, ``flapper_position`` (float), ``stuck``,
    ``aiding``, ``failed`` (bool: the actuator's last step was refused as non-finite, its
    state kept), ``current_saturated``, ``spool_on_stop``, ``pressure_saturated``,
    ``end_stop`` (int8), the last four also as one (4, n) view ``saturation_flags``
    (rows ``SATURATION_FLAGS``). ``measured_angle`` is a new array each time it is read.
    ``params`` and ``faults`` are tuples of the n sets in use.
    """

    def __init__(self, model_name_or_class: Union[str, Type[ActuatorModel]],
                 params: Union[None, EhaParameters, Sequence[EhaParameters]] = None,
                 n: Optional[int] = None, dt: float = 1.0e-3) -> None:
        """Create ``n`` healthy actuators at rest at angle 0.

        Every parameter set is checked as the scalar model checks its own (``limits``).

        :raises ParameterError: ``dt`` out of its range, an unknown model (named
            ``model``), or a set the model cannot run (the message says which actuator's,
            for a sequence).
        """
        model = _MODELS.get(model_name_or_class, model_name_or_class)
        if model not in _MODELS.values():
            raise ParameterError('model', 'one of ' + ', '.join(_MODELS), model_name_or_class)
        self._model = model
        self._kernel = model._kernel
        self.name = model.name
        self.dt = check_step(dt)
        params = EhaParameters() if params is None else params
        if isinstance(params, EhaParameters):
            if n is None or n < 1:
                raise ValueError(f'n: must be >= 1 with one shared parameter set (got {n!r})')
            self.n = int(n)
            sets = [params] * self.n
            several = False
        else:
            sets = list(params)
            if not sets or not all(isinstance(p, EhaParameters) for p in sets):
                raise TypeError('params: must be EhaParameters or a sequence of them')
            if n is not None and n != len(sets):
                raise ValueError(f'n: {n} does not match {len(sets)} parameter sets')
            self.n = len(sets)
            several = len(sets) > 1
        rows = {}
        for i, p in enumerate(sets):
            if id(p) not in rows:
                rows[id(p)] = self._checked_row(p, i, several)
        self._params = np.array([rows[id(p)] for p in sets])
        self._sets = list(sets)
        self._faults = [HEALTHY] * self.n
        self._floats, self._flags = new_arrays(self.n)
        f, g = self._floats, self._flags
        self.angle, self.velocity, self.spool_position, self.integral = (
            f[ANGLE], f[VELOCITY], f[SPOOL], f[INTEGRAL])
        self.current, self.pressure, self.motor_torque, self.friction_torque = (
            f[CURRENT], f[PRESSURE], f[MOTOR_TORQUE], f[FRICTION])
        self.flapper_position = f[FLAPPER]
        self.stuck, self.aiding = g[STUCK].view(bool), g[AIDING].view(bool)
        self.failed = g[FAILED].view(bool)
        self.current_saturated, self.spool_on_stop = g[CURRENT_SATURATED], g[SPOOL_ON_STOP]
        self.pressure_saturated, self.end_stop = g[PRESSURE_SATURATED], g[END_STOP]
        # The four saturation flags as one (4, n) view, rows in ``SATURATION_FLAGS`` order.
        self.saturation_flags = g[CURRENT_SATURATED:END_STOP + 1]
        self.reset()

    def _checked_row(self, params: EhaParameters, i: int, several: bool) -> list:
        """Return the parameter row of set ``params`` (actuator ``i``), or refuse it."""
        try:
            return self._model.checked_row(params, self.dt)[0]
        except ParameterError as error:
            if not several:
                raise
            raise ParameterError(error.name, f'{error.rule} (actuator {i})',
                                 error.value) from None

    @property
    def substeps(self) -> Tuple[int, ...]:
        """The sub-steps per step of each actuator (1 in the first-order model)."""
        return tuple(int(n) for n in self._params[:, SUBSTEPS])

    @property
    def params(self) -> Tuple[EhaParameters, ...]:
        """The n ``EhaParameters`` in use, actuator by actuator."""
        return tuple(self._sets)

    @property
    def faults(self) -> Tuple[Faults, ...]:
        """The n ``faults.Faults`` injected, actuator by actuator."""
        return tuple(self._faults)

    def _index(self, i: int) -> int:
        """Return actuator index ``i`` as an int in [0, n), or refuse it."""
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < self.n:
            raise IndexError(f'actuator: must be an integer in [0, {self.n}) (got {i!r})')
        return int(i)

    def set_params(self, i: int, params: EhaParameters) -> None:
        """Replace actuator ``i``'s parameters from the next step on.

        Checked exactly as the scalar model's ``params`` setter checks a set (its
        ``checked_row``, then the faults injected against it); a refused set raises
        ``ParameterError`` and changes nothing.
        """
        i = self._index(i)
        row = self._model.checked_row(params, self.dt)[0]
        check_faults(self.name, self._faults[i], params, self.dt, row)
        self._params[i] = row
        self._sets[i] = params

    def set_faults(self, i: int, faults: Faults) -> None:
        """Inject ``faults`` in actuator ``i`` from the next step on (ramps start there).

        Checked as the scalar model's ``faults`` setter checks them; a refused set raises
        ``ParameterError`` and changes nothing.
        """
        i = self._index(i)
        if not isinstance(faults, Faults):
            raise TypeError(f'faults: must be Faults (got {type(faults).__name__})')
        check_faults(self.name, faults, self._sets[i], self.dt, self._params[i])
        place_faults(self._floats, self._flags, i, faults, self.dt)
        self._faults[i] = faults

    def state(self, i: int) -> ActuatorState:
        """Return a copy of actuator ``i``'s state and outputs as an ``ActuatorState``."""
        i = self._index(i)
        state = ActuatorState()
        for name in ActuatorState.__slots__:
            if name == 'measured_angle':
                row = MEASURED if self._flags[FAULTED, i] else ANGLE
                state.measured_angle = float(self._floats[row, i])
                continue
            value = getattr(self, name)
            if name == 'error':
                value = None if value is None else float(value[i])
            elif name in ('stuck', 'aiding'):
                value = bool(value[i])
            elif name in ('current_saturated', 'spool_on_stop', 'pressure_saturated',
                          'end_stop'):
                value = int(value[i])
            else:
                value = float(value[i])
            setattr(state, name, value)
        return state

    def reset(self) -> None:
        """Put every actuator at rest at angle 0 and zero the step count.

        The faults stay injected, at their full magnitudes (no ramp under way).
        """
        self._floats.fill(0.0)
        self._floats[ERROR] = math.nan  # no previous step
        self._flags.fill(0)
        self.stuck.fill(True)
        self._any_failed = False
        for i, faults in enumerate(self._faults):
            place_faults(self._floats, self._flags, i, faults, self.dt, restart=True)
        self.steps = 0

    @property
    def measured_angle(self) -> np.ndarray:
        """The measured angle [rad] of each actuator, shape (n,): theta where healthy.

        A new array (the sensor's sample is kept only for a faulted actuator).
        """
        return np.where(self._flags[FAULTED] != 0, self._floats[MEASURED],
                        self._floats[ANGLE])

    @property
    def error(self) -> Optional[np.ndarray]:
        """Err [rad] of the last step, shape (n,); None before the first step."""
        return self._floats[ERROR] if self.steps else None

    @property
    def time_s(self) -> float:
        """Model time [s] since ``reset``."""
        return self.steps * self.dt

    def step(self, commands_rad: Union[float, Sequence[float], np.ndarray],
             loads_nm: Union[float, Sequence[float], np.ndarray]) -> None:
        """Advance every actuator one ``dt`` with commands Com [rad] and loads TLD [N*m].

        Sets ``failed`` to the actuators whose step was not finite (they keep their state).

        :raises InputError: a command or load is NaN or infinite; nothing is stepped.
        :raises FloatingPointError: some actuators' step was not finite; they keep their
            state, the others are stepped, and the step counts.
        """
        commands, loads = self._inputs(commands_rad), self._inputs(loads_nm)
        if self._any_failed:
            self.failed.fill(False)
        failed = self._kernel(self._floats, self._flags, self._params, commands, loads, 0)[0]
        self._any_failed = failed > 0
        if failed < 0:
            raise InputError('commands and loads: must be finite')
        self.steps += 1
        if failed:
            raise FloatingPointError(
                f'{self.name} fleet step gave a non-finite state for {failed} of {self.n} '
                'actuators; their state kept')

    def _inputs(self, values):
        """Return ``values`` as a contiguous float64 array of size 1 or n."""
        array = np.ascontiguousarray(values, dtype=float)
        if array.ndim != 1 or array.size not in (1, self.n):
            raise ValueError(f'inputs: expected a scalar or shape ({self.n},) '
                             f'(got shape {np.shape(values)})')
        if not array.flags.writeable:
            array = array.copy()
        return array


class FirstOrderFleet(ActuatorFleet):
    """``n`` first-order EHAs: ``ActuatorFleet('first_order', params, n, dt)``."""

    def __init__(self, params: Union[None, EhaParameters, Sequence[EhaParameters]] = None,
                 n: Optional[int] = None, dt: float = 1.0e-3) -> None:
        """Create ``n`` first-order actuators at rest at angle 0 (see ``ActuatorFleet``)."""
        super().__init__(FirstOrderModel, params, n, dt)
