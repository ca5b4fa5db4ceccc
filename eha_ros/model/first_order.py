"""Degraded first-order EHA model (Dalla Vedova et al.): inertia neglected.

With J = 0 the torque balance is algebraic, ``Ceq*omega = Disp*GP*XS - TFR - TLD``
(eqs. 3-4). The states are theta, XS and the PID integrator, with a memory of the
previous step's speed omega_m (the paper's Memory block) that selects the friction case
and breaks the algebraic loop. The speed comes from the spool's mean over the step, so
it is the step's mean speed and ``theta_k+1 = theta_k + dt*omega``; the reported spool
position is the one at the step's end. The step's equations and why:
docs/discretisation.md, "First-order model".

The step is written once, from the blocks, in ``first_order_step``, a loop over N
actuators, and compiled by numba (see ``_jit``) into ``first_order_kernel``, which runs
it once per row of inputs (``layout.step_kernel``): ``FirstOrderFleet`` runs it at N (a
replay many steps per call) and ``FirstOrderModel`` at N = 1.
"""

import math

import numpy as np

from ._jit import njit
from .actuator import ActuatorModel, clip_inputs
from .end_stops import apply_end_stops
from .fault_step import (
    bypass_speed, current_offset, fault_inputs, forced_current, jammed, NO_FAULT_VALUES,
    scaled_constants, sensed_angle, spool_contact, store_faults)
from .friction import friction_case, must_stop
from .layout import (
    all_finite, ANGLE, BAND, BYPASS, BYPASS_DAMPING, CEQ, CM, CORM, DECAY, DISP, ERROR, ETA, ETO,
    FAILED, FAULTED, GM, GP, GQ, GSV, INTEGRAL, JAM, KD, KF, KFB, KI, KP, MEAN_DECAY, MEASURED,
    parameter_row, PSR, RATE, SENSOR_MODE, SENSOR_OFFSET, SPOOL, SPOOL_STUCK, STEP, step_kernel,
    store_state, TAU, TFRD, TFRS, THM, VELOCITY, XFM, XSM)
from .parameters import EhaParameters
from .pid import pid_current
from .servo_valve import flapper_position, spool_step, valve_pressure

__all__ = ['FirstOrderModel', 'first_order_kernel', 'first_order_speed']


@njit
def first_order_speed(spool: float, memory: float, load: float, disp: float, gp: float,
                      gq: float, psr: float, ceq: float, cm: float, tfrs: float, tfrd: float,
                      eto: float, eta: float) -> tuple:
    """Return the step's ``(omega, P12, P12 saturated, TFR, stuck, aiding)``.

    The first-order torque balance for the spool's mean XS [m] over the step, the memory
    omega_m [rad/s] of the previous step's speed and the load TLD [N*m], then Disp, GP,
    GQ, PSR, Ceq, CM, TFRs0, TFRd0, EtOJ and EtAJ.
    """
    still_pressure, still_saturated = valve_pressure(spool, 0.0, gp, gq, psr)
    active = disp * still_pressure - load  # T0act
    friction, stuck, aiding = friction_case(memory, active, load, tfrs, tfrd, eto, eta)
    if stuck:
        return 0.0, still_pressure, still_saturated, friction, True, aiding
    velocity = (disp * gp * spool - friction - load) / ceq
    pressure, pressure_saturated = valve_pressure(spool, disp * velocity, gp, gq, psr)
    if pressure_saturated:
        velocity = (disp * pressure - friction - load) / cm
    if must_stop(velocity, memory):  # at rest: P12 at zero flow
        return 0.0, still_pressure, still_saturated, friction, False, aiding
    return velocity, pressure, pressure_saturated, friction, False, aiding


@njit(inline='never')  # compiled once, called by the kernel's loop over rows
def first_order_step(floats: np.ndarray, flags: np.ndarray, params: np.ndarray,
                     commands: np.ndarray, loads: np.ndarray) -> int:
    """Step N first-order actuators by one step with Com [rad] and TLD [N*m] held.

    ``floats`` and ``flags`` hold the N actuators' states (see ``layout``), ``params``
    their N rows (or one shared row), ``commands`` and ``loads`` N values each (or one
    for all). Returns -1 when an input is NaN or infinite (nothing is stepped), else the
    number of actuators whose step was not finite (they keep their state and their
    ``FAILED`` flag is set; the others are stepped). An actuator with faults
    (``FAULTED``) takes the faults' blocks (``fault_step``); a healthy one the blocks'
    arithmetic alone.
    """
    if not all_finite(commands, loads):
        return -1
    shared, one_command, one_load = params.shape[0] == 1, commands.size == 1, loads.size == 1
    failed = 0
    for i in range(floats.shape[1]):
        p = 0 if shared else i
        command, load = clip_inputs(commands[0 if one_command else i],
                                    loads[0 if one_load else i])
        dt = params[p, STEP]
        angle = floats[ANGLE, i]
        spool = floats[SPOOL, i]
        previous_error = floats[ERROR, i]
        tfrs, tfrd, gm, gain, psr = (params[p, TFRS], params[p, TFRD], params[p, GM],
                                     params[p, GSV], params[p, PSR])
        gp, ceq = params[p, GP], params[p, CEQ]
        faulted = flags[FAULTED, i] != 0
        measured, offset = angle, 0.0
        values = NO_FAULT_VALUES
        if faulted:
            values = fault_inputs(floats, i)
            tfrs, tfrd, gm, gain, psr, gp, ceq = scaled_constants(
                values, tfrs, tfrd, gm, gain, psr, gp, params[p, GQ], ceq, params[p, CM],
                params[p, DISP])
            measured = sensed_angle(angle, floats[MEASURED, i], floats[SENSOR_OFFSET, i],
                                    flags[SENSOR_MODE, i])
            offset = current_offset(values, floats, i)
        # Block 1, the PID on the measured angle: Err = Com - theta,
        # Cor = sat(Kp*Err + I + Kd*dErr/dt, +-CorM).
        error = command - measured
        current, integral, current_saturated = pid_current(
            error, error if math.isnan(previous_error) else previous_error,
            floats[INTEGRAL, i], dt, params[p, KP], params[p, KI], params[p, KD],
            params[p, CORM], offset)
        drive = current
        if faulted:
            forced, forced_value, forced_saturated, forced_drive = forced_current(
                values, floats, i, params[p, CORM], params[p, XSM], params[p, BAND], gain)
            if forced:
                current, current_saturated, drive = forced_value, forced_saturated, forced_drive
        # Blocks 2-4: torque motor and flapper XF, the spool XS over the step.
        flapper = flapper_position(drive, spool, gm, params[p, KF], params[p, KFB],
                                   params[p, XFM])
        if faulted and floats[SPOOL_STUCK, i] != 0.0:
            spool_end = spool_mean = spool
            spool_on_stop = spool_contact(spool, params[p, XSM])
        else:
            spool_end, spool_mean, spool_on_stop = spool_step(
                spool, drive, dt, gain, params[p, BAND], params[p, RATE], params[p, TAU],
                params[p, XSM], params[p, DECAY], params[p, MEAN_DECAY])
        # Blocks 5-6: valve P12, friction TFR and the speed omega from the memory omega_m.
        jam = faulted and floats[JAM, i] != 0.0
        if jam:
            velocity, pressure, pressure_saturated, friction, stuck, aiding = jammed(
                spool_mean, load, params[p, DISP], gp, params[p, GQ], psr, tfrs, tfrd,
                params[p, ETO], params[p, ETA])
        elif faulted and floats[BYPASS, i] != 0.0:
            velocity, pressure, pressure_saturated, friction, stuck, aiding = bypass_speed(
                floats[VELOCITY, i], load, floats[BYPASS_DAMPING, i], tfrs, tfrd,
                params[p, ETO], params[p, ETA])
        else:
            velocity, pressure, pressure_saturated, friction, stuck, aiding = \
                first_order_speed(spool_mean, floats[VELOCITY, i], load, params[p, DISP],
                                  gp, params[p, GQ], psr, ceq, params[p, CM], tfrs, tfrd,
                                  params[p, ETO], params[p, ETA])
        # Block 7: theta_k+1 = theta_k + dt*omega within the end stops (held if jammed).
        if jam:
            angle, velocity, end_stop = apply_end_stops(angle, 0.0, params[p, THM])
        else:
            angle, velocity, end_stop = apply_end_stops(angle + dt * velocity, velocity,
                                                        params[p, THM])
        if not math.isfinite(angle + velocity + spool_end + integral + friction):
            failed += 1
            flags[FAILED, i] = 1
            continue
        store_state(floats, flags, i, angle, velocity, spool_end, integral, error,
                    params[p, DISP] * pressure, friction, pressure, current, flapper, stuck,
                    aiding, current_saturated, spool_on_stop, pressure_saturated, end_stop)
        if faulted:
            store_faults(floats, flags, i, angle, load, values)
    return failed


first_order_kernel = step_kernel(first_order_step, 'first_order_kernel')


class FirstOrderModel(ActuatorModel):
    """The degraded first-order model; ``velocity`` is algebraic (no inertia)."""

    name = 'first_order'
    _kernel = first_order_kernel

    @classmethod
    def _row(cls, params: EhaParameters, dt: float) -> tuple:
        return parameter_row(params, dt), {}
