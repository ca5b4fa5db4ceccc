"""Benchmark: what the degraded first-order EHA model saves over the second-order one.

A benchmark, not a test: it measures on this machine and prints, in one run,

1. the cost of one scalar model step [us]: first order; second order per internal
   (sub-)step and per 1 ms outer step with its automatic sub-steps;
2. cost at equal accuracy on the paper's test case (scenario paper_fig4) for
   J = 1e-4, 1e-3, 1e-2 kg*m^2: against a reference (the second-order model at a 1 us
   step), the largest dt on a grid at which each model keeps theta within 0.1 deg of it
   over the whole 1.5 s run, the wall time of the run at that dt and the ratio;
3. the second-order model in continuous time integrated by ``scipy.integrate.solve_ivp``
   with stiff methods, at the loosest tolerance meeting the same 0.1 deg;
4. ``FirstOrderFleet`` for N = 1, 100, 10 000, 100 000 actuators: actuator-steps per
   second and the ratio to N scalar models stepped in a Python loop;
   and the time of one ``FirstOrderFleet.step`` for the small fleets a node steps at
   1 kHz, N = 1, 4, 16, 64;
5. the real-time factor of ``eha_sim`` on paper_fig4 at dt = 1 ms, with and without CSV;
6. the baseline: the headline figures (scalar steps, fleet rates and small-fleet step
   times, eha_sim) of the reference implementation (``--baseline``, default
   ``BASELINE_REV``: the scalar models in pure Python and the fleet in numpy), measured
   alike in the same run: this very script runs them in a subprocess on a temporary
   ``git worktree`` of that revision, removed after;

then PASS/FAIL for the targets, and writes a PNG of accuracy against cost. Targets: a
scalar first-order step <= 2 us; ``FirstOrderFleet`` at N = 100 000 >= 2.9e7
actuator-steps/s (both workloads); at J = 1e-3 the first-order model reaches the
accuracy at <= 1/10 of the second-order model's cost (a ratio >= 10x); ``eha_sim``'s
real-time factor at least the reference implementation's.

Usage::

    PYTHONPATH=. python bench/model_cost.py [--quick] [--plot out/model_cost.png]
        [--baseline REV | --baseline none] [--json]

``--quick`` is a smoke run (J = 1e-3 only, a 2 us reference, coarser grids, shorter fleet
runs, fewer repeats): it finishes in well under a minute and its figures are rougher.
``--json`` also prints the figures as one JSON object on the last line
(``bench/figures.py``).
"""

import argparse
import contextlib
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import time

from eha_ros import FirstOrderModel, SecondOrderModel
from eha_ros.cli import sim as sim_cli
from eha_ros.model.fleet import FirstOrderFleet
from eha_ros.sim.scenario import load_scenario
from figures import emit, figure  # bench/figures.py
import numpy as np
from scipy.integrate import solve_ivp

try:
    from eha_ros.model.limits import MAX_SUBSTEPS
except ImportError:  # the reference implementation (section 6) bounds no sub-steps
    MAX_SUBSTEPS = None

SCENARIO = 'paper_fig4'
TOLERANCE_DEG = 0.1
INERTIAS_KG_M2 = (1e-4, 1e-3, 1e-2)
TARGET_INERTIA_KG_M2 = 1e-3
# Targets: the scalar step, the fleet's rate at N = TARGET_FLEET_N, and the cost ratio at
# equal accuracy (second order over first order) at J = TARGET_INERTIA_KG_M2.
TARGET_SCALAR_STEP_US = 2.0
TARGET_FLEET_STEPS_PER_S = 2.9e7
TARGET_FLEET_N = 100_000
TARGET_COST_RATIO = 10.0
# The reference implementation measured alike as the baseline: the scalar models in pure
# Python and the fleet in numpy, the designs the compiled kernels are measured against.
BASELINE_REV = 'd26d122'
SMALL_FLEET_SIZES = (1, 4, 16, 64)
# First-order dt grid [s]; the second-order grid is in units of J/Ceq (stable below 2).
FIRST_ORDER_DTS_S = (1e-4, 1.5e-4, 2e-4, 3e-4, 5e-4, 7e-4, 1e-3, 1.2e-3, 1.5e-3, 1.8e-3,
                     2e-3, 2.5e-3, 3e-3, 4e-3, 5e-3, 7e-3, 1e-2, 1.5e-2, 2e-2)
QUICK_FIRST_ORDER_DTS_S = (2e-4, 5e-4, 1e-3, 1.5e-3, 2e-3, 5e-3, 1e-2)
SECOND_ORDER_DT_FRACTIONS = (0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 1.9, 1.97,
                             2.05, 2.2, 2.5)
SOLVE_IVP_METHODS = ('Radau', 'BDF', 'LSODA')
SOLVE_IVP_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
FLEET_SIZES = (1, 100, 10_000, 100_000)
SCALAR_LOOP_SAMPLE = 100  # scalar models timed when N is larger; the cost is scaled to N


def best_time(function, repeats, min_total_s=0.0):
    """Return the least wall time [s] of ``function()`` over ``repeats`` calls or more.

    Calls go on beyond ``repeats`` (up to 20) while their total is under ``min_total_s``.
    """
    times = []
    while len(times) < repeats or (sum(times) < min_total_s and len(times) < 20):
        began = time.perf_counter()
        function()
        times.append(time.perf_counter() - began)
    return min(times)


class Case:
    """The paper's test case: its profiles sampled at the start of each step (held)."""

    def __init__(self, inertia_kg_m2=None, duration_s=None):
        """Load the scenario, optionally with another inertia J or duration."""
        scenario = load_scenario(SCENARIO)
        self.scenario = scenario
        self.params = scenario.params()
        if inertia_kg_m2 is not None:
            self.params = self.params.replace(inertia_kg_m2=inertia_kg_m2)
        self.duration_s = scenario.duration_s if duration_s is None else duration_s
        self.command = scenario.command
        self.load = scenario.load

    def inputs(self, dt):
        """Return (end times [s], commands [rad], loads [N*m]) of a run at step ``dt``."""
        steps = round(self.duration_s / dt)
        starts = [k * dt for k in range(steps)]
        return ((np.arange(steps) + 1.0) * dt, [self.command.value(t) for t in starts],
                [self.load.value(t) for t in starts])


def run_angles(model, commands, loads):
    """Step ``model`` (reset first) over the inputs; return theta [rad] after each step."""
    model.reset()
    step = model.step
    return [step(command, load).angle for command, load in zip(commands, loads)]


def max_error_deg(times, angles, reference):
    """Max |theta - theta_ref| [deg] at ``times``, theta_ref interpolated linearly."""
    ref_times, ref_angles = reference
    expected = np.interp(times, ref_times, ref_angles)
    error = np.max(np.abs(np.asarray(angles) - expected))
    return math.degrees(error) if np.isfinite(error) else math.inf


def reference_run(case, step_s):
    """Run the reference, the second-order model at ``step_s`` (1 sub-step); (t, theta)."""
    model = SecondOrderModel(case.params, dt=step_s, max_substep_s=step_s)
    times, commands, loads = case.inputs(step_s)
    angles = run_angles(model, commands, loads)
    return np.concatenate(([0.0], times)), np.concatenate(([0.0], angles))


# 1. Scalar step cost.

def scalar_step_costs(quick):
    """Return {label: us per step} on the paper case at dt = 1 ms."""
    case = Case()
    _, commands, loads = case.inputs(1e-3)
    repeats = 3 if quick else 7
    first = FirstOrderModel(case.params, 1e-3)
    second = SecondOrderModel(case.params, 1e-3)
    single_step_s = case.params.inertia_kg_m2 / case.params.equivalent_damping
    single = SecondOrderModel(case.params, single_step_s, max_substep_s=single_step_s)
    _, single_commands, single_loads = case.inputs(single_step_s)
    first_s = best_time(lambda: run_angles(first, commands, loads), repeats)
    second_s = best_time(lambda: run_angles(second, commands, loads), repeats)
    single_s = best_time(lambda: run_angles(single, single_commands, single_loads), repeats)
    costs = {
        'first_order, one step (dt = 1 ms)': first_s / len(commands) * 1e6,
        'second_order, one internal step (model.step at dt = J/Ceq, 1 sub-step)':
            single_s / len(single_commands) * 1e6,
        f'second_order, one 1 ms step ({second.substeps} automatic sub-steps of '
        f'{second.substep_s * 1e6:.1f} us)': second_s / len(commands) * 1e6,
        'second_order, per sub-step within that 1 ms step':
            second_s / len(commands) / second.substeps * 1e6,
    }
    if MAX_SUBSTEPS is not None:
        # The most sub-steps a step may take (eha_ros.model.limits): the bound on its work.
        worst = SecondOrderModel(case.params.replace(
            inertia_kg_m2=case.params.equivalent_damping * 1e-3 / MAX_SUBSTEPS), 1e-3)
        worst_s = best_time(lambda: run_angles(worst, commands[:100], loads[:100]), repeats)
        worst_s *= len(commands) / 100
        costs[f'second_order, the worst step allowed at 1 kHz ({worst.substeps} sub-steps, '
              f'J = {worst.params.inertia_kg_m2:.3g} kg*m^2)'] = worst_s / len(commands) * 1e6
    return costs


# 2. Cost at equal accuracy.

def accuracy_sweep(case, reference, model_factory, dts, repeats):
    """Return [(dt, max error [deg], wall time [s] of the run)] for each dt."""
    rows = []
    for dt in dts:
        model = model_factory(dt)
        times, commands, loads = case.inputs(dt)
        began = time.perf_counter()
        try:
            angles = run_angles(model, commands, loads)
        except FloatingPointError:  # unstable: the state overflowed
            rows.append((dt, math.inf, time.perf_counter() - began))
            continue
        wall = time.perf_counter() - began
        error = max_error_deg(times, angles, reference)
        more = min(repeats - 1, int(1.0 / wall))  # repeat the cheap runs only
        if more > 0:
            wall = min(wall, best_time(lambda: run_angles(model, commands, loads), more, 0.05))
        rows.append((dt, error, wall))
    return rows


def largest_accurate(rows):
    """Return the row with the largest dt such that every dt up to it is within tolerance."""
    best = None
    for row in sorted(rows):
        if not row[1] <= TOLERANCE_DEG:
            break
        best = row
    return best


def equal_accuracy(quick):
    """Run section 2 for each J; return {J: results}."""
    inertias = (TARGET_INERTIA_KG_M2,) if quick else INERTIAS_KG_M2
    reference_step_s = 2e-6 if quick else 1e-6
    repeats = 2 if quick else 5
    first_dts = QUICK_FIRST_ORDER_DTS_S if quick else FIRST_ORDER_DTS_S
    results = {}
    for inertia in inertias:
        case = Case(inertia)
        began = time.perf_counter()
        reference = reference_run(case, reference_step_s)
        reference_s = time.perf_counter() - began
        # The reference's own error: Euler's is O(h), so about theta(2h) - theta(h).
        check = reference_run(case, 2 * reference_step_s)
        reference_error = max_error_deg(check[0][1:], check[1][1:], reference)
        time_constant = inertia / case.params.equivalent_damping
        second_dts = sorted({max(round(f * time_constant * 1e7) / 1e7, 1.5 * reference_step_s)
                             for f in SECOND_ORDER_DT_FRACTIONS[::2 if quick else 1]})
        first = accuracy_sweep(case, reference, lambda dt: FirstOrderModel(case.params, dt),
                               sorted(first_dts), repeats)
        second = accuracy_sweep(
            case, reference, lambda dt: SecondOrderModel(case.params, dt, max_substep_s=dt),
            second_dts, repeats)
        results[inertia] = {
            'case': case, 'reference': reference, 'reference_step_s': reference_step_s,
            'reference_s': reference_s, 'reference_error_deg': reference_error,
            'time_constant_s': time_constant, 'first': first, 'second': second,
            'first_best': largest_accurate(first), 'second_best': largest_accurate(second)}
    return results


# 3. solve_ivp.

class ContinuousSecondOrder:
    """The second-order model in continuous time, for ``solve_ivp``; y = [theta, omega, XS, I].

    The same blocks as ``SecondOrderModel``, with the PID integrator, spool and speed as
    ODEs: ``I' = Ki*Err`` (frozen while Cor is saturated and Err drives it further, and
    at +-CorM), ``XS' = GXF*XF`` (zero at a spool stop pushing outward), ``theta' =
    omega``, ``J*omega' = T12 - CM*omega - TFR - TLD``. Dry friction is Borello's
    stick-slip law with the switching done by events, so it stays discontinuous and
    exact: while slipping in direction d, ``TFR = FR(d, TFRd0)*d`` until omega crosses
    0; while stuck (omega = 0, theta held) until |Tact| reaches ``FR(s, TFRs0)``. Kd = 0
    (the scenario's) and no end-stop contact (20 deg < THM) are assumed and checked.
    """

    def __init__(self, case):
        """Take the parameters and profiles of ``case``."""
        p = case.params
        if p.kd_a_s_per_rad != 0.0:
            raise ValueError('ContinuousSecondOrder: Kd must be 0')
        self.p = p
        self.command = case.command.value
        self.load = case.load.value

    def friction_level(self, direction, base_level, load):
        """FR(d, T0) [N*m] (eqs. 6-7)."""
        p = self.p
        if load * direction > 0.0:
            return base_level + (1.0 / p.opposing_efficiency - 1.0) * abs(load)
        return base_level + (1.0 - p.aiding_efficiency) * abs(load)

    def servo(self, t, y):
        """Return (I' [A/s], XS' [m/s], Tact [N*m], TLD [N*m]) at time t, state y."""
        p = self.p
        angle, velocity, spool, integral = y
        error = self.command(t) - angle
        corm = p.current_max_a
        unsaturated = p.kp_a_per_rad * error + integral
        current = min(max(unsaturated, -corm), corm)
        integral_rate = p.ki_a_per_rad_s * error
        if ((unsaturated > corm or integral >= corm) and integral_rate > 0.0) or (
                (unsaturated < -corm or integral <= -corm) and integral_rate < 0.0):
            integral_rate = 0.0
        flapper = (p.torque_motor_gain_nm_per_a * current
                   - p.feedback_stiffness_nm_per_m * spool) / p.flapper_stiffness_nm_per_m
        flapper = min(max(flapper, -p.flapper_max_m), p.flapper_max_m)
        spool_rate = p.spool_rate_gain_per_s * flapper
        if (spool >= p.spool_max_m and spool_rate > 0.0) or (
                spool <= -p.spool_max_m and spool_rate < 0.0):
            spool_rate = 0.0
        flow = p.displacement_m3_per_rad * velocity
        pressure = p.pressure_gain_pa_per_m * (spool - flow / p.flow_gain_m2_per_s)
        pressure = min(max(pressure, -p.supply_pressure_pa), p.supply_pressure_pa)
        load = self.load(t)
        active = (p.displacement_m3_per_rad * pressure
                  - p.motor_damping_nm_s_per_rad * velocity - load)
        return integral_rate, spool_rate, active, load

    def slip_rhs(self, direction):
        """Return f(t, y) while slipping in ``direction`` (+-1)."""
        p = self.p

        def rhs(t, y):
            integral_rate, spool_rate, active, load = self.servo(t, y)
            friction = self.friction_level(direction, p.dynamic_friction_nm, load) * direction
            return [y[1], (active - friction) / p.inertia_kg_m2, spool_rate, integral_rate]
        return rhs

    def stick_rhs(self, t, y):
        """Return f(t, y) while stuck (theta and omega = 0 held)."""
        integral_rate, spool_rate, _, _ = self.servo(t, y)
        return [0.0, 0.0, spool_rate, integral_rate]

    def breakaway(self, t, y):
        """Return the slip direction at standstill, or 0 when friction holds."""
        active = self.servo(t, y)[2]
        direction = 1.0 if active > 0.0 else -1.0
        load = self.load(t)
        return direction if abs(active) > self.friction_level(
            direction, self.p.static_friction_nm, load) else 0.0

    def solve(self, method, rtol, duration_s, output_times, breakpoints=()):
        """Integrate from rest; return theta [rad] at ``output_times``."""
        scale = np.array([0.1, 1.0, self.p.spool_max_m, self.p.current_max_a])
        atol = rtol * scale
        y = np.zeros(4)
        direction = self.breakaway(0.0, y)
        times, angles = [], []
        edges = [0.0] + [b for b in breakpoints if 0.0 < b < duration_s] + [duration_s]
        switches = 0
        for start, end in zip(edges[:-1], edges[1:]):
            t = start
            while t < end:
                events, rhs = self._mode(direction)
                window = output_times[(output_times > t) & (output_times < end)]
                solution = solve_ivp(rhs, (t, end), y, method=method, rtol=rtol, atol=atol,
                                     t_eval=np.append(window, end), events=events)
                if solution.status < 0:
                    raise RuntimeError(f'solve_ivp: {solution.message}')
                if len(solution.t):  # output times before the event, if any
                    times.extend(solution.t)
                    angles.extend(solution.y[0])
                if solution.status == 0:  # reached the end of the segment
                    t, y = end, solution.y[:, -1]
                    continue
                switches += 1
                if switches > 10_000:
                    raise RuntimeError('ContinuousSecondOrder: stick-slip chatter')
                hit = next(i for i, e in enumerate(solution.t_events) if len(e))
                t, y = solution.t_events[hit][0], solution.y_events[hit][0].copy()
                if direction:  # omega reached 0: stick, or slip the other way
                    y[1] = 0.0
                    direction = self.breakaway(t, y)
                else:  # static friction overcome
                    direction = 1.0 if hit == 0 else -1.0
        self.switches = switches
        if max(abs(a) for a in angles) >= self.p.travel_limit_rad:
            raise RuntimeError('ContinuousSecondOrder: the end stops are not modelled')
        return np.interp(output_times, times, angles)

    def _mode(self, direction):
        """Return (events, rhs) for slipping in ``direction``, or stuck when it is 0."""
        p = self.p
        if direction:
            def stops(t, y):
                return y[1]
            stops.terminal, stops.direction = True, -direction
            return [stops], self.slip_rhs(direction)

        def breaks_forward(t, y):
            active, load = self.servo(t, y)[2:]
            return active - self.friction_level(1.0, p.static_friction_nm, load)

        def breaks_backward(t, y):
            active, load = self.servo(t, y)[2:]
            return -active - self.friction_level(-1.0, p.static_friction_nm, load)
        for event in (breaks_forward, breaks_backward):
            event.terminal, event.direction = True, 1.0
        return [breaks_forward, breaks_backward], self.stick_rhs


def solve_ivp_runs(results, quick):
    """Run section 3 at each J of ``results``; return {J: [(method, rtol, err, wall)]}."""
    out = {}
    methods = ('Radau',) if quick else SOLVE_IVP_METHODS
    for inertia, result in results.items():
        case = result['case']
        model = ContinuousSecondOrder(case)
        output_times = np.arange(1, round(case.duration_s / 5e-4) + 1) * 5e-4
        breakpoints = (0.5,)  # the load starts at 0.5 s (a kink)
        rows = []
        for method in methods:
            for rtol in SOLVE_IVP_RTOLS:
                began = time.perf_counter()
                try:
                    angles = model.solve(method, rtol, case.duration_s, output_times,
                                         breakpoints)
                    error = max_error_deg(output_times, angles, result['reference'])
                except RuntimeError:
                    error = math.inf
                wall = time.perf_counter() - began
                if error <= TOLERANCE_DEG and not quick:
                    wall = min(wall, best_time(lambda: model.solve(
                        method, rtol, case.duration_s, output_times, breakpoints), 2))
                rows.append((method, rtol, error, wall))
                if error <= TOLERANCE_DEG or wall > 20.0:
                    break
        out[inertia] = rows
    return out


# 4. Fleet.

class FleetWorkload:
    """Inputs for N actuators on the paper case: identical, or varied per actuator.

    Varied: step amplitude uniform in +-20 deg, load amplitude in [0, 10] N*m and its
    phase in [0, 2*pi), so the actuators' friction states differ (the hard case for
    numpy: its masked selections are slowest on random masks).
    """

    def __init__(self, n, varied, seed=5):
        """Draw the per-actuator amplitudes."""
        rng = np.random.default_rng(seed)
        step = math.radians(20.0)
        if varied:
            self.command = rng.uniform(-step, step, n)
            self.load_amplitude = rng.uniform(0.0, 10.0, n)
            self.phase = rng.uniform(0.0, 2.0 * math.pi, n)
        else:
            self.command = np.full(n, step)
            self.load_amplitude = np.full(n, 10.0)
            self.phase = np.zeros(n)

    def loads(self, t):
        """TLD [N*m] of each actuator at time t."""
        if t < 0.5:
            return np.zeros(self.command.size)
        return self.load_amplitude * np.sin(2.0 * math.pi * 2.0 * (t - 0.5) + self.phase)


def fleet_rate(n, varied, steps, repeats, dt=1e-3):
    """Return actuator-steps per second of ``FirstOrderFleet`` (inputs made untimed)."""
    workload = FleetWorkload(n, varied)
    fleet = FirstOrderFleet(Case().params, n=n, dt=dt)
    best = math.inf
    for _ in range(repeats):
        fleet.reset()
        stepping = 0.0
        for k in range(steps):
            loads = workload.loads(k * dt)
            began = time.perf_counter()
            fleet.step(workload.command, loads)
            stepping += time.perf_counter() - began
        best = min(best, stepping)
    return n * steps / best


def scalar_loop_rate(n, varied, steps, repeats, dt=1e-3):
    """Return actuator-steps per second of N scalar models in a Python loop.

    Only ``min(n, SCALAR_LOOP_SAMPLE)`` models are stepped; the rate per actuator-step
    does not depend on N.
    """
    sample = min(n, SCALAR_LOOP_SAMPLE)
    workload = FleetWorkload(sample, varied)
    params = Case().params
    models = [FirstOrderModel(params, dt) for _ in range(sample)]
    commands = workload.command.tolist()
    load_rows = [workload.loads(k * dt).tolist() for k in range(steps)]

    def run():
        for model in models:
            model.reset()
        steppers = [model.step for model in models]
        for loads in load_rows:
            for step, command, load in zip(steppers, commands, loads):
                step(command, load)
    return sample * steps / best_time(run, repeats)


def fleet_rates(quick):
    """Run section 4; return [(N, workload, fleet rate, loop rate)]."""
    steps = 600 if quick else 1500  # 0.6 s or the whole 1.5 s run at 1 ms
    rows = []
    for n in FLEET_SIZES:
        repeats = 1 if quick or n >= 100_000 else 3
        for varied in (False, True):
            fleet = fleet_rate(n, varied, steps, repeats if n < 100_000 else 2)
            loop = scalar_loop_rate(n, varied, steps // 3 if n > 1 else steps,
                                    1 if quick else 3)
            rows.append((n, 'varied' if varied else 'identical', fleet, loop))
    return rows


def small_fleet_step_us(steps, repeats, dt=1e-3):
    """Return {N: us per ``FirstOrderFleet.step`` call} for the small fleets, varied inputs."""
    out = {}
    for n in SMALL_FLEET_SIZES:
        rate = fleet_rate(n, True, steps, repeats, dt)
        out[n] = n / rate * 1e6
    return out


# 5. eha_sim real-time factor.

def sim_cli_rtf(quick):
    """Return {label: (wall [s], real-time factor)} of ``sim_cli.main`` in-process."""
    duration = load_scenario(SCENARIO).duration_s
    repeats = 2 if quick else 5
    out = {}
    with tempfile.TemporaryDirectory() as directory:
        csv = os.path.join(directory, 'run.csv')
        for label, argv in (('without CSV', ['--scenario', SCENARIO]),
                            ('with CSV', ['--scenario', SCENARIO, '--csv', csv])):
            def run():
                with contextlib.redirect_stdout(io.StringIO()):
                    status = sim_cli.main(argv)
                if status != 0:
                    raise RuntimeError(f'eha_sim {" ".join(argv)} exited with {status}')
            wall = best_time(run, repeats)
            out[label] = (wall, duration / wall)
    return out


# 6. The baseline: the reference implementation measured alike.

def headline(quick):
    """Return the figures compared with the baseline, as {label: value}, of this eha_ros."""
    costs = scalar_step_costs(quick)
    labels = list(costs)
    steps = 600 if quick else 1500
    out = {
        'scalar first-order step [us]': costs[labels[0]],
        'scalar second-order 1 ms step [us]': costs[labels[2]],
    }
    for varied in (False, True):
        out[f'fleet N = {TARGET_FLEET_N}, {"varied" if varied else "identical"} '
            '[actuator-steps/s]'] = fleet_rate(TARGET_FLEET_N, varied, steps, 1 if quick else 2)
    for n, us in small_fleet_step_us(steps, 1 if quick else 3).items():
        out[f'fleet N = {n}, one step [us]'] = us
    for label, (_, rtf) in sim_cli_rtf(quick).items():
        out[f'eha_sim real-time factor, {label}'] = rtf
    return out


def baseline_headline(rev, quick):
    """Run ``headline`` on commit ``rev`` in a subprocess; return its figures.

    The commit is checked out in a temporary ``git worktree`` (the working tree of this
    checkout is not touched) and imported from there; this script's own measuring code
    runs on it, so both columns are measured alike. The worktree is removed after.
    """
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory(prefix='eha_baseline_') as parent:
        tree = os.path.join(parent, 'tree')
        subprocess.run(['git', '-C', root, 'worktree', 'add', '--detach', '--quiet', tree, rev],
                       check=True)
        try:
            env = dict(os.environ, PYTHONPATH=tree)
            done = subprocess.run(
                [sys.executable, os.path.abspath(__file__), '--headline-only']
                + (['--quick'] if quick else []), cwd=tree, env=env, capture_output=True,
                text=True, check=False)
            if done.returncode != 0:
                raise RuntimeError(f'baseline {rev} failed:\n{done.stderr}')
            return json.loads(done.stdout.splitlines()[-1])
        finally:
            subprocess.run(['git', '-C', root, 'worktree', 'remove', '--force', tree],
                           check=False)


def report_baseline(rev, baseline, now):
    """Print section 6: the baseline's column, this checkout's, and their ratio."""
    print(f'  {"figure":52s}  {"baseline " + rev:>16s}  {"now":>12s}  {"now/baseline":>12s}')
    for label, value in now.items():
        base = baseline.get(label)
        ratio = f'{value / base:11.3g}x' if base else ''
        shown = f'{base:16.4g}' if base is not None else f'{"n/a":>16s}'
        print(f'  {label:52s}  {shown}  {value:12.4g}  {ratio}')


# Report.

def verdict(passed):
    """PASS or FAIL."""
    return 'PASS' if passed else 'FAIL'


def format_dt(dt):
    """Show a step [s] in us or ms."""
    return f'{dt * 1e6:.3g} us' if dt < 1e-4 else f'{dt * 1e3:.3g} ms'


def report_equal_accuracy(results):
    """Print section 2; return the cost ratio at the target J (or None)."""
    ratio_at_target = None
    for inertia, r in results.items():
        print(f'\nJ = {inertia:g} kg*m^2 (J/Ceq = {format_dt(r["time_constant_s"])}, '
              f'explicit stability limit 2*J/Ceq = {format_dt(2 * r["time_constant_s"])})')
        print(f'  reference: second_order at {format_dt(r["reference_step_s"])} (1 sub-step), '
              f'{r["reference_s"]:.1f} s; its own error, max |theta(2h) - theta(h)|: '
              f'{r["reference_error_deg"]:.2g} deg')
        for label, key in (('first_order', 'first'), ('second_order (no sub-steps)', 'second')):
            cells = ', '.join(f'{format_dt(dt)}: {error:.3g}' if math.isfinite(error) else
                              f'{format_dt(dt)}: unstable' for dt, error, _ in r[key])
            print(f'  {label} max error [deg] by dt: {cells}')
        first, second = r['first_best'], r['second_best']
        for label, key in (('first_order', 'first'), ('second_order', 'second')):
            best = r[key + '_best']
            if best is None:
                floor = min(row[1] for row in r[key])
                print(f'  {label:13s}: no dt on the grid keeps the error within '
                      f'{TOLERANCE_DEG} deg (least error {floor:.3g} deg: the model itself)')
            else:
                dt, error, wall = best
                print(f'  {label:13s}: largest dt within {TOLERANCE_DEG} deg: {format_dt(dt)} '
                      f'(error {error:.3g} deg), 1.5 s run: {wall * 1e3:.3g} ms wall '
                      f'({round(r["case"].duration_s / dt)} steps)')
                if label == 'second_order' and dt > 2 * r['time_constant_s']:
                    print('                 (just past 2*J/Ceq: the must-stop rule still '
                          'bounds the ringing; the next grid dt fails)')
        if first and second:
            ratio = second[2] / first[2]
            print(f'  cost ratio at equal accuracy (second / first): {ratio:.0f}x')
            if inertia == TARGET_INERTIA_KG_M2:
                ratio_at_target = ratio
        else:
            print('  cost ratio at equal accuracy: n/a (one model never reaches '
                  f'{TOLERANCE_DEG} deg)')
    return ratio_at_target


def report_solve_ivp(ivp, results):
    """Print section 3."""
    for inertia, rows in ivp.items():
        first, second = results[inertia]['first_best'], results[inertia]['second_best']
        print(f'\nJ = {inertia:g} kg*m^2:')
        for method, rtol, error, wall in rows:
            shown = f'{error:.3g} deg' if math.isfinite(error) else 'failed'
            line = f'  {method:6s} rtol {rtol:.0e}: max error {shown}, wall {wall * 1e3:.3g} ms'
            if error <= TOLERANCE_DEG:
                ratios = []
                if first:
                    ratios.append(f'{wall / first[2]:.1f}x the first-order model')
                if second:
                    ratios.append(f'{wall / second[2]:.2g}x the explicit second-order one')
                line += ' -> ' + (', '.join(ratios) or 'no model to compare with')
            print(line)


def plot(results, ivp, path):
    """Write the PNG of max error against wall time for both models across dt.

    Each model's line runs over its dt grid; the smallest and largest dt and the largest
    dt within the tolerance (circled) are labelled.
    """
    from matplotlib.figure import Figure
    figure = Figure(figsize=(5.4 * len(results) + 0.6, 5.6), layout='constrained')
    axes = figure.subplots(1, len(results), squeeze=False)[0]
    figure.suptitle(f'Accuracy against cost on {SCENARIO} (1.5 s run): max angle error '
                    'against wall time, across the time step dt', fontsize=12)
    for ax, (inertia, r) in zip(axes, results.items()):
        for key, label, color, marker in (
                ('first', 'first-order model', 'tab:blue', 'o'),
                ('second', 'second-order model (explicit, no sub-steps)', 'tab:red', 's')):
            rows = [row for row in r[key] if math.isfinite(row[1])]
            ax.plot([row[2] for row in rows], [max(row[1], 1e-6) for row in rows],
                    marker=marker, markersize=4, color=color, label=label)
            best = r[key + '_best']
            labelled = {rows[0], rows[-1]} | ({best} if best else set())
            for dt, error, wall in sorted(labelled):
                chosen = (dt, error, wall) == best
                ax.annotate(format_dt(dt), (wall, error), textcoords='offset points',
                            xytext=(10, 6) if chosen else (6, 3), fontsize=8, color=color,
                            fontweight='bold' if chosen else 'normal')
            if best:
                ax.plot(best[2], best[1], marker='o', markersize=13, markerfacecolor='none',
                        markeredgecolor=color, linestyle='none')
        rows = [row for row in ivp.get(inertia, []) if math.isfinite(row[2])]
        for method, marker, color in (('Radau', 'D', 'tab:green'), ('BDF', 'v', 'tab:olive'),
                                      ('LSODA', '^', 'tab:purple')):
            points = [row for row in rows if row[0] == method]
            if points:
                ax.plot([row[3] for row in points], [row[2] for row in points], marker=marker,
                        linestyle=':', color=color, label=f'solve_ivp {method} (labels: rtol)')
            for _, rtol, error, wall in points:
                ax.annotate(f'{rtol:.0e}', (wall, error), textcoords='offset points',
                            xytext=(5, -10), fontsize=7, color=color)
        ax.axhline(TOLERANCE_DEG, color='black', linestyle='--', linewidth=1,
                   label=f'tolerance {TOLERANCE_DEG} deg')
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_title(f'J = {inertia:g} kg*m$^2$ (J/Ceq = {format_dt(r["time_constant_s"])})')
        ax.set_xlabel('wall time of the 1.5 s run [s]')
        ax.set_ylabel('max |theta - theta_ref| [deg]')
        ax.grid(True, which='both', alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc='outside lower center', ncol=3, fontsize=9,
                  frameon=False)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    figure.savefig(path, dpi=110)


def json_figures(rev, costs, results, ivp, fleet, small, rtfs, baseline):
    """Return the figures of the page (``bench/figures.py``): each beside its baseline.

    The baseline of the scalar steps, the fleet and eha_sim is the reference
    implementation ``rev`` measured alike (``baseline``, None without one); of the
    first-order model at equal accuracy, the second-order model at equal accuracy; of
    solve_ivp, the first-order model at equal accuracy.
    """
    baseline = baseline or {}
    reference = f'the reference implementation at {rev}'

    def model(name, value, unit, key=None, **targets):
        return figure('model', name, value, unit, baseline=reference if key in baseline else None,
                      baseline_value=baseline.get(key), **targets)

    labels = list(costs)
    first_us = costs[labels[0]]
    out = [model('scalar first-order step (dt = 1 ms)', first_us, 'us',
                 'scalar first-order step [us]', target=f'<= {TARGET_SCALAR_STEP_US:g} us',
                 met=first_us <= TARGET_SCALAR_STEP_US),
           model(labels[2].replace('second_order, one', 'scalar second-order'),
                 costs[labels[2]], 'us', 'scalar second-order 1 ms step [us]'),
           *[model(label.replace('second_order, the', 'scalar second-order:'), costs[label],
                   'us') for label in labels[4:]]]
    for n, workload, rate, _ in fleet:
        if n == TARGET_FLEET_N:
            out.append(model(f'FirstOrderFleet, N = {n}, {workload} inputs', rate,
                             'actuator-steps/s', f'fleet N = {n}, {workload} [actuator-steps/s]',
                             target=f'>= {TARGET_FLEET_STEPS_PER_S:.2g} actuator-steps/s'
                             .replace('e+0', 'e'),
                             met=rate >= TARGET_FLEET_STEPS_PER_S))
    for n, us in small.items():
        out.append(model(f'one FirstOrderFleet.step, N = {n}', us, 'us',
                         f'fleet N = {n}, one step [us]'))
    for inertia, r in results.items():
        first, second = r['first_best'], r['second_best']
        name = (f'first-order model within {TOLERANCE_DEG} deg on {SCENARIO}, J = {inertia:g} '
                'kg*m^2: wall time of the run')
        targets = {}
        if inertia == TARGET_INERTIA_KG_M2:
            met = bool(first and second and second[2] / first[2] >= TARGET_COST_RATIO)
            targets = {'target': f'<= {1 / TARGET_COST_RATIO:g}x', 'met': met}
        if first is None:
            floor = min(row[1] for row in r['first'])
            out.append(figure('model', name, None, 'ms', text=f'never within {TOLERANCE_DEG} '
                              f'deg (least error {floor:.3g} deg: the model itself)', **targets))
            continue
        out.append(figure(
            'model', name, first[2] * 1e3, 'ms', text=f'{first[2] * 1e3:.3g} ms at dt = '
            f'{format_dt(first[0])}',
            baseline=None if second is None else f'the second-order model within '
            f'{TOLERANCE_DEG} deg, dt = {format_dt(second[0])}',
            baseline_value=None if second is None else second[2] * 1e3, **targets))
        for method, rtol, error, wall in ivp.get(inertia, []):
            if error <= TOLERANCE_DEG:
                out.append(figure(
                    'model', f'scipy solve_ivp {method} (rtol {rtol:.0e}) within '
                    f'{TOLERANCE_DEG} deg, J = {inertia:g} kg*m^2: wall time', wall * 1e3, 'ms',
                    baseline='the first-order model within the same', baseline_value=first[2]
                    * 1e3))
    for label, (_, rtf) in rtfs.items():
        key = f'eha_sim real-time factor, {label}'
        out.append(model(f'eha_sim real-time factor on {SCENARIO}, dt = 1 ms, {label} '
                         '(in-process)', rtf, 'x real time', key, target='>= 1.0x',
                         met=baseline[key] <= rtf if key in baseline else None))
    return out


def main(argv=None):
    """Run the benchmark; return 0 (the PASS/FAIL lines are information, not a status)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='fast smoke run (rougher)')
    parser.add_argument('--plot', default=os.path.join('out', 'model_cost.png'),
                        help='PNG of accuracy against cost (default out/model_cost.png)')
    parser.add_argument('--baseline', default=BASELINE_REV,
                        help='the reference implementation measured alike for section 6, '
                        f'or "none" (default {BASELINE_REV}: pure-Python models, numpy '
                        'fleet)')
    parser.add_argument('--json', action='store_true',
                        help='also print the figures as JSON on the last line')
    parser.add_argument('--headline-only', action='store_true',
                        help='print only the figures of section 6, as JSON (used by it)')
    args = parser.parse_args(argv)
    if args.headline_only:
        with contextlib.redirect_stdout(io.StringIO()):
            figures = headline(args.quick)
        print(json.dumps(figures))
        return 0
    began = time.perf_counter()
    print(f'model_cost benchmark{" (quick)" if args.quick else ""}: Python '
          f'{sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs')

    print('\n== 1. Scalar step cost (paper case, best of several runs) ==')
    costs = scalar_step_costs(args.quick)
    for label, us in costs.items():
        print(f'  {label}: {us:.2f} us')
    first_step_us = next(iter(costs.values()))

    print(f'\n== 2. Cost at equal accuracy ({TOLERANCE_DEG} deg over the {SCENARIO} run) ==')
    print("  Max error: max over the run of |theta - theta_ref| at the model's step times,")
    print('  theta_ref interpolated linearly; largest dt: every grid dt up to it passes.')
    print('  Wall time: the stepping loop of the 1.5 s run (inputs precomputed), best of '
          'several.')
    results = equal_accuracy(args.quick)
    ratio = report_equal_accuracy(results)

    print('\n== 3. The second-order model with scipy.integrate.solve_ivp (stiff methods) ==')
    print('  Continuous-time ODE: PID integrator, spool and speed; Borello stick-slip '
          'friction switched')
    print('  by terminal events (omega = 0 while slipping, |Tact| = Ts while stuck), the '
          'integration split')
    print('  at the load start (0.5 s); atol = rtol*[0.1 rad, 1 rad/s, XSM, CorM]; theta '
          'compared every')
    print('  0.5 ms with the reference; the loosest rtol meeting the tolerance is kept.')
    ivp = solve_ivp_runs(results, args.quick)
    report_solve_ivp(ivp, results)

    print('\n== 4. FirstOrderFleet (paper case at 1 ms, '
          f'{"0.6 s" if args.quick else "1.5 s"} run per N) ==')
    print('  identical: N copies of the paper case; varied: random step amplitudes, load '
          'amplitudes and phases.')
    print(f'  Scalar loop: N FirstOrderModel stepped in a Python loop; for N > '
          f'{SCALAR_LOOP_SAMPLE} a sample of {SCALAR_LOOP_SAMPLE}')
    print('  models is timed over a third of the run and its rate per actuator-step '
          'applied to N.')
    fleet = fleet_rates(args.quick)
    print(f'  {"N":>7s}  {"workload":9s}  {"fleet [steps/s]":>16s}  {"scalar loop":>12s}  '
          f'{"ratio":>7s}')
    for n, workload, rate, loop in fleet:
        print(f'  {n:7d}  {workload:9s}  {rate:16.3g}  {loop:12.3g}  {rate / loop:7.2g}x')
    target_rates = [rate for n, _, rate, _ in fleet if n == TARGET_FLEET_N]
    print('  One FirstOrderFleet.step call for the small fleets of a node at 1 kHz (varied '
          'workload):')
    small = small_fleet_step_us(600 if args.quick else 1500, 1 if args.quick else 3)
    print('  ' + ', '.join(f'N = {n}: {us:.2f} us' for n, us in small.items()))

    print(f'\n== 5. eha_sim real-time factor ({SCENARIO}, first order, dt = 1 ms) ==')
    print('  sim_cli.main(argv) called in-process (imports done beforehand; stdout '
          'captured), best of several:')
    rtfs = sim_cli_rtf(args.quick)
    for label, (wall, rtf) in rtfs.items():
        print(f'  {label:12s}: {wall * 1e3:.1f} ms wall for 1.5 s simulated, real-time '
              f'factor {rtf:.0f}')

    baseline = None
    if args.baseline != 'none':
        print(f'\n== 6. Baseline: the reference implementation ({args.baseline}) measured '
              'alike, in this run ==')
        print('  now: this checkout (sections 1, 4, 5 above); baseline: the same measuring '
              'code on a')
        print(f'  temporary git worktree of {args.baseline}, in a subprocess (removed '
              'after).')
        now = {
            'scalar first-order step [us]': first_step_us,
            'scalar second-order 1 ms step [us]': list(costs.values())[2],
        }
        for n, workload, rate, _ in fleet:
            if n == TARGET_FLEET_N:
                now[f'fleet N = {n}, {workload} [actuator-steps/s]'] = rate
        for n, us in small.items():
            now[f'fleet N = {n}, one step [us]'] = us
        for label, (_, rtf) in rtfs.items():
            now[f'eha_sim real-time factor, {label}'] = rtf
        baseline = baseline_headline(args.baseline, args.quick)
        report_baseline(args.baseline, baseline, now)

    print('\n== Targets ==')
    print(f'  {verdict(first_step_us <= TARGET_SCALAR_STEP_US)}  scalar first-order step '
          f'{first_step_us:.2f} us <= {TARGET_SCALAR_STEP_US:g} us')
    print(f'  {verdict(min(target_rates) >= TARGET_FLEET_STEPS_PER_S)}  fleet at N = '
          f'{TARGET_FLEET_N}: {min(target_rates):.3g} actuator-steps/s (slower workload) '
          f'>= {TARGET_FLEET_STEPS_PER_S:.2g}')
    if ratio is None:
        print(f'  FAIL  equal-accuracy cost ratio at J = {TARGET_INERTIA_KG_M2:g}: n/a')
    else:
        print(f'  {verdict(ratio >= TARGET_COST_RATIO)}  equal-accuracy cost ratio at J = '
              f'{TARGET_INERTIA_KG_M2:g}: {ratio:.0f}x >= {TARGET_COST_RATIO:g}x')
    if baseline is not None:
        for label, (_, rtf) in rtfs.items():
            base = baseline[f'eha_sim real-time factor, {label}']
            print(f'  {verdict(rtf >= base)}  eha_sim real-time factor {label}: {rtf:.0f} >= '
                  f'{base:.0f} ({args.baseline}, same run)')
    plot(results, ivp, args.plot)
    print(f'\nwrote {args.plot}; total {time.perf_counter() - began:.0f} s')
    if args.json:
        emit('model_cost', json_figures(args.baseline, costs, results, ivp, fleet, small, rtfs,
                                        baseline))
    return 0


if __name__ == '__main__':
    sys.exit(main())
