"""N first-order actuators stepped at once with numpy, for parameter sweeps and fleets.

``FirstOrderFleet`` runs the same equations, in the same floating-point order, as
``FirstOrderModel``, so actuator i of a fleet gives bit-identically the numbers a scalar
model with actuator i's parameters and inputs gives. State and outputs are arrays of
shape (N,) named as the fields of ``ActuatorState``.
"""

import math

import numpy as np

from .model import COMMAND_LIMIT_RAD, InputError, LOAD_LIMIT_NM
from .parameters import EhaParameters, PARAMETER_INFO

__all__ = ['FirstOrderFleet']


class FirstOrderFleet:
    """``n`` first-order EHAs sharing one ``dt`` [s]; parameters shared or per actuator.

    ``params`` is one ``EhaParameters`` for all, or a sequence of ``n`` of them (a
    sweep). ``step(commands_rad, loads_nm)`` takes scalars or arrays of shape (n,).
    """

    name = 'first_order'

    def __init__(self, params=None, n=None, dt=1.0e-3):
        """Create ``n`` actuators at rest at angle 0."""
        if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
            raise ValueError(f'dt: must be in (0, 1] s (got {dt!r})')
        self.dt = float(dt)
        params = EhaParameters() if params is None else params
        if isinstance(params, EhaParameters):
            if n is None or n < 1:
                raise ValueError(f'n: must be >= 1 with one shared parameter set (got {n!r})')
            self.n = int(n)
            self._p = {name: getattr(params, name) for name in PARAMETER_INFO}
            derived = [params]
        else:
            derived = list(params)
            if not derived or not all(isinstance(p, EhaParameters) for p in derived):
                raise TypeError('params: must be EhaParameters or a sequence of them')
            if n is not None and n != len(derived):
                raise ValueError(f'n: {n} does not match {len(derived)} parameter sets')
            self.n = len(derived)
            self._p = {name: np.array([getattr(p, name) for p in derived])
                       for name in PARAMETER_INFO}
        self._configure(derived)
        self.reset()

    def _configure(self, param_sets):
        # Derived constants computed per set with the scalar model's own expressions
        # (math.exp included), so that they are bit-identical to it.
        def derived(expression):
            values = [expression(p) for p in param_sets]
            return values[0] if len(values) == 1 else np.array(values)
        self._ceq = derived(lambda p: p.equivalent_damping)
        self._tau = derived(lambda p: p.servo_time_constant)
        self._gain = derived(
            lambda p: p.torque_motor_gain_nm_per_a / p.feedback_stiffness_nm_per_m)
        self._band = derived(lambda p: p.flapper_stiffness_nm_per_m * p.flapper_max_m
                             / p.feedback_stiffness_nm_per_m)
        self._rate = derived(lambda p: p.spool_rate_gain_per_s * p.flapper_max_m)
        self._decay = derived(lambda p: math.exp(-self.dt / p.servo_time_constant))
        self._mean_decay = derived(lambda p: p.servo_time_constant / self.dt * (
            1.0 - math.exp(-self.dt / p.servo_time_constant)))
        self._has_kd = bool(np.any(self._p['kd_a_s_per_rad']))

    def reset(self):
        """Put every actuator at rest at angle 0 and zero the step count."""
        zeros = np.zeros(self.n)
        self.angle = zeros.copy()
        self.velocity = zeros.copy()
        self.spool_position = zeros.copy()
        self.integral = zeros.copy()
        self.error = None
        self.current = zeros.copy()
        self.pressure = zeros.copy()
        self.motor_torque = zeros.copy()
        self.friction_torque = zeros.copy()
        self.stuck = np.ones(self.n, dtype=bool)
        self.aiding = np.zeros(self.n, dtype=bool)
        self.current_saturated = np.zeros(self.n, dtype=np.int8)
        self.spool_on_stop = np.zeros(self.n, dtype=np.int8)
        self.pressure_saturated = np.zeros(self.n, dtype=np.int8)
        self.end_stop = np.zeros(self.n, dtype=np.int8)
        self.steps = 0

    @property
    def time_s(self):
        """Model time [s] since ``reset``."""
        return self.steps * self.dt

    def step(self, commands_rad, loads_nm):
        """Advance every actuator one ``dt`` with commands Com [rad] and loads TLD [N*m]."""
        command = np.broadcast_to(np.asarray(commands_rad, dtype=float), (self.n,))
        load = np.broadcast_to(np.asarray(loads_nm, dtype=float), (self.n,))
        if not (np.isfinite(command).all() and np.isfinite(load).all()):
            raise InputError('commands and loads: must be finite')
        command = np.clip(command, -COMMAND_LIMIT_RAD, COMMAND_LIMIT_RAD)
        load = np.clip(load, -LOAD_LIMIT_NM, LOAD_LIMIT_NM)
        p = self._p
        dt = self.dt

        # PID (pid.pid_current).
        error = command - self.angle
        corm = p['current_max_a']
        unsaturated = p['kp_a_per_rad'] * error + self.integral
        if self._has_kd and self.error is not None:
            unsaturated = unsaturated + p['kd_a_s_per_rad'] * (error - self.error) / dt
        current_saturated = (unsaturated > corm).astype(np.int8) - (unsaturated < -corm)
        current = np.minimum(np.maximum(unsaturated, -corm), corm)
        integrated = np.minimum(np.maximum(
            self.integral + p['ki_a_per_rad_s'] * error * dt, -corm), corm)
        integral = np.where(current_saturated * error <= 0.0, integrated, self.integral)

        spool_end, spool, spool_on_stop = self._spool_step(self.spool_position, current)

        # Friction case and speed (first_order.FirstOrderModel._advance).
        disp = p['displacement_m3_per_rad']
        gp = p['pressure_gain_pa_per_m']
        gq = p['flow_gain_m2_per_s']
        psr = p['supply_pressure_pa']
        memory = self.velocity
        standstill = memory == 0.0
        pressure_still = np.minimum(np.maximum(gp * (spool - 0.0 / gq), -psr), psr)
        active = disp * pressure_still - load
        direction_still = np.sign(active)
        static, aiding_still = self._friction_level(
            direction_still, p['static_friction_nm'], load)
        stuck = standstill & (np.abs(active) <= static)
        direction_moving = np.where(memory > 0.0, 1.0, -1.0)
        dynamic, aiding_moving = self._friction_level(
            direction_moving, p['dynamic_friction_nm'], load)
        friction = np.where(standstill, np.where(stuck, active, static * direction_still),
                            dynamic * direction_moving)
        aiding = np.where(standstill, aiding_still, aiding_moving)

        velocity = (disp * gp * spool - friction - load) / self._ceq
        p12 = gp * (spool - disp * velocity / gq)
        pressure_saturated = (p12 > psr).astype(np.int8) - (p12 < -psr)
        pressure = np.minimum(np.maximum(p12, -psr), psr)
        velocity = np.where(pressure_saturated != 0,
                            (disp * pressure - friction - load) / p['motor_damping_nm_s_per_rad'],
                            velocity)
        at_rest = stuck | (~standstill & (velocity * memory < 0.0))
        velocity = np.where(at_rest, 0.0, velocity)
        pressure = np.where(at_rest, pressure_still, pressure)
        still_saturated = (pressure_still >= psr).astype(np.int8) - (pressure_still <= -psr)
        pressure_saturated = np.where(at_rest, still_saturated, pressure_saturated)

        # End stops (end_stops.apply_end_stops).
        limit = p['travel_limit_rad']
        angle = self.angle + dt * velocity
        upper = angle >= limit
        lower = angle <= -limit
        velocity = np.where((upper & (velocity > 0.0)) | (lower & (velocity < 0.0)),
                            0.0, velocity)
        angle = np.minimum(np.maximum(angle, -limit), limit)

        self.angle = angle
        self.velocity = velocity
        self.spool_position = spool_end
        self.integral = integral
        self.error = error
        self.current = current
        self.pressure = pressure
        self.motor_torque = disp * pressure
        self.friction_torque = friction
        self.stuck = stuck
        self.aiding = aiding
        self.current_saturated = current_saturated
        self.spool_on_stop = spool_on_stop
        self.pressure_saturated = pressure_saturated
        self.end_stop = upper.astype(np.int8) - lower
        self.steps += 1

    def _friction_level(self, direction, base_level, load):
        """Vectorised ``friction.friction_level``: ``(FR(d, T0), aiding)``."""
        p = self._p
        opposing = load * direction > 0.0
        magnitude = np.abs(load)
        level = np.where(opposing,
                         base_level + (1.0 / p['opposing_efficiency'] - 1.0) * magnitude,
                         base_level + (1.0 - p['aiding_efficiency']) * magnitude)
        return level, load * direction < 0.0

    def _spool_step(self, spool, current):
        """Vectorised ``servo_valve.SpoolDynamics.step``: ``(end, mean, on_stop)``."""
        dt = self.dt
        target = self._gain * current
        offset = spool - target
        band = self._band
        rate = self._rate
        in_band = (-band <= offset) & (offset <= band)
        end = target + offset * self._decay
        mean = target + offset * self._mean_decay
        if not in_band.all():
            direction = np.where(offset > 0.0, 1.0, -1.0)
            linear_time = (np.abs(offset) - band) / rate
            linear = ~in_band & (linear_time >= dt)
            end = np.where(linear, spool - direction * rate * dt, end)
            mean = np.where(linear, spool - direction * rate * 0.5 * dt, mean)
            mixed = np.flatnonzero(~in_band & ~linear)
            if mixed.size:
                self._mixed_spool_step(mixed, spool, target, direction, linear_time, end, mean)
        limit = self._p['spool_max_m']
        mean = np.minimum(np.maximum(mean, -limit), limit)
        on_stop = (end >= limit).astype(np.int8) - (end <= -limit)
        end = np.minimum(np.maximum(end, -limit), limit)
        return end, mean, on_stop

    def _mixed_spool_step(self, index, spool, target, direction, linear_time, end, mean):
        """Fill ``end`` and ``mean`` where the flapper leaves its stop within the step.

        These few actuators use ``math.exp`` element by element, as the scalar model
        does: numpy's exp may differ from it in the last bit.
        """
        def pick(value):
            return value[index] if np.ndim(value) else np.full(index.size, value)
        dt = self.dt
        band, rate, tau = pick(self._band), pick(self._rate), pick(self._tau)
        d, x0, xt, t1 = direction[index], spool[index], target[index], linear_time[index]
        rest = dt - t1
        decay = np.array([math.exp(v) for v in (-rest / tau).tolist()])
        end[index] = xt + d * band * decay
        mean[index] = (t1 * (x0 - d * 0.5 * rate * t1)
                       + rest * xt + d * band * tau * (1.0 - decay)) / dt
