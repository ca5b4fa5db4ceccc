"""How the compiled steps hold N actuators: state, flag and parameter arrays.

A model step works on three arrays, one column (state) or row (parameters) per actuator:

- ``floats`` (``FLOAT_ROWS``, N) float64: theta, omega, XS, I, Err, T12, TFR, P12, Cor,
  XF (rows ``ANGLE`` .. ``FLAPPER``). Err is NaN before the first step (no previous
  error: the derivative term is then 0);
- ``flags`` (``FLAG_ROWS``, N) int8: stuck, aiding (0/1), then the saturations -1/0/+1
  of Cor, XS, P12 and theta (rows ``STUCK`` .. ``END_STOP``);
- ``params`` (N or 1, ``PARAMETER_COLUMNS``) float64: everything a step needs from an
  ``EhaParameters`` and the step, derived constants included (``parameter_row``); a
  single row is shared by every actuator.

A row of ``floats`` or ``flags`` is contiguous, so ``FirstOrderFleet`` publishes each as
an array of shape (N,) with no copy.
"""

import math

from numba import types
import numpy as np

from ._jit import njit
from .parameters import EhaParameters
from .servo_valve import spool_constants

__all__ = ['FLAG_ROWS', 'FLOAT_ROWS', 'KERNEL_ARGUMENTS', 'PARAMETER_COLUMNS', 'STATE_TYPES',
           'all_finite', 'new_arrays', 'parameter_row', 'state_tuple', 'store_state']

# Rows of ``floats``.
ANGLE, VELOCITY, SPOOL, INTEGRAL, ERROR, MOTOR_TORQUE, FRICTION, PRESSURE, CURRENT, \
    FLAPPER = range(10)
FLOAT_ROWS = 10
# Rows of ``flags``.
STUCK, AIDING, CURRENT_SATURATED, SPOOL_ON_STOP, PRESSURE_SATURATED, END_STOP = range(6)
FLAG_ROWS = 6
# Columns of ``params``: the step [s] and the number of sub-steps in it, the PID, the
# torque motor and flapper, the spool's constants (``spool_constants``), the valve, the
# motor and load, friction, the stops.
STEP, SUBSTEPS, KP, KI, KD, CORM, GM, KF, KFB, XFM, GSV, BAND, RATE, TAU, XSM, DECAY, \
    MEAN_DECAY, GP, GQ, PSR, DISP, CM, J, CEQ, TFRS, TFRD, ETO, ETA, THM = range(29)
PARAMETER_COLUMNS = 29


def parameter_row(params: EhaParameters, step_s: float, substeps: int = 1) -> list:
    """Return the ``params`` row of one actuator: ``EhaParameters``, step [s], sub-steps.

    The derived constants (Ceq and the spool's, ``math.exp`` included) are computed here
    in Python, once per parameter set, by the same expressions as ever.
    """
    p = params
    return [step_s, float(substeps), p.kp_a_per_rad, p.ki_a_per_rad_s, p.kd_a_s_per_rad,
            p.current_max_a, p.torque_motor_gain_nm_per_a, p.flapper_stiffness_nm_per_m,
            p.feedback_stiffness_nm_per_m, p.flapper_max_m,
            *spool_constants(p, step_s),
            p.pressure_gain_pa_per_m, p.flow_gain_m2_per_s, p.supply_pressure_pa,
            p.displacement_m3_per_rad, p.motor_damping_nm_s_per_rad, p.inertia_kg_m2,
            p.equivalent_damping, p.static_friction_nm, p.dynamic_friction_nm,
            p.opposing_efficiency, p.aiding_efficiency, p.travel_limit_rad]


def new_arrays(n: int) -> tuple:
    """Return zeroed ``(floats, flags)`` for ``n`` actuators, Err NaN (no step yet)."""
    floats = np.zeros((FLOAT_ROWS, n))
    floats[ERROR] = np.nan
    return floats, np.zeros((FLAG_ROWS, n), dtype=np.int8)


# Argument types of the model kernels, so that they are compiled (or loaded from the
# cache) at import: floats, flags, params, commands, loads, the actuator to report.
_MATRIX = types.float64[:, ::1]
KERNEL_ARGUMENTS = (_MATRIX, types.int8[:, ::1], _MATRIX, types.float64[::1],
                    types.float64[::1], types.int64)
# The Python type of each field of ``state_tuple`` after its status.
STATE_TYPES = (float,) * 7 + (bool, bool) + (float,) * 3 + (int,) * 4


@njit
def state_tuple(floats: np.ndarray, flags: np.ndarray, i: int, status: int) -> tuple:
    """Return ``(status, *fields)`` of actuator ``i``, fields in ``ActuatorState`` order."""
    return (status, floats[ANGLE, i], floats[VELOCITY, i], floats[SPOOL, i],
            floats[INTEGRAL, i], floats[ERROR, i], floats[MOTOR_TORQUE, i],
            floats[FRICTION, i], flags[STUCK, i] != 0, flags[AIDING, i] != 0,
            floats[PRESSURE, i], floats[CURRENT, i], floats[FLAPPER, i],
            int(flags[CURRENT_SATURATED, i]), int(flags[SPOOL_ON_STOP, i]),
            int(flags[PRESSURE_SATURATED, i]), int(flags[END_STOP, i]))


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
    """Store actuator ``i``'s state after a step in its column of ``floats`` and ``flags``."""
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
