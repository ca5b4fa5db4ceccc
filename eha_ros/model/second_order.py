"""Full second-order EHA model, the reference: ``J*omega' = T12 - CM*omega - TFR - TLD``.

Borello's four-case friction algorithm each (sub-)step h::

    Tact = T12 - CM*omega - TLD                # active torque, friction excluded
    if omega == 0:
        s = sign(Tact); Ts = FR(s, TFRs0)
        if |Tact| <= Ts: TFR = Tact             # stays stuck, acceleration exactly 0
        else: TFR = Ts*s                        # breaks away
    else: TFR = FR(sign omega, TFRd0)*sign omega  # keeps moving
    omega+ = omega + h*(Tact - TFR)/J
    if omega != 0 and omega+ * omega < 0: omega+ = 0   # must stop at the sign change

with ``T12 = Disp*sat(GP*(XS - Disp*omega/GQ), +-PSR)``, XS the spool's mean over h,
then ``theta+ = theta + h*omega+`` and the end stops. Explicit integration is stable
only for ``h < 2*J/Ceq``, so a step ``dt`` is split into ``substeps`` equal sub-steps no
longer than ``max_substep_s`` (default ``J/Ceq``, half the stability limit, where the
speed's Euler factor ``1 - h*Ceq/J`` stays >= 0 and the response does not ring). The
whole chain, PID included, runs at the sub-step; command and load are held over the step.
"""

import math

from .actuator import ActuatorModel
from .end_stops import apply_end_stops
from .friction import friction_level
from .pid import pid_current
from .servo_valve import flapper_position, SpoolDynamics, valve_pressure

__all__ = ['SecondOrderModel']


class SecondOrderModel(ActuatorModel):
    """The second-order reference model, sub-stepped for stability."""

    name = 'second_order'

    def __init__(self, params=None, dt=1.0e-3, max_substep_s=None):
        """Create the model; ``max_substep_s`` [s] bounds the sub-step (default J/Ceq)."""
        if max_substep_s is not None and not (
                math.isfinite(max_substep_s) and max_substep_s > 0.0):
            raise ValueError(f'max_substep_s: must be > 0 s (got {max_substep_s!r})')
        self._max_substep_s = max_substep_s
        super().__init__(params, dt)

    def _configure(self, p):
        limit = self._max_substep_s
        if limit is None:
            limit = p.inertia_kg_m2 / p.equivalent_damping
        self.substeps = max(1, math.ceil(self.dt / limit * (1.0 - 1e-12)))
        self.substep_s = self.dt / self.substeps
        self._spool = SpoolDynamics(p, self.substep_s)

    def _advance(self, command, load):
        p = self._params
        s = self.state
        h = self.substep_s
        kp, ki, kd = p.kp_a_per_rad, p.ki_a_per_rad_s, p.kd_a_s_per_rad
        corm = p.current_max_a
        gm, kf, kfb, xfm = (p.torque_motor_gain_nm_per_a, p.flapper_stiffness_nm_per_m,
                            p.feedback_stiffness_nm_per_m, p.flapper_max_m)
        spool_step = self._spool.step
        disp, gp, gq, psr = (p.displacement_m3_per_rad, p.pressure_gain_pa_per_m,
                             p.flow_gain_m2_per_s, p.supply_pressure_pa)
        cm, inertia = p.motor_damping_nm_s_per_rad, p.inertia_kg_m2
        tfrs, tfrd = p.static_friction_nm, p.dynamic_friction_nm
        eto, eta, thm = p.opposing_efficiency, p.aiding_efficiency, p.travel_limit_rad

        angle, velocity, spool, integral = s.angle, s.velocity, s.spool_position, s.integral
        previous_error = s.error
        for _ in range(self.substeps):
            error = command - angle
            current, integral, current_saturated = pid_current(
                error, error if previous_error is None else previous_error, integral, h,
                kp, ki, kd, corm)
            previous_error = error
            flapper = flapper_position(current, spool, gm, kf, kfb, xfm)
            spool, spool_mean, spool_on_stop = spool_step(spool, current)
            pressure, pressure_saturated = valve_pressure(
                spool_mean, disp * velocity, gp, gq, psr)
            active = disp * pressure - cm * velocity - load
            stuck = False
            if velocity == 0.0:
                direction = 1.0 if active > 0.0 else -1.0 if active < 0.0 else 0.0
                static, aiding = friction_level(direction, tfrs, load, eto, eta)
                if abs(active) <= static:
                    stuck = True
                    friction = active
                else:
                    friction = static * direction
            else:
                direction = 1.0 if velocity > 0.0 else -1.0
                dynamic, aiding = friction_level(direction, tfrd, load, eto, eta)
                friction = dynamic * direction
            new_velocity = velocity + h * (active - friction) / inertia
            if velocity != 0.0 and new_velocity * velocity < 0.0:
                new_velocity = 0.0
            angle, velocity, end_stop = apply_end_stops(
                angle + h * new_velocity, new_velocity, thm)

        self._commit(
            angle=angle, velocity=velocity, spool_position=spool, integral=integral,
            error=previous_error, current=current, flapper_position=flapper, pressure=pressure,
            friction_torque=friction, stuck=stuck, aiding=aiding,
            current_saturated=current_saturated, spool_on_stop=spool_on_stop,
            pressure_saturated=pressure_saturated, end_stop=end_stop)
