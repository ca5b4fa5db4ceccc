"""N first-order actuators stepped at once, for parameter sweeps and fleets.

``FirstOrderFleet`` runs the very step ``FirstOrderModel`` runs, the compiled
``first_order_kernel``, over its N actuators in one call (the model runs it at N = 1), so
actuator i of a fleet gives bit-identically the numbers a scalar model with actuator
i's parameters and inputs gives. State and outputs are arrays of shape (N,) named as the
fields of ``ActuatorState``; like the scalar model's state, each step updates them in
place (copy one to keep a step's values).
"""

import math
from typing import Optional, Sequence, Union

import numpy as np

from .actuator import InputError
from .first_order import first_order_kernel, FirstOrderModel
from .layout import (
    AIDING, ANGLE, CURRENT, CURRENT_SATURATED, END_STOP, ERROR, FLAPPER, FRICTION, INTEGRAL,
    MOTOR_TORQUE, new_arrays, PRESSURE, PRESSURE_SATURATED, SPOOL, SPOOL_ON_STOP, STUCK,
    VELOCITY)
from .limits import check_step
from .parameters import EhaParameters, ParameterError

__all__ = ['FirstOrderFleet']


class FirstOrderFleet:
    """``n`` first-order EHAs sharing one ``dt`` [s]; parameters shared or per actuator.

    ``params`` is one ``EhaParameters`` for all, or a sequence of ``n`` of them (a
    sweep). ``step(commands_rad, loads_nm)`` takes scalars or arrays of shape (n,).
    Arrays of shape (n,): ``angle``, ``velocity``, ``spool_position``, ``integral``,
    ``error`` (None before the first step), ``current``, ``pressure``, ``motor_torque``,
    ``friction_torque``, ``flapper_position`` (float), ``stuck``, ``aiding`` (bool),
    ``current_saturated``, ``spool_on_stop``, ``pressure_saturated``, ``end_stop`` (int8).
    """

    name = 'first_order'

    def __init__(self, params: Union[None, EhaParameters, Sequence[EhaParameters]] = None,
                 n: Optional[int] = None, dt: float = 1.0e-3) -> None:
        """Create ``n`` actuators at rest at angle 0.

        Every parameter set is checked as ``FirstOrderModel`` checks its own (``limits``).

        :raises ParameterError: ``dt`` out of its range, or a set the model cannot run
            (the message says which actuator's, for a sequence).
        """
        self.dt = check_step(dt)
        params = EhaParameters() if params is None else params
        if isinstance(params, EhaParameters):
            if n is None or n < 1:
                raise ValueError(f'n: must be >= 1 with one shared parameter set (got {n!r})')
            self.n = int(n)
            sets = [params]
        else:
            sets = list(params)
            if not sets or not all(isinstance(p, EhaParameters) for p in sets):
                raise TypeError('params: must be EhaParameters or a sequence of them')
            if n is not None and n != len(sets):
                raise ValueError(f'n: {n} does not match {len(sets)} parameter sets')
            self.n = len(sets)
        self._params = np.array([self._checked_row(p, i, len(sets) > 1)
                                 for i, p in enumerate(sets)])
        self._floats, self._flags = new_arrays(self.n)
        f, g = self._floats, self._flags
        self.angle, self.velocity, self.spool_position, self.integral = (
            f[ANGLE], f[VELOCITY], f[SPOOL], f[INTEGRAL])
        self.current, self.pressure, self.motor_torque, self.friction_torque = (
            f[CURRENT], f[PRESSURE], f[MOTOR_TORQUE], f[FRICTION])
        self.flapper_position = f[FLAPPER]
        self.stuck, self.aiding = g[STUCK].view(bool), g[AIDING].view(bool)
        self.current_saturated, self.spool_on_stop = g[CURRENT_SATURATED], g[SPOOL_ON_STOP]
        self.pressure_saturated, self.end_stop = g[PRESSURE_SATURATED], g[END_STOP]
        self.reset()

    def _checked_row(self, params: EhaParameters, i: int, several: bool) -> list:
        """Return the parameter row of set ``params`` (actuator ``i``), or refuse it."""
        try:
            return FirstOrderModel.checked_row(params, self.dt)[0]
        except ParameterError as error:
            if not several:
                raise
            raise ParameterError(error.name, f'{error.rule} (actuator {i})',
                                 error.value) from None

    def reset(self) -> None:
        """Put every actuator at rest at angle 0 and zero the step count."""
        self._floats.fill(0.0)
        self._floats[ERROR] = math.nan  # no previous step
        self._flags.fill(0)
        self.stuck.fill(True)
        self.steps = 0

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

        :raises InputError: a command or load is NaN or infinite; nothing is stepped.
        :raises FloatingPointError: some actuators' step was not finite; they keep their
            state, the others are stepped, and the step counts.
        """
        failed = first_order_kernel(self._floats, self._flags, self._params,
                                    self._inputs(commands_rad), self._inputs(loads_nm), 0)[0]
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
