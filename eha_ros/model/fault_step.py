"""The faults' blocks, shared by both model kernels (see ``faults`` and docs/faults.md).

A kernel takes this path only for an actuator whose ``FAULTED`` column is set; a healthy
actuator's step is the blocks' arithmetic unchanged. Per step, on the faulted path:

- each ramped magnitude moves towards its target by its increment (``fault_inputs``);
- the parameters a fault scales are replaced (``scaled_constants``): TFRs0 and TFRd0
  times the friction factor, GM (and GSV = GM/KFB) times the torque-motor factor, PSR
  times the supply factor, and with a leakage Cl the valve's pressure gain and Ceq
  (``GP' = GP/(1 + GP*Cl/GQ)``, ``Ceq' = CM + (GP'/GQ)*Disp^2``);
- the loop sees the measured angle (``sensed_angle``), the servo current gets the valve
  bias and the oscillation (``current_offset``) or is replaced (``forced_current``);
- after the step, the surface is placed behind the backlash (``backlash_surface``), the
  sensor sampled for the next step and the fault state stored (``store_faults``).
"""

import math

from ._jit import njit
from .friction import friction_case, must_stop
from .layout import (
    DELTA, DRIFT, FAULT_DT, MEASURED, OSCILLATION_AT_SENSOR,
    OSCILLATION_SOLID, PHASE, PRESENT, RUNAWAY, SAMPLE, SEED, SENSOR_AT_MOTOR, SENSOR_FROZEN,
    SENSOR_MODE, SENSOR_OFFSET, SURFACE, TARGET)
from .servo_valve import valve_pressure

__all__ = ['NO_FAULT_VALUES', 'backlash_surface', 'bypass_speed', 'current_offset', 'fault_inputs',
           'forced_current', 'gaussian', 'jammed', 'scaled_constants', 'sensed_angle',
           'spool_contact', 'store_faults']

_TWO_PI = 2.0 * math.pi
# What ``fault_inputs`` returns for a healthy actuator (it is not called for one).
NO_FAULT_VALUES = (1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
_WORD = 0xFFFFFFFF


@njit
def _ramp(present: float, target: float, increment: float) -> float:
    """Return ``present`` moved towards ``target`` by ``increment``, not beyond it."""
    if present < target:
        return min(present + increment, target)
    if present > target:
        return max(present - increment, target)
    return present


@njit
def _ramped(floats, i: int, j: int) -> float:
    """Return ramped magnitude ``j`` of actuator ``i`` after a step."""
    return _ramp(floats[PRESENT + j, i], floats[TARGET + j, i], floats[DELTA + j, i])


@njit
def fault_inputs(floats, i: int) -> tuple:
    """Return this step's magnitudes (``faults.RAMPED`` order) and the oscillation's value.

    ``(friction_factor, valve_bias_a, torque_motor_factor, supply_factor, Cl,
    oscillation_amplitude, oscillation_hz, sensor_bias_rad, sensor_drift_rad_per_s,
    sensor_noise_rad, backlash_rad, A*sin(phase))``, each magnitude ramped by one step.
    """
    amplitude = _ramped(floats, i, 5)
    oscillation = amplitude * math.sin(floats[PHASE, i]) if amplitude != 0.0 else 0.0
    return (_ramped(floats, i, 0), _ramped(floats, i, 1),
            _ramped(floats, i, 2), _ramped(floats, i, 3),
            _ramped(floats, i, 4), amplitude, _ramped(floats, i, 6),
            _ramped(floats, i, 7), _ramped(floats, i, 8),
            _ramped(floats, i, 9), _ramped(floats, i, 10), oscillation)


@njit
def scaled_constants(values: tuple, tfrs: float, tfrd: float, gm: float, gain: float,
                     psr: float, gp: float, gq: float, ceq: float, cm: float,
                     disp: float) -> tuple:
    """Return TFRs0, TFRd0, GM, GSV, PSR, GP and Ceq as the faults ``values`` make them.

    A leakage Cl [m^3/(s*Pa)] across the ports takes Ql = Cl*P12 of the valve's flow, so
    ``P12 = GP*(XS - (Disp*omega + Cl*P12)/GQ)``, i.e. ``P12 = GP'*(XS - Disp*omega/GQ)``
    with ``GP' = GP/(1 + GP*Cl/GQ)``, and Ceq becomes ``CM + (GP'/GQ)*Disp^2``.
    """
    friction_factor, _, torque_motor_factor, supply_factor, leakage = values[:5]
    if leakage != 0.0:
        gp = gp / (1.0 + gp * leakage / gq)
        ceq = cm + gp / gq * disp * disp
    return (tfrs * friction_factor, tfrd * friction_factor, gm * torque_motor_factor,
            gain * torque_motor_factor, psr * supply_factor, gp, ceq)


@njit
def current_offset(values: tuple, floats, i: int) -> float:
    """Return the current [A] added to the PID output: the bias, and a liquid OFC there."""
    if values[5] != 0.0 and floats[OSCILLATION_AT_SENSOR, i] == 0.0 and \
            floats[OSCILLATION_SOLID, i] == 0.0:
        return values[1] + values[11]
    return values[1]


@njit
def forced_current(values: tuple, floats, i: int, current_max: float, spool_max: float,
                   band: float, gain: float) -> tuple:
    """Return ``(forced, Cor [A], saturated, the current driving the torque motor [A])``.

    ``forced`` is True when a fault replaces the PID's output over the whole step. A
    runaway +-1 drives the valve fully open: Cor = +-(XSM + KF*XFM/KFB)/GSV, which keeps
    the flapper on its stop until the spool is on its stop. A solid OFC at the current
    replaces the PID's output by ``sat(A*sin + bias, +-CorM)``.
    """
    runaway = floats[RUNAWAY, i]
    if runaway != 0.0:
        drive = runaway * (spool_max + band) / gain
        return True, drive, int(runaway), drive
    if values[5] != 0.0 and floats[OSCILLATION_SOLID, i] != 0.0 and \
            floats[OSCILLATION_AT_SENSOR, i] == 0.0:
        value = values[11] + values[1]
        if value > current_max:
            return True, current_max, 1, current_max
        if value < -current_max:
            return True, -current_max, -1, -current_max
        return True, value, 0, value
    return False, 0.0, 0, 0.0


@njit
def sensed_angle(angle: float, held: float, offset: float, mode: int) -> float:
    """Return the angle the loop sees: theta (mode 0), theta + offset (1), ``held`` (2)."""
    if mode == 1:
        return angle + offset
    if mode == 2:
        return held
    return angle


@njit
def spool_contact(spool: float, spool_max: float) -> int:
    """Return -1, 0 or +1 as a stuck spool XS [m] sits on its -XSM or +XSM stop."""
    return 1 if spool >= spool_max else -1 if spool <= -spool_max else 0


@njit
def jammed(spool: float, load: float, disp: float, gp: float, gq: float, psr: float,
           tfrs: float, tfrd: float, eto: float, eta: float) -> tuple:
    """Return ``(omega, P12, saturated, TFR, stuck, aiding)`` of a jammed output.

    omega = 0 whatever the torques; the valve sees no motor flow, so P12 = sat(GP*XS),
    and TFR is the static friction case of the active torque Disp*P12 - TLD.
    """
    pressure, saturated = valve_pressure(spool, 0.0, gp, gq, psr)
    friction, _, aiding = friction_case(0.0, disp * pressure - load, load, tfrs, tfrd, eto,
                                        eta)
    return 0.0, pressure, saturated, friction, True, aiding


@njit
def bypass_speed(memory: float, load: float, damping: float, tfrs: float, tfrd: float,
                 eto: float, eta: float) -> tuple:
    """Return the first-order ``(omega, P12, saturated, TFR, stuck, aiding)`` in bypass.

    No hydraulic torque: ``CB*omega = -TFR - TLD`` with the bypass damping CB [N*m*s/rad],
    friction by the same cases (active torque -TLD) and the same must-stop rule.
    """
    friction, stuck, aiding = friction_case(memory, -load, load, tfrs, tfrd, eto, eta)
    if stuck:
        return 0.0, 0.0, 0, friction, True, aiding
    velocity = (-friction - load) / damping
    if must_stop(velocity, memory):
        return 0.0, 0.0, 0, friction, False, aiding
    return velocity, 0.0, 0, friction, False, aiding


@njit
def _mix32(x: int) -> int:
    """Return a 32-bit integer hash of the 32-bit integer ``x`` (products fit in int64)."""
    x = (((x >> 16) ^ x) * 0x45D9F3B) & _WORD
    x = (((x >> 16) ^ x) * 0x45D9F3B) & _WORD
    return (x >> 16) ^ x


@njit
def gaussian(seed: int, sample: int) -> float:
    """Return the standard normal number ``sample`` of the stream ``seed``.

    Counter-based: two uniforms hashed from (seed, sample), then Box-Muller, so sample k
    is the same whatever came before it and a replay draws the very same numbers.
    """
    first = _mix32(seed ^ _mix32((sample & _WORD) ^ _mix32(sample >> 32)))
    second = _mix32(first ^ 0x9E3779B9)
    uniform = (first + 0.5) / 4294967296.0
    return math.sqrt(-2.0 * math.log(uniform)) * math.cos(_TWO_PI * second / 4294967296.0)


@njit
def backlash_surface(surface: float, angle: float, load: float, gap: float) -> float:
    """Return the surface's angle [rad] behind a backlash of width ``gap`` [rad].

    The surface sits within ``gap/2`` of the motor's angle theta. Inside the gap it is
    not driven and, with no inertia and no friction of its own, its load puts it at
    once against the side the load pushes it to: TLD > 0 (resisting theta > 0) at
    ``theta - gap/2``, TLD < 0 at ``theta + gap/2``, so the motor carries the whole load.
    With no load it stays where it is until the motor reaches it.
    """
    half = 0.5 * gap
    if load > 0.0:
        return angle - half
    if load < 0.0:
        return angle + half
    return min(max(surface, angle - half), angle + half)


@njit
def store_faults(floats, flags, i: int, angle: float, load: float, values: tuple) -> None:
    """Store actuator ``i``'s fault state after a step of angle theta [rad] under TLD.

    The count of faulted steps (the noise's index), the ramped magnitudes, the
    oscillation's phase advanced by 2*pi*f*dt, the drift integrated, the surface behind
    the backlash (``backlash_surface``), and the sensor's sample for the next step: held
    at onset when frozen, the oscillation itself for a solid OFC at the sensor, else the
    sensed angle (the surface's, or theta with the sensor on the motor) plus bias, drift,
    seeded noise and a liquid OFC, kept as its offset from theta.
    """
    dt = floats[FAULT_DT, i]
    floats[SAMPLE, i] += 1.0
    for j in range(11):
        floats[PRESENT + j, i] = values[j]
    phase = floats[PHASE, i] + _TWO_PI * values[6] * dt  # the increment is <= pi
    floats[PHASE, i] = phase - _TWO_PI if phase >= _TWO_PI else phase
    drift = floats[DRIFT, i] + values[8] * dt
    floats[DRIFT, i] = drift
    surface = backlash_surface(floats[SURFACE, i], angle, load, values[10])
    floats[SURFACE, i] = surface
    at_sensor = values[5] != 0.0 and floats[OSCILLATION_AT_SENSOR, i] != 0.0
    if floats[SENSOR_FROZEN, i] != 0.0:
        flags[SENSOR_MODE, i] = 2
        return
    if at_sensor and floats[OSCILLATION_SOLID, i] != 0.0:
        floats[MEASURED, i] = values[11]
        flags[SENSOR_MODE, i] = 2
        return
    offset = values[7] + drift
    if surface != angle and floats[SENSOR_AT_MOTOR, i] == 0.0:
        offset += surface - angle
    if values[9] != 0.0:
        offset += values[9] * gaussian(int(floats[SEED, i]), int(floats[SAMPLE, i]))
    if at_sensor:
        offset += values[11]
    if offset == 0.0 and values[9] == 0.0 and not at_sensor:
        floats[SENSOR_OFFSET, i] = 0.0
        floats[MEASURED, i] = angle
        flags[SENSOR_MODE, i] = 0
        return
    floats[SENSOR_OFFSET, i] = offset
    floats[MEASURED, i] = angle + offset
    flags[SENSOR_MODE, i] = 1
