"""Degraded first-order EHA model (Dalla Vedova et al.): inertia neglected.

With J = 0 the torque balance is algebraic, ``Ceq*omega = Disp*GP*XS - TFR - TLD`` with
the valve damping folded into ``Ceq = CM + (GP/GQ)*Disp^2`` (eqs. 3-4). The states are
theta, XS and the PID integrator. A memory of the previous step's speed omega_m (the
paper's Memory block) selects the friction case and breaks the algebraic loop::

    T0act = Disp*sat(GP*XS, +-PSR) - TLD          # active torque at standstill
    if omega_m == 0:
        s = sign(T0act); Ts = FR(s, TFRs0)
        if |T0act| <= Ts: omega = 0, TFR = T0act   # stays stuck
        else: TFR = Ts*s                            # breaks away
    else: TFR = FR(sign omega_m, TFRd0)*sign omega_m
    omega = (Disp*GP*XS - TFR - TLD)/Ceq
    if |GP*(XS - Disp*omega/GQ)| > PSR:             # pressure saturated: exact branch
        omega = (Disp*(+-PSR) - TFR - TLD)/CM
    if omega_m != 0 and omega*omega_m < 0: omega = 0  # must stop

Each step: the PID on theta_k gives Cor, held over the step; the spool moves exactly
(``SpoolDynamics``); the speed omega comes from the spool's mean over the step, so it is
the step's mean speed, and ``theta_k+1 = theta_k + dt*omega``; then the end stops. The
reported spool position is the one at the step's end; speed, pressure and torques are
the step's.
"""

from .actuator import ActuatorModel
from .end_stops import apply_end_stops
from .friction import friction_level
from .pid import pid_current
from .servo_valve import flapper_position, SpoolDynamics, valve_pressure

__all__ = ['FirstOrderModel']


class FirstOrderModel(ActuatorModel):
    """The degraded first-order model; ``velocity`` is algebraic (no inertia)."""

    name = 'first_order'

    def _configure(self, p):
        self._ceq = p.equivalent_damping
        self._spool = SpoolDynamics(p, self.dt)

    def _advance(self, command, load):
        p = self._params
        s = self.state
        dt = self.dt
        error = command - s.angle
        current, integral, current_saturated = pid_current(
            error, error if s.error is None else s.error, s.integral, dt,
            p.kp_a_per_rad, p.ki_a_per_rad_s, p.kd_a_s_per_rad, p.current_max_a)
        flapper = flapper_position(
            current, s.spool_position, p.torque_motor_gain_nm_per_a,
            p.flapper_stiffness_nm_per_m, p.feedback_stiffness_nm_per_m, p.flapper_max_m)
        spool_end, spool, spool_on_stop = self._spool.step(s.spool_position, current)

        disp = p.displacement_m3_per_rad
        gp = p.pressure_gain_pa_per_m
        gq = p.flow_gain_m2_per_s
        psr = p.supply_pressure_pa
        eto = p.opposing_efficiency
        eta = p.aiding_efficiency
        memory = s.velocity
        stuck = False
        if memory == 0.0:
            pressure, pressure_saturated = valve_pressure(spool, 0.0, gp, gq, psr)
            active = disp * pressure - load
            direction = 1.0 if active > 0.0 else -1.0 if active < 0.0 else 0.0
            static, aiding = friction_level(direction, p.static_friction_nm, load, eto, eta)
            if abs(active) <= static:
                stuck = True
                velocity = 0.0
                friction = active
            else:
                friction = static * direction
        else:
            direction = 1.0 if memory > 0.0 else -1.0
            dynamic, aiding = friction_level(direction, p.dynamic_friction_nm, load, eto, eta)
            friction = dynamic * direction
        if not stuck:
            velocity = (disp * gp * spool - friction - load) / self._ceq
            pressure, pressure_saturated = valve_pressure(spool, disp * velocity, gp, gq, psr)
            if pressure_saturated:
                velocity = (disp * pressure - friction - load) / p.motor_damping_nm_s_per_rad
            if memory != 0.0 and velocity * memory < 0.0:
                velocity = 0.0
                pressure, pressure_saturated = valve_pressure(spool, 0.0, gp, gq, psr)
        angle, velocity, end_stop = apply_end_stops(
            s.angle + dt * velocity, velocity, p.travel_limit_rad)

        self._commit(
            angle=angle, velocity=velocity, spool_position=spool_end, integral=integral,
            error=error, current=current, flapper_position=flapper, pressure=pressure,
            friction_torque=friction, stuck=stuck, aiding=aiding,
            current_saturated=current_saturated, spool_on_stop=spool_on_stop,
            pressure_saturated=pressure_saturated, end_stop=end_stop)
