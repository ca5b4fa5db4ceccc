"""Two-stage flapper-nozzle servo valve: torque motor, flapper, spool and two-gain valve.

Blocks 2-5 of the EHA model:

- torque motor ``TM = GM*Cor`` [N*m];
- flapper, quasi-static torque balance, ``XF = sat((TM - KFB*XS)/KF, +-XFM)`` [m];
- spool, first order with hard stops, ``XS' = GXF*XF``, ``XS in [-XSM, XSM]`` [m],
  equivalently ``tau_sv*XS' = GSV*Cor - XS`` with ``tau_sv = KF/(GXF*KFB)`` and
  ``GSV = GM/KFB`` while the flapper is off its stop;
- two-gain valve, ``P12 = sat(GP*(XS - QJ/GQ), +-PSR)`` [Pa] with the motor flow QJ.

The spool is integrated exactly over a step with the current held (zero-order hold):
at the constant rate ``GXF*XFM`` while the flapper is on its stop, then exponentially
towards ``GSV*Cor``. That makes it stable at any step and, through the spool's mean over
the step, lets the first-order model stay accurate at milliseconds.
"""

import math

from ._jit import njit
from .parameters import EhaParameters

__all__ = ['flapper_position', 'spool_constants', 'spool_step', 'valve_pressure']


@njit
def flapper_position(current: float, spool: float, gm: float, kf: float, kfb: float,
                     flapper_max: float) -> float:
    """Return XF [m] for servo current Cor [A] and spool position XS [m]."""
    xf = (gm * current - kfb * spool) / kf
    if xf > flapper_max:
        return flapper_max
    if xf < -flapper_max:
        return -flapper_max
    return xf


def spool_constants(params: EhaParameters, dt: float) -> tuple:
    """Return the spool's constants for a step ``dt`` [s], as ``spool_step`` takes them.

    ``(GSV [m/A], band [m], rate [m/s], tau_sv [s], XSM [m], exp(-dt/tau_sv), mean of
    exp(-t/tau_sv) over dt)``: band is the distance from the target GSV*Cor beyond which
    the flapper sits on its stop, rate the spool's speed then, GXF*XFM.
    """
    p = params
    tau = p.servo_time_constant
    decay = math.exp(-dt / tau)
    return (p.torque_motor_gain_nm_per_a / p.feedback_stiffness_nm_per_m,
            p.flapper_stiffness_nm_per_m * p.flapper_max_m / p.feedback_stiffness_nm_per_m,
            p.spool_rate_gain_per_s * p.flapper_max_m, tau, p.spool_max_m, decay,
            tau / dt * (1.0 - decay))


@njit
def spool_step(spool: float, current: float, dt: float, gain: float, band: float, rate: float,
               tau: float, limit: float, decay: float, mean_decay: float) -> tuple:
    """Return ``(XS at the step's end [m], XS's mean over the step [m], on_stop)``.

    The spool's exact motion over ``dt`` [s] from XS = ``spool`` with the current Cor
    held; the other arguments are ``spool_constants(params, dt)``. ``on_stop`` is -1, 0
    or +1 as the spool ends on its -XSM or +XSM hard stop. The motion within a step is
    monotone, so the stops clip it exactly; only the mean of a step in which the spool
    reaches a stop is approximated, by clipping too.
    """
    target = gain * current
    offset = spool - target
    if -band <= offset <= band:
        end = target + offset * decay
        mean = target + offset * mean_decay
    else:
        direction = 1.0 if offset > 0.0 else -1.0
        linear_time = (abs(offset) - band) / rate  # until the flapper leaves its stop
        if linear_time >= dt:
            end = spool - direction * rate * dt
            mean = spool - direction * rate * 0.5 * dt
        else:
            rest = dt - linear_time
            exponential = math.exp(-rest / tau)
            end = target + direction * band * exponential
            mean = (linear_time * (spool - direction * 0.5 * rate * linear_time)
                    + rest * target + direction * band * tau * (1.0 - exponential)) / dt
    if mean > limit:
        mean = limit
    elif mean < -limit:
        mean = -limit
    if end >= limit:
        return limit, mean, 1
    if end <= -limit:
        return -limit, mean, -1
    return end, mean, 0


@njit
def valve_pressure(spool: float, flow: float, gp: float, gq: float,
                   supply_pressure: float) -> tuple:
    """Return ``(P12 [Pa], saturated: -1, 0 or +1)`` for XS [m] and motor flow QJ [m^3/s]."""
    p12 = gp * (spool - flow / gq)
    if p12 > supply_pressure:
        return supply_pressure, 1
    if p12 < -supply_pressure:
        return -supply_pressure, -1
    return p12, 0
