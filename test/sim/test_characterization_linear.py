"""Fidelity of the frequency response: measured sine dwell = the linearised closed loop.

The reference is derived here from the parameters, independently of the package's
``characterization_linear`` (which is checked against it too): the loop gain
``K = Kp*(GM/KFB)*Disp*GP/Ceq``, the servo valve's ``tau_sv = KF/(GXF*KFB)``, the
closed-loop poles of ``tau_sv*s^2 + s + K``, and the exact sampled loop of the model's
held-current step written as a state-space recursion.

The check runs with friction set to zero (TFRs0 = TFRd0 = 0) at 1 deg: with the default
friction the Coulomb torque TFRd0 = 1 N*m is worth a speed TFRd0/Ceq = 0.036 rad/s,
a third of the 1 deg, 1 Hz peak speed, so no amplitude below the rate limit is free of
it at low frequency (measured at 1 deg: +3 % gain and -5 deg phase at 0.1 Hz); at 1 deg
the current (4.4 % of CorM) and the speed (at most 1.9 % of the slew rate at 10 Hz)
stay far from their limits, so the loop is linear.
"""

import cmath
import math

from eha_ros import preset
from eha_ros.sim.characterization import run_sequence, Sequence
from eha_ros.sim.characterization_linear import (closed_loop_continuous, closed_loop_sampled,
                                                 frequency_response, hold_delay_s,
                                                 loop_gain_per_s)
from eha_ros.sim.characterization_target import ModelTarget
import numpy as np
import pytest

DT = 1.0e-3
FREQUENCIES = (0.1, 0.3, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0)


def _derived(p):
    """K [1/s], tau_sv [s], Kv [rad/s/m], GSV [m/A] from the raw parameter fields."""
    ceq = p.motor_damping_nm_s_per_rad + (p.pressure_gain_pa_per_m / p.flow_gain_m2_per_s
                                          * p.displacement_m3_per_rad ** 2)
    kv = p.displacement_m3_per_rad * p.pressure_gain_pa_per_m / ceq
    gsv = p.torque_motor_gain_nm_per_a / p.feedback_stiffness_nm_per_m
    tau = p.flapper_stiffness_nm_per_m / (p.spool_rate_gain_per_s
                                          * p.feedback_stiffness_nm_per_m)
    return p.kp_a_per_rad * gsv * kv, tau, kv, gsv


def _sampled_loop_response(p, dt, frequency_hz):
    """theta/Com of the sampled loop at z = exp(j*w*dt), from its state recursion.

    State x = (theta, XS, I); per step, with the current Cor = Kp*(Com - theta) + I held:
    XS' = a*XS + (1 - a)*GSV*Cor, theta' = theta + dt*Kv*XSbar with the spool's mean
    XSbar = GSV*Cor + (XS - GSV*Cor)*(tau/dt)*(1 - a), I' = I + Ki*dt*(Com - theta),
    a = exp(-dt/tau): the exact solution of tau*XS' + XS = GSV*Cor over the step.
    """
    _, tau, kv, gsv = _derived(p)
    kp, ki = p.kp_a_per_rad, p.ki_a_per_rad_s
    a = math.exp(-dt / tau)
    m = tau / dt * (1.0 - a)
    # d(XSbar)/d(Cor) and d(XSbar)/d(XS)
    bar_cor, bar_xs = gsv * (1.0 - m), m
    big_a = np.array([
        [1.0 - dt * kv * bar_cor * kp, dt * kv * bar_xs, dt * kv * bar_cor],
        [-(1.0 - a) * gsv * kp, a, (1.0 - a) * gsv],
        [-ki * dt, 0.0, 1.0]])
    big_b = np.array([dt * kv * bar_cor * kp, (1.0 - a) * gsv * kp, ki * dt])
    z = cmath.exp(1j * 2.0 * math.pi * frequency_hz * dt)
    x = np.linalg.solve(z * np.eye(3) - big_a, big_b)
    return complex(x[0])


def test_loop_gain_servo_time_constant_and_poles_at_the_defaults():
    p = preset('reversible')
    k, tau, _, _ = _derived(p)
    assert k == pytest.approx(24.9, abs=0.05)
    assert tau == pytest.approx(4.0e-3, rel=1e-3)
    assert loop_gain_per_s(p) == pytest.approx(k, rel=1e-12)
    # tau*s^2 + s + K = 0
    root = math.sqrt(1.0 - 4.0 * tau * k)
    poles = sorted([(-1.0 - root) / (2.0 * tau), (-1.0 + root) / (2.0 * tau)])
    assert poles[0] == pytest.approx(-222.0, abs=0.5)
    assert poles[1] == pytest.approx(-28.06, abs=0.05)
    package = sorted(closed_loop_continuous(p.replace(ki_a_per_rad_s=0.0)).poles().real)
    assert package == pytest.approx(poles, rel=1e-9)


def test_package_sampled_loop_equals_the_state_recursion_and_the_delayed_continuous_one():
    p = preset('reversible')
    sampled = frequency_response(closed_loop_sampled(p, DT), FREQUENCIES)
    continuous = frequency_response(closed_loop_continuous(p), FREQUENCIES, hold_delay_s(DT))
    for f, s, c in zip(FREQUENCIES, sampled, continuous):
        reference = _sampled_loop_response(p, DT, f)
        assert abs(s - reference) < 1e-9, f
        # The continuous loop with the half-step hold delay: close, not exact.
        assert abs(c) == pytest.approx(abs(reference), rel=0.02), f
        assert math.degrees(abs(cmath.phase(c / reference))) < 2.0, f


def test_measured_response_equals_the_sampled_loop_within_2_percent_and_2_deg():
    p = preset('reversible', static_friction_nm=0.0, dynamic_friction_nm=0.0)
    sequence = Sequence(procedures=('frequency',), amplitudes_deg=(1.0,),
                        frequencies_hz=FREQUENCIES)
    results = run_sequence(ModelTarget('first_order', p, DT), sequence)
    curve = results.frequency[1.0]
    for f, gain, phase in zip(curve['frequencies_hz'], curve['gain'], curve['phase_deg']):
        reference = _sampled_loop_response(p, DT, f)
        assert gain == pytest.approx(abs(reference), rel=0.02), f
        assert phase == pytest.approx(math.degrees(cmath.phase(reference)), abs=2.0), f
