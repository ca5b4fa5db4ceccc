"""An example flight-control law: bank and pitch tracking, the rudder coordinating.

Small and readable, not a certified law. It reads only what an inertial unit gives
(an ``Imu``: orientation in ENU/FLU, body rates and specific force in FLU), converts it
to the aerospace angles and FRD rates, and computes three axis deflections [rad] at its
own rate (``LawGains``, docs/flight.md, "The flight-control law"):

- roll: d_a = kp*e_phi + ki*int(e_phi) - kd*p, e_phi = bank reference - bank;
- pitch: d_e = -(kp*e_theta + ki*int(e_theta) - kd*q) (positive elevator: nose down);
- yaw: d_r = k_ay*a_y + k_r*r_w, a_y the FRD lateral specific force (0 when the turn is
  coordinated), r_w the yaw rate through a washout (a yaw damper that lets a steady
  turn's rate be).

The integrals are clamped (anti-windup) and every deflection limited. Each axis
deflection is shared among the actuators of its surface property (``allocation``):
the actuators' commands [rad].
"""

import math
from typing import Sequence

import numpy as np

from .config import FlightConfig
from .frames import aerospace_angles

__all__ = ['allocation', 'FlightLaw', 'LAW_OUTPUTS']

# What ``FlightLaw.update`` keeps of its last update, for records and the summary.
LAW_OUTPUTS = ('bank_ref_rad', 'pitch_ref_rad', 'bank_rad', 'pitch_rad', 'aileron_rad',
               'elevator_rad', 'rudder_rad')


def allocation(config: FlightConfig) -> np.ndarray:
    """Return the (actuators, 3) matrix of commands per roll, pitch and yaw deflection [rad].

    Column k spreads axis k's deflection over the actuators of its property with the
    least-norm split m/|m|^2 (m: the property's row of weight*ratio per actuator), so the
    property moves by the deflection when every actuator follows its command.
    """
    names = config.actuator_names
    index = {name: i for i, name in enumerate(names)}
    matrix = np.zeros((len(names), 3))
    surfaces = {s.prop: s for s in config.surfaces}
    law = config.law
    for k, prop in enumerate((law.roll_axis, law.pitch_axis, law.yaw_axis)):
        row = np.zeros(len(names))
        for name, weight in surfaces[prop].weights:
            row[index[name]] += weight * config.hinge[name].ratio
        matrix[:, k] = row / float(row @ row)
    return matrix


class FlightLaw:
    """The law of ``config.law``, updated every ``1/rate_hz`` s; commands for every actuator."""

    def __init__(self, config: FlightConfig) -> None:
        """Start with zero integrals and washout."""
        self.gains = config.law
        self.period_s = config.law_divider() * config.dt
        self._allocation = allocation(config)
        self._washout = math.exp(-self.period_s / self.gains.yaw_washout_s)
        self.reset()

    def reset(self) -> None:
        """Zero the integrators and the washout filter."""
        self._roll_integral = self._pitch_integral = 0.0
        self._yaw_rate_low = 0.0
        self.outputs = dict.fromkeys(LAW_OUTPUTS, 0.0)
        self.commands = np.zeros(self._allocation.shape[0])

    def update(self, orientation: Sequence[float], angular_velocity: Sequence[float],
               linear_acceleration: Sequence[float], bank_ref_rad: float,
               pitch_ref_rad: float) -> np.ndarray:
        """Return the actuators' commands [rad] from one ``Imu``'s fields and the references.

        ``orientation`` (x, y, z, w) of FLU in ENU; ``angular_velocity`` [rad/s] and
        ``linear_acceleration`` [m/s^2] in FLU.
        """
        g = self.gains
        bank, pitch, _ = aerospace_angles(orientation)
        p, q, r = (angular_velocity[0], -angular_velocity[1], -angular_velocity[2])
        lateral = -linear_acceleration[1]
        limit = g.integral_limit_rad_s
        roll_error = bank_ref_rad - bank
        pitch_error = pitch_ref_rad - pitch
        self._roll_integral = _clamp(self._roll_integral + roll_error * self.period_s, limit)
        self._pitch_integral = _clamp(self._pitch_integral + pitch_error * self.period_s,
                                      limit)
        aileron = _clamp(g.roll_kp * roll_error + g.roll_ki * self._roll_integral
                         - g.roll_kd * p, g.aileron_limit_rad)
        elevator = _clamp(-(g.pitch_kp * pitch_error + g.pitch_ki * self._pitch_integral
                            - g.pitch_kd * q), g.elevator_limit_rad)
        self._yaw_rate_low = self._washout * self._yaw_rate_low + (1.0 - self._washout) * r
        rudder = _clamp(g.yaw_k_ay * lateral + g.yaw_k_r * (r - self._yaw_rate_low),
                        g.rudder_limit_rad)
        self.outputs = dict(zip(LAW_OUTPUTS, (bank_ref_rad, pitch_ref_rad, bank, pitch,
                                              aileron, elevator, rudder)))
        self.commands = self._allocation @ np.array([aileron, elevator, rudder])
        return self.commands


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))
