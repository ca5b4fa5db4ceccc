"""How the compiled steps hold N actuators: state, flag and parameter arrays.

A model step works on three arrays, one column (state) or row (parameters) per actuator:

- ``floats`` (``FLOAT_ROWS``, N) float64: theta, omega, XS, I, Err, T12, TFR, P12, Cor,
  XF (rows ``ANGLE`` .. ``FLAPPER``). Err is NaN before the first step (no previous
  error: the derivative term is then 0). Then the faults' state: the measured angle
  (what the loop and the published position see), the sensor's offset from the true
  angle, the accumulated sensor drift [rad], the oscillation's phase [rad], the count
  of faulted steps since reset (the index of the seeded noise), the surface's angle
  behind the backlash (theta without one; kept only while faulted), the present value of
  each ramped fault magnitude (``faults.RAMPED``, rows ``PRESENT`` on), then the faults
  injected (``fault_column``): the model step, the booleans and choices, the noise
  seed, and the target and per-step increment of each ramped magnitude (rows
  ``FAULT_DT`` on), then the command and the load the last step was given (rows
  ``APPLIED_COMMAND``, ``APPLIED_LOAD``). The measured angle is kept only while the
  actuator is faulted; healthy, it is theta;
- ``flags`` (``FLAG_ROWS``, N) int8: stuck, aiding (0/1), then the saturations -1/0/+1
  of Cor, XS, P12 and theta (rows ``STUCK`` .. ``END_STOP``), then ``FAILED`` (set to 1
  by a step refused as non-finite; its caller clears it), ``SENSOR_MODE`` (0: the loop
  sees theta; 1: theta plus the sensor offset; 2: the measured angle held) and
  ``FAULTED`` (1 from a set of faults with a fault or a ramp under way until a set with
  neither: the step takes the faults' blocks, which with healthy values give the
  healthy step's numbers);
- ``params`` (N or 1, ``PARAMETER_COLUMNS``) float64: everything a step needs from an
  ``EhaParameters`` and the step, derived constants included (``parameter_row``); a
  single row is shared by every actuator.

A row of ``floats`` or ``flags`` is contiguous, so ``ActuatorFleet`` publishes each as
an array of shape (N,) with no copy, and a healthy step never reads the faults' rows
(they cost it no memory traffic).
"""

import math
from typing import Callable, NamedTuple

from numba import types
import numpy as np

from ._jit import njit
from .faults import Faults, HEALTHY, RAMPED
from .parameters import EhaParameters
from .servo_valve import spool_constants

__all__ = ['FLAG_ROWS', 'FLOAT_ROWS', 'KERNEL_ARGUMENTS', 'NO_FAILED_AFTER', 'NO_FLAGS_AFTER',
           'NO_FLOATS_AFTER', 'PARAMETER_COLUMNS', 'STATE_TYPES', 'all_finite', 'fault_column',
           'keep_step', 'measured_angle', 'measured_angles', 'new_arrays', 'parameter_row',
           'place_faults', 'state_tuple', 'step_kernel', 'store_state']

# Rows of ``floats``.
ANGLE, VELOCITY, SPOOL, INTEGRAL, ERROR, MOTOR_TORQUE, FRICTION, PRESSURE, CURRENT, \
    FLAPPER, MEASURED, SENSOR_OFFSET, DRIFT, PHASE, SAMPLE, SURFACE = range(16)
PRESENT = 16  # the present values of ``faults.RAMPED``, one row each
# The faults injected: the model step dt [s], runaway (-1/0/+1), jam, spool stuck,
# bypass (0/1), the bypass damping CB [N*m*s/rad], sensor frozen, oscillation solid
# (0/1: liquid), at the sensor (0/1: at the current), the noise seed, the position
# sensor on the motor (0/1: on the surface); then the target of each ``faults.RAMPED``
# magnitude and its increment per step.
FAULT_DT, RUNAWAY, JAM, SPOOL_STUCK, BYPASS, BYPASS_DAMPING, SENSOR_FROZEN, \
    OSCILLATION_SOLID, OSCILLATION_AT_SENSOR, SEED, SENSOR_AT_MOTOR = range(
        PRESENT + len(RAMPED), PRESENT + len(RAMPED) + 11)
TARGET = SENSOR_AT_MOTOR + 1
DELTA = TARGET + len(RAMPED)
# The inputs the last step was given: its command Com [rad] and load TLD [N*m].
APPLIED_COMMAND = DELTA + len(RAMPED)
APPLIED_LOAD = APPLIED_COMMAND + 1
FLOAT_ROWS = APPLIED_LOAD + 1
# Rows of ``flags``.
STUCK, AIDING, CURRENT_SATURATED, SPOOL_ON_STOP, PRESSURE_SATURATED, END_STOP, FAILED, \
    SENSOR_MODE, FAULTED = range(9)
FLAG_ROWS = 9


class _RowInputs(NamedTuple):
    """What a row's values are computed from: the set, the step, the spool's constants."""

    p: EhaParameters
    step_s: float
    substeps: int
    spool: tuple  # spool_constants(p, step_s)


# Columns of ``params`` in order, each ``(name, value)``: the module constant ``name`` is
# the column's index (``KP``), ``value(_RowInputs)`` its value. The step [s] and the
# number of sub-steps in it, the PID, the torque motor and flapper, the spool's constants
# (``spool_constants``, in their order), the valve, the motor and load, friction, the
# stops.
_COLUMNS = (
    ('STEP', lambda r: r.step_s),
    ('SUBSTEPS', lambda r: float(r.substeps)),
    ('KP', lambda r: r.p.kp_a_per_rad),
    ('KI', lambda r: r.p.ki_a_per_rad_s),
    ('KD', lambda r: r.p.kd_a_s_per_rad),
    ('CORM', lambda r: r.p.current_max_a),
    ('GM', lambda r: r.p.torque_motor_gain_nm_per_a),
    ('KF', lambda r: r.p.flapper_stiffness_nm_per_m),
    ('KFB', lambda r: r.p.feedback_stiffness_nm_per_m),
    ('XFM', lambda r: r.p.flapper_max_m),
    ('GSV', lambda r: r.spool[0]),
    ('BAND', lambda r: r.spool[1]),
    ('RATE', lambda r: r.spool[2]),
    ('TAU', lambda r: r.spool[3]),
    ('XSM', lambda r: r.spool[4]),
    ('DECAY', lambda r: r.spool[5]),
    ('MEAN_DECAY', lambda r: r.spool[6]),
    ('GP', lambda r: r.p.pressure_gain_pa_per_m),
    ('GQ', lambda r: r.p.flow_gain_m2_per_s),
    ('PSR', lambda r: r.p.supply_pressure_pa),
    ('DISP', lambda r: r.p.displacement_m3_per_rad),
    ('CM', lambda r: r.p.motor_damping_nm_s_per_rad),
    ('J', lambda r: r.p.inertia_kg_m2),
    ('CEQ', lambda r: r.p.equivalent_damping),
    ('TFRS', lambda r: r.p.static_friction_nm),
    ('TFRD', lambda r: r.p.dynamic_friction_nm),
    ('ETO', lambda r: r.p.opposing_efficiency),
    ('ETA', lambda r: r.p.aiding_efficiency),
    ('THM', lambda r: r.p.travel_limit_rad),
)
globals().update((name, index) for index, (name, _) in enumerate(_COLUMNS))
PARAMETER_COLUMNS = len(_COLUMNS)
_HEALTHY_PRESENT = tuple(float(getattr(HEALTHY, name)) for name in RAMPED)


def parameter_row(params: EhaParameters, step_s: float, substeps: int = 1) -> list:
    """Return the ``params`` row of one actuator: ``EhaParameters``, step [s], sub-steps.

    The derived constants (Ceq and the spool's, ``math.exp`` included) are computed here
    in Python, once per parameter set.
    """
    inputs = _RowInputs(params, step_s, substeps, spool_constants(params, step_s))
    return [value(inputs) for _, value in _COLUMNS]


def fault_column(faults: Faults, present: tuple, dt: float) -> tuple:
    """Return ``(faulted, rows)``: ``FAULTED`` and the rows ``FAULT_DT`` on for ``faults``.

    ``present`` holds the present values of the ``RAMPED`` magnitudes, from which each
    ramps to its target in ``faults`` over ``faults.ramp_s`` at step ``dt`` [s]: its
    increment per step is ``|target - present|*dt/ramp_s`` (0 with no ramp: the caller
    then sets the present value to the target, see ``place_faults``).
    """
    targets = [float(getattr(faults, name)) for name in RAMPED]
    if faults.ramp_s > 0.0:
        deltas = [abs(t - v) * dt / faults.ramp_s for t, v in zip(targets, present)]
    else:
        deltas = [0.0] * len(RAMPED)
    faulted = bool(faults.active()) or tuple(present) != _HEALTHY_PRESENT
    return faulted, [dt, float(faults.runaway), float(faults.jam),
                     float(faults.spool_stuck), float(faults.bypass),
                     faults.bypass_damping_nm_s_per_rad, float(faults.sensor_frozen),
                     float(faults.oscillation_mode == 'solid'),
                     float(faults.oscillation_at == 'sensor'), float(faults.seed),
                     float(faults.sensor_at == 'motor'), *targets, *deltas]


def place_faults(floats: np.ndarray, flags: np.ndarray, i: int, faults: Faults, dt: float,
                 restart: bool = False) -> None:
    """Put ``faults`` in actuator ``i``'s fault rows of ``floats`` and ``flags``, in place.

    A ramp starts from the present values (at once when ``faults.ramp_s`` is 0, or at
    ``restart``, a reset: then the sample count and the phase restart at 0 too). A
    sensor drift of 0 clears the accumulated drift; an actuator left with no fault and
    no ramp under way gets its healthy sensor back (measured angle = theta); the surface
    starts from theta when the actuator was healthy.
    """
    if restart or faults.ramp_s == 0.0:
        for j, name in enumerate(RAMPED):
            floats[PRESENT + j, i] = float(getattr(faults, name))
    if restart:
        floats[SAMPLE, i] = floats[PHASE, i] = floats[DRIFT, i] = 0.0
        floats[SENSOR_OFFSET, i] = 0.0
        floats[MEASURED, i] = floats[SURFACE, i] = floats[ANGLE, i]
        flags[SENSOR_MODE, i] = 0
    present = tuple(float(v) for v in floats[PRESENT:PRESENT + len(RAMPED), i])
    faulted, rows = fault_column(faults, present, dt)
    floats[FAULT_DT:APPLIED_COMMAND, i] = rows
    if faults.sensor_drift_rad_per_s == 0.0:
        floats[DRIFT, i] = 0.0
    if not flags[FAULTED, i]:  # from healthy: the sensor and the surface start from theta
        floats[SENSOR_OFFSET, i] = 0.0
        floats[MEASURED, i] = floats[SURFACE, i] = floats[ANGLE, i]
        flags[SENSOR_MODE, i] = 0
    flags[FAULTED, i] = faulted


def new_arrays(n: int) -> tuple:
    """Return ``(floats, flags)`` for ``n`` healthy actuators at rest, Err NaN (no step yet)."""
    floats = np.zeros((FLOAT_ROWS, n))
    floats[ERROR] = np.nan
    for j, value in enumerate(_HEALTHY_PRESENT):
        floats[PRESENT + j] = value
    return floats, np.zeros((FLAG_ROWS, n), dtype=np.int8)


# Argument types of the model kernels, so that they are compiled (or loaded from the
# cache) at import: floats, flags, params, commands and loads (one row per step), the
# actuator to report, and where to copy the state after each step (``keep_step``).
_MATRIX = types.float64[:, ::1]
KERNEL_ARGUMENTS = (_MATRIX, types.int8[:, ::1], _MATRIX, _MATRIX, _MATRIX, types.int64,
                    types.float64[:, :, ::1], types.int8[:, :, ::1], types.int64[::1])
# The Python type of each field of ``state_tuple`` after its status.
STATE_TYPES = (float,) * 7 + (bool, bool) + (float,) * 3 + (int,) * 4 + (float,) * 3


@njit
def state_tuple(floats: np.ndarray, flags: np.ndarray, i: int, status: int) -> tuple:
    """Return ``(status, *fields)`` of actuator ``i``, fields in ``ActuatorState`` order."""
    return (status, floats[ANGLE, i], floats[VELOCITY, i], floats[SPOOL, i],
            floats[INTEGRAL, i], floats[ERROR, i], floats[MOTOR_TORQUE, i],
            floats[FRICTION, i], flags[STUCK, i] != 0, flags[AIDING, i] != 0,
            floats[PRESSURE, i], floats[CURRENT, i], floats[FLAPPER, i],
            int(flags[CURRENT_SATURATED, i]), int(flags[SPOOL_ON_STOP, i]),
            int(flags[PRESSURE_SATURATED, i]), int(flags[END_STOP, i]),
            measured_angle(floats, flags, i), floats[APPLIED_COMMAND, i],
            floats[APPLIED_LOAD, i])


@njit
def store_inputs(floats: np.ndarray, commands: np.ndarray, loads: np.ndarray) -> None:
    """Store a step's inputs (N values, or one for all) as its ``APPLIED_*`` rows."""
    shared_command, shared_load = commands.shape[0] == 1, loads.shape[0] == 1
    for i in range(floats.shape[1]):
        floats[APPLIED_COMMAND, i] = commands[0 if shared_command else i]
        floats[APPLIED_LOAD, i] = loads[0 if shared_load else i]


@njit
def keep_step(k: int, status: int, floats: np.ndarray, flags: np.ndarray,
              floats_after: np.ndarray, flags_after: np.ndarray,
              failed_after: np.ndarray) -> None:
    """Copy the state after step ``k`` of a kernel call and its status, where there is room.

    ``floats_after[k]``, ``flags_after[k]`` and ``failed_after[k]`` receive the state and
    status after step k for as many steps as they have (none: shape (0, ...)); the kernel
    (``step_kernel``) calls this after each step.
    """
    if k < floats_after.shape[0]:
        floats_after[k] = floats
        flags_after[k] = flags
    if k < failed_after.shape[0]:
        failed_after[k] = status


def step_kernel(step: Callable, name: str) -> Callable:
    """Return the model kernel ``name``: the compiled loop of ``step`` over rows of inputs.

    ``step`` is a model's compiled one-step block (``first_order_step``,
    ``second_order_step``: N actuators once; -1 for a non-finite input, else how many
    actuators' step was not finite). The kernel takes ``KERNEL_ARGUMENTS`` and runs it
    once per row k of ``commands`` and ``loads`` (N values, or one for all): before step
    k > 0 it clears the ``FAILED`` flags of step k - 1 (the caller clears them before
    step 0), after it it stores the row's inputs as every actuator's ``APPLIED_COMMAND``
    and ``APPLIED_LOAD`` (``store_inputs``) and calls ``keep_step``, and a non-finite
    input ends the loop before its step. It returns ``state_tuple`` of actuator
    ``report`` with the last status.
    """
    def kernel(floats: np.ndarray, flags: np.ndarray, params: np.ndarray,
               commands: np.ndarray, loads: np.ndarray, report: int,
               floats_after: np.ndarray, flags_after: np.ndarray,
               failed_after: np.ndarray) -> tuple:
        status = 0
        for k in range(commands.shape[0]):
            if status > 0:
                flags[FAILED, :] = 0
            status = step(floats, flags, params, commands[k], loads[k])
            if status < 0:
                break
            store_inputs(floats, commands[k], loads[k])
            keep_step(k, status, floats, flags, floats_after, flags_after, failed_after)
        return state_tuple(floats, flags, report, status)

    kernel.__name__ = kernel.__qualname__ = name
    kernel.__doc__ = f'``{step.__name__}`` once per row of inputs, as ``layout.step_kernel`` says.'
    return njit(KERNEL_ARGUMENTS)(kernel)


# Nowhere to copy the state to: a kernel call whose state is read in place (``keep_step``).
NO_FLOATS_AFTER = np.zeros((0, 0, 0))
NO_FLAGS_AFTER = np.zeros((0, 0, 0), dtype=np.int8)
NO_FAILED_AFTER = np.zeros(0, dtype=np.int64)


@njit
def measured_angle(floats: np.ndarray, flags: np.ndarray, i: int) -> float:
    """Return actuator ``i``'s measured angle [rad]: theta itself while it is healthy."""
    return floats[MEASURED, i] if flags[FAULTED, i] else floats[ANGLE, i]


@njit
def measured_angles(floats: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Return every actuator's measured angle [rad] (``measured_angle``), a new array."""
    n = floats.shape[1]
    out = np.empty(n)
    for i in range(n):
        out[i] = measured_angle(floats, flags, i)
    return out


@njit
def all_finite(commands: np.ndarray, loads: np.ndarray) -> bool:
    """Return True when every command Com and load TLD is finite (neither NaN nor inf)."""
    for value in commands:
        if not math.isfinite(value):
            return False
    for value in loads:
        if not math.isfinite(value):
            return False
    return True


@njit
def store_state(floats: np.ndarray, flags: np.ndarray, i: int, angle: float, velocity: float,
                spool_position: float, integral: float, error: float, motor_torque: float,
                friction_torque: float, pressure: float, current: float,
                flapper_position: float, stuck: bool, aiding: bool, current_saturated: int,
                spool_on_stop: int, pressure_saturated: int, end_stop: int) -> None:
    """Store actuator ``i``'s state after a step in its column of ``floats`` and ``flags``.

    The fault state (measured angle and the rest) is the caller's: ``store_faults``.
    """
    floats[ANGLE, i] = angle
    floats[VELOCITY, i] = velocity
    floats[SPOOL, i] = spool_position
    floats[INTEGRAL, i] = integral
    floats[ERROR, i] = error
    floats[MOTOR_TORQUE, i] = motor_torque
    floats[FRICTION, i] = friction_torque
    floats[PRESSURE, i] = pressure
    floats[CURRENT, i] = current
    floats[FLAPPER, i] = flapper_position
    flags[STUCK, i] = stuck
    flags[AIDING, i] = aiding
    flags[CURRENT_SATURATED, i] = current_saturated
    flags[SPOOL_ON_STOP, i] = spool_on_stop
    flags[PRESSURE_SATURATED, i] = pressure_saturated
    flags[END_STOP, i] = end_stop
