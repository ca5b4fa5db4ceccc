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
from typing import NamedTuple, Optional, Sequence, Tuple, Type, Union

import numpy as np

from .actuator import ActuatorModel, InputError
from .faults import Faults, HEALTHY
from .first_order import FirstOrderModel
from .layout import (
    AIDING, ANGLE, APPLIED_COMMAND, APPLIED_LOAD, CURRENT, CURRENT_SATURATED, END_STOP,
    ERROR, FAILED, FAULTED, FLAPPER, FRICTION, INTEGRAL, MEASURED, measured_angles,
    MOTOR_TORQUE, new_arrays, NO_FAILED_AFTER, NO_FLAGS_AFTER, NO_FLOATS_AFTER, place_faults,
    PRESSURE, PRESSURE_SATURATED, SPOOL, SPOOL_ON_STOP, STUCK, SUBSTEPS, SURFACE, VELOCITY)
from .limits import check_faults, check_step
from .parameters import EhaParameters, ParameterError
from .second_order import SecondOrderModel
from .state import ActuatorState

__all__ = ['ActuatorFleet', 'FirstOrderFleet', 'FleetSteps', 'SATURATION_FLAGS', 'state_array',
           'state_source', 'StateSource', 'write_state']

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
        for name in (*_FLOAT_ATTRIBUTES, *_FLAG_ATTRIBUTES):
            setattr(self, name, state_array(name, self._floats, self._flags))
        # The four saturation flags as one (4, n) view, rows in ``SATURATION_FLAGS`` order.
        self.saturation_flags = self._flags[CURRENT_SATURATED:END_STOP + 1]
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

    def restart(self) -> None:
        """Put every actuator back at its initial conditions, its faults injected afresh.

        As a fleet just built and then given its faults: at rest at angle 0, no previous
        step, every integrator and friction state zero, and each fault's ramp and onset
        counted from the next step. The step count goes on.
        """
        faults, steps = self._faults, self.steps
        self._faults = [HEALTHY] * self.n
        self.reset()
        for i, injected in enumerate(faults):
            if injected != HEALTHY:
                self.set_faults(i, injected)
        self.steps = steps

    @property
    def measured_angle(self) -> np.ndarray:
        """The measured angle [rad] of each actuator, shape (n,): theta where healthy.

        A new array (the sensor's sample is kept only for a faulted actuator).
        """
        return measured_angles(self._floats, self._flags)

    @property
    def surface_angle(self) -> np.ndarray:
        """The surface's angle [rad] behind the backlash, shape (n,): theta without one.

        A new array (the surface is kept only for a faulted actuator).
        """
        return state_array('surface_angle', self._floats, self._flags)

    @property
    def state_arrays(self) -> Tuple[np.ndarray, np.ndarray]:
        """The kernel's own ``(floats, flags)``, rows as in ``layout`` (live, not copies).

        Where each state array lives in them: :func:`state_source`.
        """
        return self._floats, self._flags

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
        failed = self._kernel(self._floats, self._flags, self._params, commands, loads, 0,
                              NO_FLOATS_AFTER, NO_FLAGS_AFTER, NO_FAILED_AFTER)[0]
        self._any_failed = failed > 0
        if failed < 0:
            raise InputError('commands and loads: must be finite')
        self.steps += 1
        if failed:
            raise FloatingPointError(
                f'{self.name} fleet step gave a non-finite state for {failed} of {self.n} '
                'actuators; their state kept')

    def run(self, commands_rad: np.ndarray, loads_nm: np.ndarray) -> 'FleetSteps':
        """Advance every actuator K steps, row k of the inputs (shape (K, n)) at step k.

        What ``step`` called K times does, in one compiled call, without raising on a
        step that some actuators fail (they keep their state, as in ``step``): returns
        the state after each step as a :class:`FleetSteps` (its ``failed_count`` says how
        many actuators failed each step). The fleet's own arrays hold the last step's.

        :raises InputError: some command or load is NaN or infinite; nothing is stepped.
        """
        commands, loads = (np.ascontiguousarray(values, dtype=float)
                           for values in (commands_rad, loads_nm))
        if commands.ndim != 2 or commands.shape != loads.shape or commands.shape[1] != self.n:
            raise ValueError(f'inputs: expected two arrays of shape (K, {self.n}) '
                             f'(got {commands.shape} and {loads.shape})')
        if not (np.isfinite(commands).all() and np.isfinite(loads).all()):
            raise InputError('commands and loads: must be finite')
        steps = len(commands)
        floats = np.empty((steps,) + self._floats.shape)
        flags = np.empty((steps,) + self._flags.shape, dtype=np.int8)
        failed = np.zeros(steps, dtype=np.int64)
        if steps:
            if self._any_failed:
                self.failed.fill(False)
            self._kernel(self._floats, self._flags, self._params, commands, loads, 0,
                         floats, flags, failed)
            self._any_failed = failed[-1] > 0
        self.steps += steps
        return FleetSteps(floats, flags, failed)

    def advance(self, commands_rad: np.ndarray, loads_nm: np.ndarray) -> int:
        """Advance every actuator K steps as ``run`` does, keeping only the last state.

        ``commands_rad`` and ``loads_nm``: C-contiguous float64 arrays of shape (K, n),
        finite (a non-finite row ends the call before its step, as in ``run``). For a
        caller that reads the state every few steps (a population evaluated over a
        run): no copy of the state after each step. Returns how many actuators the last
        step failed.
        """
        if commands_rad.shape != loads_nm.shape or commands_rad.shape[1:] != (self.n,):
            raise ValueError(f'inputs: expected two arrays of shape (K, {self.n}) '
                             f'(got {commands_rad.shape} and {loads_nm.shape})')
        if self._any_failed:
            self.failed.fill(False)
        failed = self._kernel(self._floats, self._flags, self._params, commands_rad, loads_nm,
                              0, NO_FLOATS_AFTER, NO_FLAGS_AFTER, NO_FAILED_AFTER)[0]
        self._any_failed = failed > 0
        self.steps += len(commands_rad)
        return max(int(failed), 0)

    def _inputs(self, values):
        """Return ``values`` as one step's row of inputs: shape (1, 1) or (1, n), float64."""
        array = np.ascontiguousarray(values, dtype=float)
        if array.ndim != 1 or array.size not in (1, self.n):
            raise ValueError(f'inputs: expected a scalar or shape ({self.n},) '
                             f'(got shape {np.shape(values)})')
        if not array.flags.writeable:
            array = array.copy()
        return array.reshape(1, -1)


# The fleet's state arrays: the attributes that are rows of ``floats`` and ``flags``
# (those of ``stuck``, ``aiding`` and ``failed`` seen as bool).
_FLOAT_ATTRIBUTES = {
    'angle': ANGLE, 'velocity': VELOCITY, 'spool_position': SPOOL, 'integral': INTEGRAL,
    'current': CURRENT, 'pressure': PRESSURE, 'motor_torque': MOTOR_TORQUE,
    'friction_torque': FRICTION, 'flapper_position': FLAPPER,
    'applied_command': APPLIED_COMMAND, 'applied_load': APPLIED_LOAD}
_FLAG_ATTRIBUTES = {
    'stuck': STUCK, 'aiding': AIDING, 'failed': FAILED, 'current_saturated': CURRENT_SATURATED,
    'spool_on_stop': SPOOL_ON_STOP, 'pressure_saturated': PRESSURE_SATURATED,
    'end_stop': END_STOP}
_BOOL_FLAGS = ('stuck', 'aiding', 'failed')


class StateSource(NamedTuple):
    """Where state array ``name`` lives in ``(floats, flags)``: ``state_source(name)``.

    ``kind``: ``FLOAT`` (row ``row`` of floats), ``BOOL`` or ``FLAG`` (row ``row`` of
    flags, seen as bool or as the int8), ``MEASURED`` (floats row ``row`` (theta) where
    flags row ``faulted_row`` is 0, else floats row ``measured_row``: the sensor's sample,
    or the surface behind the backlash).
    """

    kind: int
    row: int
    measured_row: int = 0
    faulted_row: int = 0

    FLOAT = 0
    BOOL = 1
    FLAG = 2
    MEASURED = 3


def state_source(name: str) -> StateSource:
    """Return where the state array ``name`` lives (a :class:`StateSource`).

    :raises AttributeError: no state array of that name.
    """
    if name in _FLOAT_ATTRIBUTES:
        return StateSource(StateSource.FLOAT, _FLOAT_ATTRIBUTES[name])
    if name in _FLAG_ATTRIBUTES:
        return StateSource(StateSource.BOOL if name in _BOOL_FLAGS else StateSource.FLAG,
                           _FLAG_ATTRIBUTES[name])
    if name == 'measured_angle':
        return StateSource(StateSource.MEASURED, ANGLE, MEASURED, FAULTED)
    if name == 'surface_angle':
        return StateSource(StateSource.MEASURED, ANGLE, SURFACE, FAULTED)
    raise AttributeError(name)


def state_array(name: str, floats: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Return the state array ``name`` of ``floats`` and ``flags`` (their last two axes).

    A view of its row, or for ``measured_angle`` a new array: theta where healthy, the
    sensor's sample where faulted.
    """
    kind, row, measured_row, faulted_row = state_source(name)
    if kind == StateSource.FLOAT:
        return floats[..., row, :]
    if kind == StateSource.MEASURED:
        return np.where(flags[..., faulted_row, :] != 0, floats[..., measured_row, :],
                        floats[..., row, :])
    return flags[..., row, :].view(bool) if kind == StateSource.BOOL else flags[..., row, :]


def write_state(floats: np.ndarray, flags: np.ndarray, name: str, values) -> None:
    """Write ``values`` as state array ``name`` of ``floats`` and ``flags`` (shape (n,)).

    The inverse of reading it, for arrays built to be read (``layout.new_arrays``), not a
    fleet's: a measured angle is written as the sensor's sample and marked faulted, so
    that it reads back as written whatever theta is.
    """
    kind, row, measured_row, faulted_row = state_source(name)
    if kind == StateSource.MEASURED:
        floats[measured_row] = values
        flags[faulted_row] = 1
    elif kind == StateSource.FLOAT:
        floats[row] = values
    else:
        flags[row] = values


class FleetSteps:
    """The state after each of K steps of ``ActuatorFleet.run``.

    Attributes named as the fleet's state arrays, of shape (K, n) (``angle``,
    ``stuck``, ``measured_angle``, ...), and ``failed_count`` (K,): how many actuators
    each step failed (0 in a sound step; n when every actuator kept its state).
    """

    def __init__(self, floats: np.ndarray, flags: np.ndarray, failed: np.ndarray) -> None:
        """Keep the copies of ``floats`` and ``flags`` after each step (shape (K, rows, n))."""
        self._floats, self._flags = floats, flags
        self.failed_count = failed

    def __len__(self) -> int:
        """Return K, the number of steps."""
        return len(self.failed_count)

    def __getattr__(self, name: str) -> np.ndarray:
        """Return state array ``name`` over the K steps, shape (K, n)."""
        if name.startswith('_'):
            raise AttributeError(name)
        return state_array(name, self._floats, self._flags)


class FirstOrderFleet(ActuatorFleet):
    """``n`` first-order EHAs: ``ActuatorFleet('first_order', params, n, dt)``."""

    def __init__(self, params: Union[None, EhaParameters, Sequence[EhaParameters]] = None,
                 n: Optional[int] = None, dt: float = 1.0e-3) -> None:
        """Create ``n`` first-order actuators at rest at angle 0 (see ``ActuatorFleet``)."""
        super().__init__(FirstOrderModel, params, n, dt)
