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

__all__ = ['SpoolDynamics', 'flapper_position', 'valve_pressure']


def flapper_position(current, spool, gm, kf, kfb, flapper_max):
    """Return XF [m] for servo current Cor [A] and spool position XS [m]."""
    xf = (gm * current - kfb * spool) / kf
    if xf > flapper_max:
        return flapper_max
    if xf < -flapper_max:
        return -flapper_max
    return xf


class SpoolDynamics:
    """The spool's exact motion over one step ``dt`` [s] with the current Cor held."""

    def __init__(self, params, dt):
        """Precompute the step's constants from ``EhaParameters`` ``params``."""
        p = params
        self.dt = dt
        self.gain = p.torque_motor_gain_nm_per_a / p.feedback_stiffness_nm_per_m  # GSV [m/A]
        # Distance from the target GSV*Cor beyond which the flapper sits on its stop [m].
        self.band = p.flapper_stiffness_nm_per_m * p.flapper_max_m / p.feedback_stiffness_nm_per_m
        self.rate = p.spool_rate_gain_per_s * p.flapper_max_m  # spool speed then [m/s]
        self.tau = p.servo_time_constant
        self.limit = p.spool_max_m
        self.decay = math.exp(-dt / self.tau)
        self.mean_decay = self.tau / dt * (1.0 - self.decay)  # mean of exp(-t/tau) over dt

    def step(self, spool, current):
        """Return ``(XS at the step's end [m], XS's mean over the step [m], on_stop)``.

        ``on_stop`` is -1, 0 or +1 as the spool ends on its -XSM or +XSM hard stop. The
        motion within a step is monotone, so the stops clip it exactly; only the mean of
        a step in which the spool reaches a stop is approximated, by clipping too.
        """
        dt = self.dt
        target = self.gain * current
        offset = spool - target
        band = self.band
        if -band <= offset <= band:
            end = target + offset * self.decay
            mean = target + offset * self.mean_decay
        else:
            direction = 1.0 if offset > 0.0 else -1.0
            rate = self.rate
            linear_time = (abs(offset) - band) / rate  # until the flapper leaves its stop
            if linear_time >= dt:
                end = spool - direction * rate * dt
                mean = spool - direction * rate * 0.5 * dt
            else:
                rest = dt - linear_time
                decay = math.exp(-rest / self.tau)
                end = target + direction * band * decay
                mean = (linear_time * (spool - direction * 0.5 * rate * linear_time)
                        + rest * target + direction * band * self.tau * (1.0 - decay)) / dt
        limit = self.limit
        if mean > limit:
            mean = limit
        elif mean < -limit:
            mean = -limit
        if end >= limit:
            return limit, mean, 1
        if end <= -limit:
            return -limit, mean, -1
        return end, mean, 0


def valve_pressure(spool, flow, gp, gq, supply_pressure):
    """Return ``(P12 [Pa], saturated: -1, 0 or +1)`` for XS [m] and motor flow QJ [m^3/s]."""
    p12 = gp * (spool - flow / gq)
    if p12 > supply_pressure:
        return supply_pressure, 1
    if p12 < -supply_pressure:
        return -supply_pressure, -1
    return p12, 0
