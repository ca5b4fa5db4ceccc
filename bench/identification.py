"""eha_identify's accuracy and cost on the identification manoeuvre, against injected truth.

Usage: ``python bench/identification.py [--quick] [--json]``

Each case is the manoeuvre (``config/scenarios/identification.yaml``, 18 s) simulated
offline by ``eha_sim``'s ``simulate`` with faults injected and seeded sensor noise of
1e-4 rad, written as the CSV ``eha_sim --csv`` writes and identified from that file
alone. Per case: the estimate of each injected degradation against its truth (relative
error; backlash within 10 %, the others within 5 %; each field of a case of several
faults a figure of its own), whether every verdict is right (the wrong ones named)
(the injected one degraded or failed as its thresholds say, the others healthy or, for
the supply, not identified), and the wall and CPU time of the fit (target <= 10 s on
the 2-core machine; the fit runs on one core, so on a loaded machine the CPU time is
the figure to read). Then the two optimisers, CMA-ES and differential evolution, on the same
runs. Last, friction growing over three runs (1.5, 2.0, 2.5 at 0, 10, 20 h): each run
fitted, the three estimates tracked by ProgPy (``health.progpy_model.track``: its UKF
and Monte Carlo predictor), the predicted time to the failed threshold (3.0, at 30 h)
against the truth, 10 h, and ProgPy's time against the fits'. ``--quick``: a few single
faults only, CMA-ES only.
"""

import argparse
import os
import sys
import tempfile
import time

from figures import emit, figure  # bench/figures.py

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

NOISE = ['sensor_noise_rad=1e-4', 'seed=3']
SINGLE = [('friction_factor', 2.0), ('friction_factor', 4.0),
          ('leakage_m3_per_s_pa', 6e-14), ('leakage_m3_per_s_pa', 2e-13),
          ('supply_factor', 0.85), ('supply_factor', 0.6),
          ('valve_bias_a', 5e-4), ('valve_bias_a', -1.5e-3),
          ('torque_motor_factor', 0.8), ('torque_motor_factor', 0.5),
          ('sensor_bias_rad', 5e-3), ('sensor_bias_rad', -0.012),
          ('backlash_rad', 3e-3), ('backlash_rad', 0.01)]
QUICK = [('friction_factor', 2.0), ('leakage_m3_per_s_pa', 6e-14), ('backlash_rad', 3e-3)]
MULTIPLE = [{'friction_factor': 2.0, 'leakage_m3_per_s_pa': 6e-14, 'backlash_rad': 3e-3},
            {'torque_motor_factor': 0.8, 'valve_bias_a': 5e-4, 'sensor_bias_rad': 5e-3}]
DISCRETE = [('jam', 8.0), ('spool_stuck', 9.0)]
LIMITS = {'backlash_rad': 0.10}  # the relative error targets; the others 5 %


def truth(directory, faults):
    """Return the ``MeasuredRun`` of the manoeuvre with ``faults`` (``NAME=VALUE`` specs)."""
    from eha_ros import make_model
    from eha_ros.health.measured import read_measured
    from eha_ros.sim.fault_schedule import FaultSchedule
    from eha_ros.sim.scenario import load_scenario
    from eha_ros.sim.simulation import simulate
    case = load_scenario('identification')
    model = make_model(case.model, case.params(), case.dt_s)
    result = simulate(model, case.command, case.load, case.duration_s,
                      FaultSchedule.parse(list(faults) + NOISE))
    path = os.path.join(directory, 'truth.csv')
    result.write_csv(path)
    return read_measured(path)


def run_case(directory, injected, optimiser='cma'):
    """Identify the manoeuvre with ``injected`` ({name: value}); return the case's row."""
    from eha_ros.health.identification import identify
    from eha_ros.health.verdicts import expected_verdicts
    run = truth(directory, [f'{name}={value}' for name, value in injected.items()])
    began = time.process_time()
    result = identify(run, optimiser=optimiser)
    cpu_s = time.process_time() - began
    errors = {name: abs(result.estimates[name]['value'] - value) / abs(value)
              for name, value in injected.items()}
    right = expected_verdicts(injected)
    wrong = [f'{name} {judged["verdict"]}' for name, judged in result.verdicts.items()
             if judged['verdict'] not in right[name]]
    return {'injected': injected, 'errors': errors, 'right': not wrong, 'wrong': wrong,
            'wall_s': result.wall_time_s, 'cpu_s': cpu_s,
            'rms': result.residual['measured_angle']['rms']}


def progpy_figures(directory, figures):
    """Fit three runs of growing friction, track them with ProgPy, predict the failure."""
    from eha_ros.health.identification import identify
    from eha_ros.health.progpy_model import track
    times, values, sigmas, fit_s = [0.0, 10.0, 20.0], [], [], 0.0
    for friction in (1.5, 2.0, 2.5):
        result = identify(truth(directory, [f'friction_factor={friction}']))
        values.append(result.estimates['friction_factor']['value'])
        sigmas.append(result.estimates['friction_factor']['uncertainty'])
        fit_s += result.wall_time_s
    began = time.perf_counter()
    tracked = track('friction_factor', times, values, sigmas, rate_noise=1e-3,
                    horizon=100.0)
    progpy_s = time.perf_counter() - began
    predicted = tracked['time_to_failure']
    print(f'ProgPy: time to failure {predicted} h (truth 10 h), {progpy_s:.2f} s; '
          f'the three fits {fit_s:.2f} s')
    figures.append(figure('prognostics', 'ProgPy time to failure after 3 fits (truth 10 h)',
                          predicted, 'h', target='within 10 %',
                          met=predicted is not None and abs(predicted - 10.0) <= 1.0))
    figures.append(figure('prognostics', 'ProgPy UKF + Monte Carlo (200 samples)', progpy_s,
                          's', baseline='the three fleet fits', baseline_value=fit_s))


def label(injected):
    return ', '.join(f'{name}={value:g}' for name, value in injected.items())


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='a few single faults, CMA-ES')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    options = parser.parse_args()
    figures, rows = [], []
    with tempfile.TemporaryDirectory() as directory:
        cases = [dict([case]) for case in (QUICK if options.quick else SINGLE)]
        if not options.quick:
            cases += MULTIPLE
        for injected in cases:
            row = run_case(directory, injected)
            rows.append(row)
            errors = ', '.join(f'{name} {100 * error:.2f} %'
                               for name, error in row['errors'].items())
            print(f'{label(injected)}: error {errors}, verdicts '
                  f'{"right" if row["right"] else "WRONG: " + ", ".join(row["wrong"])}, '
                  f'{row["wall_s"]:.2f} s (CPU {row["cpu_s"]:.2f} s), '
                  f'residual {row["rms"]:.2e} rad', flush=True)
            for name, error in row['errors'].items():
                limit = LIMITS.get(name, 0.05)
                title = f'estimate error, {label(injected)}' if len(injected) == 1 else \
                    f'estimate error of {name}, {label(injected)}'
                figures.append(figure('prognostics', title, 100 * error, '%',
                                      target=f'<= {100 * limit:g} %', met=error <= limit))
        if not options.quick:
            from eha_ros.health.identification import identify
            for name, onset_s in DISCRETE:
                run = truth(directory, [f'{name}=true@{onset_s}'])
                result = identify(run)
                found = result.estimates[name]['value'] is True
                print(f'{name} at {onset_s} s: found {found}, onset '
                      f'{result.estimates[name]["onset_s"]}, {result.wall_time_s:.2f} s')
                figures.append(figure('prognostics', f'{name} at {onset_s:g} s found',
                                      None, text='yes' if found else 'no',
                                      target='found', met=found))
            for injected in ({'friction_factor': 2.0}, {'backlash_rad': 3e-3}):
                de = run_case(directory, injected, 'de')
                cma = next(r for r in rows if r['injected'] == injected)
                print(f'{label(injected)}: CMA-ES {cma["wall_s"]:.2f} s, error '
                      f'{100 * max(cma["errors"].values()):.2f} %; differential evolution '
                      f'{de["wall_s"]:.2f} s, error {100 * max(de["errors"].values()):.2f} %')
                figures.append(figure(
                    'prognostics', f'fit time, {label(injected)}, CMA-ES', cma['wall_s'], 's',
                    baseline='differential evolution', baseline_value=de['wall_s']))
            progpy_figures(directory, figures)
        right = sum(row['right'] for row in rows)
        slowest = max(row['wall_s'] for row in rows)
        slowest_cpu = max(row['cpu_s'] for row in rows)
        figures.append(figure('prognostics', 'cases with every verdict right', None,
                              text=f'{right}/{len(rows)}', target='all',
                              met=right == len(rows)))
        figures.append(figure('prognostics', 'identification of one 18 s run (slowest case)',
                              slowest, 's', target='<= 10 s', met=slowest <= 10.0))
        figures.append(figure('prognostics', 'CPU time of the slowest fit', slowest_cpu, 's'))
        print(f'verdicts right in {right}/{len(rows)} cases; slowest fit {slowest:.2f} s '
              f'(CPU {slowest_cpu:.2f} s)')
    if options.json:
        emit('identification', figures)


if __name__ == '__main__':
    main()
