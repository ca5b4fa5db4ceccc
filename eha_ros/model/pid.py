"""PID position controller with current saturation and conditional-integration anti-windup.

Block 1 of the EHA model: ``Err = Com - theta``,
``Cor = sat(Kp*Err + I + Kd*dErr/dt + Cb, +-CorM)`` [A], ``I' = Ki*Err``, with Cb the
current a fault adds before the saturation (valve null bias, a liquid OFC), 0 healthy.
"""

from ._jit import njit

__all__ = ['pid_current']


@njit
def pid_current(error: float, previous_error: float, integral: float, dt: float, kp: float,
                ki: float, kd: float, current_max: float, offset: float = 0.0) -> tuple:
    """Return ``(Cor [A], I after the step [A], saturated: -1, 0 or +1)``.

    ``error`` and ``previous_error`` are Err [rad] now and one step ago, ``integral`` is
    the integrator state I [A], ``dt`` the step [s], ``offset`` Cb [A]. The integrator
    is frozen while the output is saturated and the error drives it further into
    saturation, and is kept within +-CorM, so it never winds up.
    """
    unsaturated = kp * error + integral
    if kd:
        unsaturated += kd * (error - previous_error) / dt
    if offset != 0.0:
        unsaturated += offset
    if unsaturated > current_max:
        current, saturated = current_max, 1
    elif unsaturated < -current_max:
        current, saturated = -current_max, -1
    else:
        current, saturated = unsaturated, 0
    if saturated * error <= 0.0:  # not saturated, or the error unwinds the saturation
        integral += ki * error * dt
        if integral > current_max:
            integral = current_max
        elif integral < -current_max:
            integral = -current_max
    return current, integral, saturated
