"""The actuator's linearised closed loop: the reference for the frequency-response checks.

Without friction, saturations and stops the first-order model is linear:

- PID (held over each step): ``Cor = Kp*Err + I + Kd*dErr/dt``, ``I' = Ki*Err``;
- servo valve: ``tau_sv*XS' + XS = GSV*Cor`` with ``tau_sv = KF/(GXF*KFB)``,
  ``GSV = GM/KFB``;
- motor and valve damping: ``Ceq*theta' = Disp*GP*XS``, ``Ceq = CM + (GP/GQ)*Disp^2``.

So the plant from current to angle is ``P(s) = GSV*(Disp*GP/Ceq)/(s*(tau_sv*s + 1))``
and, with the proportional gain alone, the loop gain is
``K = Kp*(GM/KFB)*Disp*GP/Ceq`` [1/s] (24.9 1/s with the defaults) and the closed loop
``K/(tau_sv*s^2 + s + K)``.

The model holds the current over each step and integrates the spool exactly and the
angle from the spool's mean, which is precisely the zero-order-hold discretisation of
``P(s)``; its PID is the sampled ``Kp + Ki*dt/(z - 1) + Kd*(z - 1)/(z*dt)``. The
*sampled* closed loop built from those two (``closed_loop_sampled``) is therefore the
exact transfer function of the model's linear regime from the command samples to the
angle samples. The continuous closed loop with a half-step delay ``exp(-s*dt/2)`` (the
hold's average delay) approximates it (``closed_loop_continuous``, ``hold_delay_s``).

python-control is used for the transfer functions (``c2d``, ``feedback``, the poles,
the frequency responses): it is the field's tool for them and the result can be
inspected and plotted with it.
"""

import control
import numpy as np

from ..model.parameters import EhaParameters

__all__ = ['closed_loop_continuous', 'closed_loop_sampled', 'frequency_response',
           'loop_gain_per_s', 'plant_continuous', 'velocity_gain']


def velocity_gain(params: EhaParameters) -> float:
    """Return ``Disp*GP/Ceq`` [rad/s per m of spool]: the speed per spool opening."""
    return (params.displacement_m3_per_rad * params.pressure_gain_pa_per_m
            / params.equivalent_damping)


def loop_gain_per_s(params: EhaParameters) -> float:
    """Return ``K = Kp*(GM/KFB)*Disp*GP/Ceq`` [1/s], the proportional loop gain."""
    return (params.kp_a_per_rad * params.torque_motor_gain_nm_per_a
            / params.feedback_stiffness_nm_per_m * velocity_gain(params))


def plant_continuous(params: EhaParameters) -> control.TransferFunction:
    """Return ``P(s) = GSV*(Disp*GP/Ceq)/(s*(tau_sv*s + 1))``, current [A] to angle [rad]."""
    gsv = params.torque_motor_gain_nm_per_a / params.feedback_stiffness_nm_per_m
    return control.tf([gsv * velocity_gain(params)], [params.servo_time_constant, 1.0, 0.0])


def _controller_continuous(params):
    if params.ki_a_per_rad_s == 0.0 and params.kd_a_s_per_rad == 0.0:
        return control.tf([params.kp_a_per_rad], [1.0])  # no integrator pole to cancel
    return control.tf([params.kd_a_s_per_rad, params.kp_a_per_rad, params.ki_a_per_rad_s],
                      [1.0, 0.0])


def _controller_sampled(params, dt):
    """``Kp + Ki*dt/(z - 1) + Kd*(z - 1)/(z*dt)`` as one transfer function in z."""
    kp, ki, kd = params.kp_a_per_rad, params.ki_a_per_rad_s, params.kd_a_s_per_rad
    # Over the common denominator z*(z - 1):
    # Kp*z*(z - 1) + Ki*dt*z + (Kd/dt)*(z - 1)^2
    numerator = (kp * np.array([1.0, -1.0, 0.0]) + ki * dt * np.array([0.0, 1.0, 0.0])
                 + kd / dt * np.array([1.0, -2.0, 1.0]))
    return control.tf(numerator, [1.0, -1.0, 0.0], dt)


def closed_loop_continuous(params: EhaParameters) -> control.TransferFunction:
    """Return the continuous closed loop ``theta/Com`` (PID, servo lag, integrating motor)."""
    open_loop = _controller_continuous(params) * plant_continuous(params)
    return control.feedback(open_loop, 1)


def closed_loop_sampled(params: EhaParameters, dt: float) -> control.TransferFunction:
    """Return the sampled closed loop from command samples to angle samples (period dt)."""
    plant = control.c2d(plant_continuous(params), dt, 'zoh')
    open_loop = _controller_sampled(params, dt) * plant
    return control.feedback(open_loop, 1)


def hold_delay_s(dt: float) -> float:
    """Return ``dt/2`` [s]: the mean delay of holding the current over a step."""
    return 0.5 * dt


def frequency_response(system: control.TransferFunction, frequencies_hz: np.ndarray,
                       delay_s: float = 0.0) -> np.ndarray:
    """Return the complex response of ``system`` at ``frequencies_hz`` times ``exp(-jw*delay)``."""
    w = 2.0 * np.pi * np.asarray(frequencies_hz, dtype=float)
    response = control.frequency_response(system, w)
    values = np.asarray(response.complex).reshape(-1)
    return values * np.exp(-1j * w * delay_s)
