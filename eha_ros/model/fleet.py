"""N first-order actuators stepped at once with numpy, for parameter sweeps and fleets.

``FirstOrderFleet`` runs the same equations, in the same floating-point order, as
``FirstOrderModel``, so actuator i of a fleet gives bit-identically the numbers a scalar
model with actuator i's parameters and inputs gives. State and outputs are arrays of
shape (N,) named as the fields of ``ActuatorState``; like the scalar model's state, each
step updates them in place (copy one to keep a step's values).

For speed at large N a step computes into arrays allocated once per fleet (numpy
``out=``), and the branches few actuators take (flapper on its stop, frozen integrator,
pressure saturated, must stop, end stops) are computed only for the actuators taking them.
"""

import math

import numpy as np

from .actuator import COMMAND_LIMIT_RAD, InputError, LOAD_LIMIT_NM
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
        self._allocate()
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
        p = self._p
        # Products and negated limits the scalar blocks form each step, formed once.
        self._disp_gp = p['displacement_m3_per_rad'] * p['pressure_gain_pa_per_m']
        self._opposing_gain = 1.0 / p['opposing_efficiency'] - 1.0  # 1/EtOJ - 1
        self._aiding_gain = 1.0 - p['aiding_efficiency']  # 1 - EtAJ
        self._lower = {name: -p[name] for name in (
            'current_max_a', 'spool_max_m', 'supply_pressure_pa', 'travel_limit_rad')}

    def _allocate(self):
        """Allocate the state, output and work arrays, each of shape (n,)."""
        n = self.n

        def floats():
            return np.zeros(n)

        def flags():
            return np.zeros(n, dtype=np.int8)

        self.angle, self.velocity, self.spool_position, self.integral = (
            floats(), floats(), floats(), floats())
        self._error = floats()  # published as ``error`` from the first step on
        self.current, self.pressure, self.motor_torque, self.friction_torque = (
            floats(), floats(), floats(), floats())
        self.stuck = np.zeros(n, dtype=bool)
        self.aiding = np.zeros(n, dtype=bool)
        self.current_saturated, self.spool_on_stop = flags(), flags()
        self.pressure_saturated, self.end_stop = flags(), flags()
        # Work arrays: clipped inputs, then scratch reused block by block.
        self._command, self._load = floats(), floats()
        self._spool_mean = floats()
        self._scratch = [floats() for _ in range(6)]
        self._masks = [np.zeros(n, dtype=bool) for _ in range(4)]

    def reset(self):
        """Put every actuator at rest at angle 0 and zero the step count."""
        for array in (self.angle, self.velocity, self.spool_position, self.integral,
                      self.current, self.pressure, self.motor_torque, self.friction_torque,
                      self.aiding, self.current_saturated, self.spool_on_stop,
                      self.pressure_saturated, self.end_stop):
            array.fill(0)
        self.stuck.fill(True)
        self.error = None
        self.steps = 0

    @property
    def time_s(self):
        """Model time [s] since ``reset``."""
        return self.steps * self.dt

    def step(self, commands_rad, loads_nm):
        """Advance every actuator one ``dt`` with commands Com [rad] and loads TLD [N*m]."""
        command, load = self._clipped_inputs(commands_rad, loads_nm)
        self._pid_current(command)
        spool = self._spool_step(self.current)
        self._speed(spool, load)
        self._end_stops()
        np.multiply(self._p['displacement_m3_per_rad'], self.pressure, out=self.motor_torque)
        self.steps += 1

    def _clipped_inputs(self, commands_rad, loads_nm):
        """Check Com [rad] and TLD [N*m] and clip them to the model's limits."""
        shape = (self.n,)
        commands = np.asarray(commands_rad, dtype=float)
        loads = np.asarray(loads_nm, dtype=float)
        np.broadcast_to(commands, shape)  # raises ValueError on a wrong shape
        np.broadcast_to(loads, shape)
        if not (np.isfinite(commands).all() and np.isfinite(loads).all()):
            raise InputError('commands and loads: must be finite')
        np.clip(commands, -COMMAND_LIMIT_RAD, COMMAND_LIMIT_RAD, out=self._command)
        np.clip(loads, -LOAD_LIMIT_NM, LOAD_LIMIT_NM, out=self._load)
        return self._command, self._load

    def _pid_current(self, command):
        """Vectorised ``pid.pid_current``: set ``current``, ``integral``, ``error``."""
        p = self._p
        dt = self.dt
        corm, lower = p['current_max_a'], self._lower['current_max_a']
        unsaturated, increment, derivative = self._scratch[:3]
        frozen = self._masks[0]
        if self._has_kd and self.error is not None:
            # Kd*(Err - Err_prev)/dt, formed while Err_prev is still at hand.
            np.subtract(command, self.angle, out=derivative)
            derivative -= self.error
            np.multiply(p['kd_a_s_per_rad'], derivative, out=derivative)
            derivative /= dt
        error = np.subtract(command, self.angle, out=self._error)
        np.multiply(p['kp_a_per_rad'], error, out=unsaturated)
        unsaturated += self.integral
        if self._has_kd and self.error is not None:
            unsaturated += derivative
        self.error = error
        saturated = self.current_saturated
        np.subtract(unsaturated > corm, unsaturated < lower, out=saturated, dtype=np.int8)
        np.clip(unsaturated, lower, corm, out=self.current)
        # Conditional integration: I is frozen where the saturation and Err agree in sign.
        np.multiply(saturated, error, out=increment)
        np.greater(increment, 0.0, out=frozen)
        held = self.integral[frozen] if frozen.any() else None
        np.multiply(p['ki_a_per_rad_s'], error, out=increment)
        increment *= dt
        self.integral += increment
        np.clip(self.integral, lower, corm, out=self.integral)
        if held is not None:
            self.integral[frozen] = held

    def _spool_step(self, current):
        """Vectorised ``servo_valve.SpoolDynamics.step``; return XS's mean over the step.

        ``spool_position`` becomes XS at the step's end and ``spool_on_stop`` is set.
        """
        spool = self.spool_position
        target, offset = self._scratch[:2]
        mean = self._spool_mean
        off_band = self._masks[0]
        np.multiply(self._gain, current, out=target)
        np.subtract(spool, target, out=offset)
        np.abs(offset, out=mean)
        np.greater(mean, self._band, out=off_band)
        # Flapper on its stop at the step's start: the few actuators beyond the band.
        on_flapper_stop = np.flatnonzero(off_band) if off_band.any() else None
        if on_flapper_stop is not None:
            ends, means = self._flapper_stop_step(on_flapper_stop, spool, target, offset)
        np.multiply(offset, self._mean_decay, out=mean)
        mean += target
        np.multiply(offset, self._decay, out=spool)
        spool += target
        if on_flapper_stop is not None:
            spool[on_flapper_stop] = ends
            mean[on_flapper_stop] = means
        upper, lower = self._p['spool_max_m'], self._lower['spool_max_m']
        np.clip(mean, lower, upper, out=mean)
        np.subtract(spool >= upper, spool <= lower, out=self.spool_on_stop, dtype=np.int8)
        np.clip(spool, lower, upper, out=spool)
        return mean

    def _flapper_stop_step(self, index, spool, target, offset):
        """Return XS at the end and mean XS [m] for actuators whose flapper is on its stop.

        The spool moves at the rate GXF*XFM until the flapper leaves its stop, then
        exponentially; where that happens within the step, ``math.exp`` is used element
        by element, as the scalar model does (numpy's exp may differ in the last bit).
        """
        dt = self.dt
        band, rate, tau = (_pick(value, index) for value in (self._band, self._rate, self._tau))
        x0, xt, shift = spool[index], target[index], offset[index]
        d = np.where(shift > 0.0, 1.0, -1.0)
        linear_time = (np.abs(shift) - band) / rate
        end = x0 - d * rate * dt
        mean = x0 - d * rate * 0.5 * dt
        mixed = np.flatnonzero(linear_time < dt)
        if mixed.size:
            d, x0, xt, t1 = d[mixed], x0[mixed], xt[mixed], linear_time[mixed]
            band, rate, tau = (_pick(value, mixed) for value in (band, rate, tau))
            rest = dt - t1
            decay = np.array([math.exp(v) for v in (-rest / tau).tolist()])
            end[mixed] = xt + d * band * decay
            mean[mixed] = (t1 * (x0 - d * 0.5 * rate * t1)
                           + rest * xt + d * band * tau * (1.0 - decay)) / dt
        return end, mean

    def _speed(self, spool, load):
        """Friction case and speed (``first_order.FirstOrderModel._advance``).

        ``spool`` is XS's mean over the step. Sets ``velocity`` (omega; it held the
        memory omega_m), ``pressure``, ``pressure_saturated``, ``friction_torque``,
        ``stuck`` and ``aiding``.
        """
        p = self._p
        memory = self.velocity
        pressure_still, active, direction, level, term, velocity = self._scratch
        standstill, positive, negative, mask = self._masks
        friction, stuck = self.friction_torque, self.stuck

        # T0act = Disp*sat(GP*XS, +-PSR) - TLD, the active torque at standstill.
        np.equal(memory, 0.0, out=standstill)
        np.multiply(p['pressure_gain_pa_per_m'], spool, out=pressure_still)
        np.clip(pressure_still, self._lower['supply_pressure_pa'], p['supply_pressure_pa'],
                out=pressure_still)
        np.multiply(p['displacement_m3_per_rad'], pressure_still, out=active)
        active -= load
        # d = sign(omega_m) when moving, sign(T0act) at standstill (impending motion).
        np.greater(active, 0.0, out=positive)
        positive &= standstill
        positive |= np.greater(memory, 0.0, out=mask)
        np.less(active, 0.0, out=negative)
        negative &= standstill
        negative |= np.less(memory, 0.0, out=mask)
        np.subtract(positive, negative, out=direction, dtype=float)

        # FR(d, T0) = T0 + (1/EtOJ - 1)*|TLD| where TLD*d > 0 (opposing load), else
        # T0 + (1 - EtAJ)*|TLD|; T0 = TFRd0 when moving, TFRs0 at standstill.
        np.multiply(load, direction, out=term)
        np.less(term, 0.0, out=self.aiding)
        opposing = np.flatnonzero(np.greater(term, 0.0, out=mask))
        magnitude = np.abs(load, out=term)
        opposing_share = _pick(self._opposing_gain, opposing) * magnitude[opposing]
        np.multiply(self._aiding_gain, magnitude, out=term)
        term[opposing] = opposing_share
        np.add(p['dynamic_friction_nm'], term, out=level)
        np.multiply(level, direction, out=friction)  # keeps moving: TFR = FR(d, TFRd0)*d
        np.add(p['static_friction_nm'], term, out=level)
        np.abs(active, out=term)
        np.less_equal(term, level, out=stuck)
        stuck &= standstill  # |T0act| <= Ts: stays stuck
        still = np.flatnonzero(standstill)
        friction[still] = level[still] * direction[still]  # breaks away: TFR = Ts*s
        held = np.flatnonzero(stuck)
        friction[held] = active[held]  # stuck: TFR = T0act

        # omega = (Disp*GP*XS - TFR - TLD)/Ceq, or (Disp*P12 - TFR - TLD)/CM where P12
        # saturates.
        np.multiply(self._disp_gp, spool, out=velocity)
        velocity -= friction
        velocity -= load
        velocity /= self._ceq
        self._valve_pressure(spool, velocity)
        saturated = np.flatnonzero(self.pressure_saturated)
        if saturated.size:
            velocity[saturated] = (
                (_pick(p['displacement_m3_per_rad'], saturated) * self.pressure[saturated]
                 - friction[saturated] - load[saturated])
                / _pick(p['motor_damping_nm_s_per_rad'], saturated))

        # At rest (omega = 0, P12 at zero flow): stuck, or must stop as omega would
        # change sign against omega_m.
        at_rest = np.less(np.multiply(velocity, memory, out=term), 0.0, out=mask)
        at_rest &= np.logical_not(standstill, out=positive)
        at_rest |= stuck
        np.copyto(memory, velocity)
        if at_rest.any():
            rest = np.flatnonzero(at_rest)
            memory[rest] = 0.0
            p12 = _pick(p['pressure_gain_pa_per_m'], rest) * spool[rest]
            supply = _pick(p['supply_pressure_pa'], rest)
            self.pressure_saturated[rest] = (p12 > supply).astype(np.int8) - (p12 < -supply)
            self.pressure[rest] = pressure_still[rest]

    def _valve_pressure(self, spool, velocity):
        """Vectorised ``servo_valve.valve_pressure`` at flow QJ = Disp*omega.

        Sets ``pressure`` P12 [Pa] and ``pressure_saturated``.
        """
        p = self._p
        psr, psr_lower = p['supply_pressure_pa'], self._lower['supply_pressure_pa']
        pressure = self.pressure
        np.multiply(p['displacement_m3_per_rad'], velocity, out=pressure)
        pressure /= p['flow_gain_m2_per_s']
        np.subtract(spool, pressure, out=pressure)
        pressure *= p['pressure_gain_pa_per_m']
        np.subtract(pressure > psr, pressure < psr_lower, out=self.pressure_saturated,
                    dtype=np.int8)
        np.clip(pressure, psr_lower, psr, out=pressure)

    def _end_stops(self):
        """Vectorised ``end_stops.apply_end_stops`` on theta + dt*omega."""
        limit, lower = self._p['travel_limit_rad'], self._lower['travel_limit_rad']
        angle, velocity = self.angle, self.velocity
        step = self._scratch[0]
        np.multiply(self.dt, velocity, out=step)
        angle += step
        np.subtract(angle >= limit, angle <= lower, out=self.end_stop, dtype=np.int8)
        if self.end_stop.any():
            into_stop = ((self.end_stop > 0) & (velocity > 0.0)) | (
                (self.end_stop < 0) & (velocity < 0.0))
            velocity[into_stop] = 0.0
            np.clip(angle, lower, limit, out=angle)


def _pick(value, index):
    """Return ``value[index]`` for a per-actuator array, ``value`` for a shared scalar."""
    return value[index] if np.ndim(value) else value
