"""A plain Python script of the first-order EHA model: the cost baseline of ``eha_sim``.

Usage: ``python bench/first_order_script.py PARAMS.json [DURATION_S [DT_S]]``

Written for ``bench/sim_vs_script.py`` from the equations of docs/model.md and
docs/discretisation.md (the first-order model's step), not from the package's code, and
importing nothing but the standard library: a straightforward loop over the equations,
as a user would write it. ``PARAMS.json`` holds the parameters by their names in
``EhaParameters`` (the bench writes the reversible preset's). It runs what ``eha_sim
--duration DURATION_S`` runs by default (a 20 deg step at t = 0, no load, dt = 1 ms),
keeps each step's signals, and prints the same summary: settle time (2 % band),
overshoot, final angle and the peak error after settling.
"""

import json
import math
import sys


def main(argv):
    """Run the step response; print its summary."""
    with open(argv[0]) as stream:
        p = json.load(stream)
    duration = float(argv[1]) if len(argv) > 1 else 1.5
    dt = float(argv[2]) if len(argv) > 2 else 1e-3
    kp, ki, kd = p['kp_a_per_rad'], p['ki_a_per_rad_s'], p['kd_a_s_per_rad']
    corm, gm = p['current_max_a'], p['torque_motor_gain_nm_per_a']
    kf, kfb, xfm = (p['flapper_stiffness_nm_per_m'], p['feedback_stiffness_nm_per_m'],
                    p['flapper_max_m'])
    gxf, xsm = p['spool_rate_gain_per_s'], p['spool_max_m']
    gp, gq, psr = p['pressure_gain_pa_per_m'], p['flow_gain_m2_per_s'], p['supply_pressure_pa']
    disp, cm = p['displacement_m3_per_rad'], p['motor_damping_nm_s_per_rad']
    tfrs0, tfrd0 = p['static_friction_nm'], p['dynamic_friction_nm']
    eto, eta, thm = p['opposing_efficiency'], p['aiding_efficiency'], p['travel_limit_rad']
    # Derived constants: Ceq, the spool's lag tau_sv and gain GSV, the flapper-stop band.
    ceq = cm + gp / gq * disp ** 2
    tau = kf / (gxf * kfb)
    gsv = gm / kfb
    band = kf * xfm / kfb
    rate = gxf * xfm
    decay = math.exp(-dt / tau)
    mean_decay = tau / dt * (1.0 - decay)

    def friction_level(direction, base, load):
        if load * direction > 0.0:  # the load opposes the motion
            return base + (1.0 / eto - 1.0) * abs(load)
        return base + (1.0 - eta) * abs(load)

    steps = round(duration / dt)
    theta = spool = integral = memory = 0.0
    previous_error = None
    rows = []
    for k in range(steps):
        command = math.radians(20.0)  # step:20deg at t = 0, held
        load = 0.0
        # PID: Err, Cor = sat(Kp*Err + I + Kd*dErr/dt), conditional integration.
        error = command - theta
        derivative = 0.0 if previous_error is None else (error - previous_error) / dt
        unsaturated = kp * error + integral + kd * derivative
        side = 1 if unsaturated > corm else -1 if unsaturated < -corm else 0
        current = max(-corm, min(corm, unsaturated))
        if side * error <= 0.0:
            integral = max(-corm, min(corm, integral + ki * error * dt))
        flapper = max(-xfm, min(xfm, (gm * current - kfb * spool) / kf))
        # Spool: exact under the held current, its end and its mean over the step.
        target = gsv * current
        offset = spool - target
        if abs(offset) <= band:
            end = target + offset * decay
            mean = target + offset * mean_decay
        else:
            sigma = 1.0 if offset > 0.0 else -1.0
            on_stop = (abs(offset) - band) / rate
            if on_stop >= dt:
                end = spool - sigma * rate * dt
                mean = spool - sigma * rate * dt / 2.0
            else:
                rest = dt - on_stop
                fall = math.exp(-rest / tau)
                end = target + sigma * band * fall
                mean = (on_stop * (spool - sigma * rate * on_stop / 2.0) + rest * target
                        + sigma * band * tau * (1.0 - fall)) / dt
        end = max(-xsm, min(xsm, end))
        mean = max(-xsm, min(xsm, mean))
        # Friction case from the memory omega_m, then the first-order torque balance.
        stuck = False
        if memory == 0.0:
            active = disp * max(-psr, min(psr, gp * mean)) - load
            sign = 1.0 if active > 0.0 else -1.0 if active < 0.0 else 0.0
            static = friction_level(sign, tfrs0, load)
            if abs(active) <= static:
                omega, friction, stuck = 0.0, active, True
            else:
                friction = static * sign
        else:
            sign = 1.0 if memory > 0.0 else -1.0
            friction = friction_level(sign, tfrd0, load) * sign
        if not stuck:
            omega = (disp * gp * mean - friction - load) / ceq
            pressure = gp * (mean - disp * omega / gq)
            if abs(pressure) > psr:
                omega = (disp * math.copysign(psr, pressure) - friction - load) / cm
            if memory != 0.0 and omega * memory < 0.0:
                omega = 0.0
        pressure = max(-psr, min(psr, gp * (mean - disp * omega / gq)))
        theta += dt * omega
        if theta >= thm:
            theta, omega = thm, min(omega, 0.0)
        elif theta <= -thm:
            theta, omega = -thm, max(omega, 0.0)
        spool, memory, previous_error = end, omega, error
        rows.append(((k + 1) * dt, command, load, theta, omega, error, current, integral,
                     flapper, spool, pressure, disp * pressure, friction, stuck))
    # The summary: settle time into the 2 % band of the step, overshoot, peak error after.
    amplitude = math.radians(20.0)
    deviations = [row[3] - amplitude for row in rows]
    outside = [k for k, deviation in enumerate(deviations)
               if abs(deviation) > 0.02 * amplitude]
    settled = outside[-1] + 1 if outside else 0
    print(f'steps: {steps} x dt {dt:g} s = {duration:g} s')
    settle = 'not settled' if settled >= steps else f'{rows[settled][0]:.3f} s'
    print(f'settle time (2 %): {settle}, overshoot: '
          f'{math.degrees(max(0.0, max(deviations))):.4f} deg')
    peak = max(abs(row[1] - row[3]) for row in rows[min(settled, steps - 1):])
    print(f'final angle: {math.degrees(rows[-1][3]):.4f} deg, '
          f'peak error after the step: {math.degrees(peak):.4f} deg')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
