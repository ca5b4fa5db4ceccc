"""Full second-order EHA model, the reference: ``J*omega' = T12 - CM*omega - TFR - TLD``.

Explicit integration is stable only for ``h < 2*J/Ceq``, so a step ``dt`` is split into
``substeps`` equal sub-steps no longer than ``max_substep_s`` (default ``J/Ceq``, half
the stability limit); the whole chain, PID included, runs at the sub-step, command and
load held over the step. The count is bounded (``limits.max_substeps``): a J/Ceq too
small for the step is refused when the model is built or its parameters replaced, so a
step's work is bounded. The sub-step's equations (Borello's four friction cases) and
why: docs/discretisation.md, "Second-order model".

The sub-step loop (``second_order_step``, over N actuators like the first-order step,
run by ``second_order_kernel`` once per row of inputs as that one; the model runs
it at N = 1) is compiled by numba from the same blocks as the
first-order step: PID, flapper, spool, valve, friction cases, must-stop, end stops.
"""

import math
from typing import Optional

import numpy as np

from ._jit import njit
from .actuator import ActuatorModel, clip_inputs
from .end_stops import apply_end_stops
from .fault_step import (
    current_offset, fault_inputs, forced_current, NO_FAULT_VALUES, scaled_constants,
    sensed_angle, spool_contact, store_faults)
from .friction import friction_case, must_stop
from .layout import (
    all_finite, ANGLE, BAND, BYPASS, BYPASS_DAMPING, CEQ, CM, CORM, DECAY, DISP, ERROR, ETA, ETO,
    FAILED, FAULTED, GM, GP, GQ, GSV, INTEGRAL, J, JAM, KD, KF, KFB, KI, KP, MEAN_DECAY, MEASURED,
    parameter_row, PSR, RATE, SENSOR_MODE, SENSOR_OFFSET, SPOOL, SPOOL_STUCK, STEP, step_kernel,
    store_state, SUBSTEPS, TAU, TFRD, TFRS, THM, VELOCITY, XFM, XSM)
from .limits import substep_count
from .parameters import EhaParameters
from .pid import pid_current
from .servo_valve import flapper_position, spool_step, valve_pressure

__all__ = ['SecondOrderModel', 'second_order_kernel']


@njit(inline='never')  # compiled once, called by the kernel's loop over rows
def second_order_step(floats: np.ndarray, flags: np.ndarray, params: np.ndarray,
                      commands: np.ndarray, loads: np.ndarray) -> int:
    """Step N second-order actuators by one step (all its sub-steps), inputs held.

    Arguments and result as ``first_order.first_order_step``; ``params`` holds the
    sub-step h [s] and their number. The faults' magnitudes, the oscillation's value and
    the sensor's offset are held over the step; the loop sees the measured angle at each
    sub-step. In bypass the active torque is ``-CB*omega - TLD`` (no T12, no CM: CB
    includes it); jammed, omega = 0 and theta is held.
    """
    if not all_finite(commands, loads):
        return -1
    shared, one_command, one_load = params.shape[0] == 1, commands.size == 1, loads.size == 1
    failed = 0
    for i in range(floats.shape[1]):
        p = 0 if shared else i
        command, load = clip_inputs(commands[0 if one_command else i],
                                    loads[0 if one_load else i])
        h = params[p, STEP]
        kp, ki, kd, corm = params[p, KP], params[p, KI], params[p, KD], params[p, CORM]
        gm, kf, kfb, xfm = params[p, GM], params[p, KF], params[p, KFB], params[p, XFM]
        gain, band, rate, tau, xsm, decay, mean_decay = (
            params[p, GSV], params[p, BAND], params[p, RATE], params[p, TAU],
            params[p, XSM], params[p, DECAY], params[p, MEAN_DECAY])
        disp, gp, gq, psr = params[p, DISP], params[p, GP], params[p, GQ], params[p, PSR]
        cm, inertia = params[p, CM], params[p, J]
        tfrs, tfrd, eto, eta, thm = (params[p, TFRS], params[p, TFRD], params[p, ETO],
                                     params[p, ETA], params[p, THM])
        faulted = flags[FAULTED, i] != 0
        values = NO_FAULT_VALUES
        offset = sensor_offset = held = 0.0
        sensor_mode = 0
        jam = spool_stuck = bypass = forced = False
        bypass_damping = forced_value = forced_drive = 0.0
        forced_saturated = 0
        if faulted:
            values = fault_inputs(floats, i)
            tfrs, tfrd, gm, gain, psr, gp, _ = scaled_constants(
                values, tfrs, tfrd, gm, gain, psr, gp, gq, params[p, CEQ], cm, disp)
            offset = current_offset(values, floats, i)
            sensor_mode = flags[SENSOR_MODE, i]
            sensor_offset, held = floats[SENSOR_OFFSET, i], floats[MEASURED, i]
            jam = floats[JAM, i] != 0.0
            spool_stuck = floats[SPOOL_STUCK, i] != 0.0
            bypass = floats[BYPASS, i] != 0.0
            bypass_damping = floats[BYPASS_DAMPING, i]
            forced, forced_value, forced_saturated, forced_drive = forced_current(
                values, floats, i, corm, xsm, band, gain)

        angle, velocity = floats[ANGLE, i], floats[VELOCITY, i]
        spool, integral = floats[SPOOL, i], floats[INTEGRAL, i]
        previous_error = floats[ERROR, i]
        current = flapper = pressure = friction = 0.0
        stuck = aiding = False
        current_saturated = spool_on_stop = pressure_saturated = end_stop = 0
        for _ in range(int(params[p, SUBSTEPS])):
            measured = angle
            if sensor_mode:
                measured = sensed_angle(angle, held, sensor_offset, sensor_mode)
            error = command - measured
            current, integral, current_saturated = pid_current(
                error, error if math.isnan(previous_error) else previous_error, integral, h,
                kp, ki, kd, corm, offset)
            previous_error = error
            drive = current
            if forced:
                current, current_saturated, drive = forced_value, forced_saturated, forced_drive
            flapper = flapper_position(drive, spool, gm, kf, kfb, xfm)
            if spool_stuck:
                spool_mean, spool_on_stop = spool, spool_contact(spool, xsm)
            else:
                spool, spool_mean, spool_on_stop = spool_step(
                    spool, drive, h, gain, band, rate, tau, xsm, decay, mean_decay)
            if bypass:
                pressure, pressure_saturated = 0.0, 0
                active = -bypass_damping * velocity - load
            else:
                pressure, pressure_saturated = valve_pressure(
                    spool_mean, disp * velocity, gp, gq, psr)
                active = disp * pressure - cm * velocity - load  # Tact
            friction, stuck, aiding = friction_case(velocity, active, load, tfrs, tfrd,
                                                    eto, eta)
            if jam:
                stuck = True
                angle, velocity, end_stop = apply_end_stops(angle, 0.0, thm)
                continue
            new_velocity = velocity + h * (active - friction) / inertia
            if must_stop(new_velocity, velocity):
                new_velocity = 0.0
            angle, velocity, end_stop = apply_end_stops(
                angle + h * new_velocity, new_velocity, thm)

        if not math.isfinite(angle + velocity + spool + integral + friction):
            failed += 1
            flags[FAILED, i] = 1
            continue
        store_state(floats, flags, i, angle, velocity, spool, integral, previous_error,
                    disp * pressure, friction, pressure, current, flapper, stuck, aiding,
                    current_saturated, spool_on_stop, pressure_saturated, end_stop)
        if faulted:
            store_faults(floats, flags, i, angle, load, values)
    return failed


second_order_kernel = step_kernel(second_order_step, 'second_order_kernel')


class SecondOrderModel(ActuatorModel):
    """The second-order reference model, sub-stepped for stability."""

    name = 'second_order'
    _kernel = second_order_kernel

    def __init__(self, params: Optional[EhaParameters] = None, dt: float = 1.0e-3,
                 max_substep_s: Optional[float] = None) -> None:
        """Create the model; ``max_substep_s`` [s] bounds the sub-step (default J/Ceq).

        :raises ParameterError: as ``ActuatorModel``, and when the step needs more
            sub-steps than ``limits.max_substeps(dt)`` (naming ``inertia_kg_m2`` or a term
            of Ceq, or ``max_substep_s`` when given) or ``max_substep_s`` is not finite
            and > 0.
        """
        self._max_substep_s = max_substep_s
        super().__init__(params, dt)

    @classmethod
    def _row(cls, params: EhaParameters, dt: float,
             max_substep_s: Optional[float] = None) -> tuple:
        substeps = substep_count(params, dt, max_substep_s)
        substep_s = dt / substeps
        return (parameter_row(params, substep_s, substeps),
                {'substeps': substeps, 'substep_s': substep_s})

    def _row_options(self) -> dict:
        return {'max_substep_s': self._max_substep_s}
