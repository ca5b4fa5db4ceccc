"""The live monitor against runs of the offline simulator with faults injected at known times.

The truth is ``eha_sim``'s ``simulate`` (the scalar first-order model, its fault schedule,
seeded sensor noise of 1e-4 rad, the catalogue's noise); the monitor sees only what a
``joint_states`` subscriber sees: per step the command, the load and the measured angle.
The bounds are the detectors' own (docs/prognostics.md, "Monitoring a live actuator"):

- jam: the surface stops at the onset; the twin, moving at the command's speed v, has
  gone ``jam_motion_rad`` (and the residual ``jam_residual_rad``) after that over v,
  and the surface has been still ``jam_window_s``: the later of the three, plus two
  steps (the still anchor is the last sample that moved, at most one step before).
- runaway: the surface leaves at the full slew ``max_slew_rate`` once the spool is open
  (a few servo time constants tau_sv); the residual reaches ``runaway_residual_rad``
  within that, the speed is measured over 10 ms, confirmed over ``runaway_confirm_s``.
- OFC: three periods of the oscillation (the OFC benchmark's target).
- the estimates: the parabola through the grid's best point and its neighbours is
  exact for a cost quadratic in the degradation (a residual linear in it); a single
  degradation is held to 5 % (the identification target of docs/prognostics.md), two at
  once to 10 % (each axis is refined through the best point alone, the pair's
  correlation ignored).
"""

import math
import os
import subprocess
import sys

from eha_ros import make_model
from eha_ros.health.monitor import (GRID, HealthMonitor, MonitorThresholds, THRESHOLD_INFO,
                                    ThresholdError)
from eha_ros.model.parameters import EhaParameters
from eha_ros.recording.status_levels import ERROR, OK, WARN
from eha_ros.sim.fault_schedule import FaultSchedule
from eha_ros.sim.profiles import parse_profile
from eha_ros.sim.simulation import simulate
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NOISE = ['sensor_noise_rad=1e-4', 'seed=3']
DT = 1e-3
TH = MonitorThresholds()
P = EhaParameters()


def truth(command, load, duration_s, faults=()):
    """Return the simulator's run of ``command`` and ``load`` with ``faults`` and noise."""
    model = make_model('first_order', P, DT)
    return simulate(model, parse_profile(command), parse_profile(load), duration_s,
                    FaultSchedule.parse(list(faults) + NOISE))


def monitored(run, estimate=True, every_s=None):
    """Feed ``run`` to a monitor sample by sample; return it (and statuses every_s apart)."""
    monitor = HealthMonitor(P, DT, TH, estimate)
    statuses = []
    every = int(round(every_s / DT)) if every_s else 0
    for k in range(len(run.t)):
        monitor.update(float(run.t[k]), float(run.command[k]), float(run.load_torque[k]),
                       float(run.measured_angle[k]))
        if every and (k + 1) % every == 0:
            statuses.append(monitor.status())
    return monitor, statuses


def test_a_long_healthy_run_with_the_sensor_noise_raises_nothing():
    run = truth('sine:5deg,0.5@0+step:3deg@10+step:-6deg@30', 'sine:20,0.2@0', 60.0)
    monitor, statuses = monitored(run, every_s=1.0)
    assert monitor.failures == []
    assert [s.level for s in statuses] == [OK] * len(statuses), [
        s.message for s in statuses if s.level != OK][:3]
    for name, (value, deviation, identified, verdict) in statuses[-1].estimates.items():
        assert verdict in ('healthy', 'not identified'), (name, value, deviation)
    friction = statuses[-1].estimates['friction_factor']
    assert friction[2] and abs(friction[0] - 1.0) < 0.05


def test_a_jam_is_named_within_its_bound():
    speed, onset = 0.2, 1.0  # rad/s from 0.2 s; the jam at 0.16 rad, inside the travel
    run = truth(f'ramp:{speed}@0.2', 'const:0', 1.5, [f'jam=true@{onset}'])
    monitor, _ = monitored(run)
    (kind, detected), = monitor.failures
    bound = max(TH.jam_window_s, TH.jam_motion_rad / speed, TH.jam_residual_rad / speed)
    # The jam acts from the step starting at the onset: its state is at onset + dt.
    assert kind == 'jam' and onset < detected <= onset + DT + bound + 2 * DT
    status = monitor.status()
    assert status.level == ERROR and status.message.startswith('jam detected at 1.0')


@pytest.mark.parametrize('direction', [1, -1])
def test_a_runaway_is_named_within_its_bound(direction):
    onset = 1.0
    run = truth('const:0.1', 'const:0', 1.3, [f'runaway={direction}@{onset}'])
    monitor, _ = monitored(run)
    kind, detected = monitor.failures[0]
    bound = (TH.runaway_residual_rad / P.max_slew_rate + 4 * P.servo_time_constant
             + 0.01 + TH.runaway_confirm_s)
    assert bound < 0.04  # the bound docs/prognostics.md states for the default actuator
    assert kind == 'runaway' and onset < detected <= onset + bound
    assert monitor.status().level == ERROR


@pytest.mark.parametrize('at, amplitude, hz', [('current', 0.002, 8.0),
                                               ('current', 0.004, 20.0),
                                               ('sensor', 0.002, 5.0)])
def test_an_oscillation_is_named_within_three_periods(at, amplitude, hz):
    onset = 2.0
    run = truth('sine:5deg,0.5@0', 'sine:20,0.2@0', 3.5,
                [f'oscillation_at={at}', f'oscillation_hz={hz}',
                 f'oscillation_amplitude={amplitude}@{onset}'])
    monitor, _ = monitored(run)
    (kind, detected), = monitor.failures
    assert kind == 'oscillation' and onset < detected <= onset + 3.0 / hz
    assert monitor.oscillation_hz == pytest.approx(hz, rel=0.1)
    assert 'oscillation detected' in monitor.status().message


MANOEUVRE = ('sine:5deg,0.5@0', 'sine:20,0.2@0', 30.0)


@pytest.mark.parametrize('name, value, verdict', [
    ('friction_factor', 2.7, 'degraded'),
    ('leakage_m3_per_s_pa', 8e-14, 'degraded'),
    ('valve_bias_a', 6e-4, 'degraded'),
    ('valve_bias_a', -1.5e-4, 'healthy'),
])
def test_a_slow_degradation_is_estimated_near_its_truth(name, value, verdict):
    assert value not in GRID[name]  # between two twins: the refinement is tested
    run = truth(*MANOEUVRE, [f'{name}={value}'])
    monitor, _ = monitored(run)
    assert monitor.failures == []
    status = monitor.status()
    estimate, deviation, identified, said = status.estimates[name]
    assert identified and said == verdict
    assert estimate == pytest.approx(value, rel=0.05)
    assert status.level == (WARN if verdict == 'degraded' else OK)


def test_two_degradations_at_once_are_both_found():
    run = truth(*MANOEUVRE, ['friction_factor=2.2', 'leakage_m3_per_s_pa=6e-14'])
    status = monitored(run)[0].status()
    for name, value in (('friction_factor', 2.2), ('leakage_m3_per_s_pa', 6e-14)):
        estimate, _, identified, verdict = status.estimates[name]
        assert identified and verdict == 'degraded'
        assert estimate == pytest.approx(value, rel=0.10)


def test_without_the_estimator_the_detectors_still_run():
    run = truth('ramp:0.2@0.2', 'const:0', 1.5, ['jam=true@1.0'])
    monitor, _ = monitored(run, estimate=False)
    assert monitor.twin.n == 1 and [k for k, _ in monitor.failures] == ['jam']
    assert monitor.status().estimates == {}


def test_a_sample_that_is_not_finite_or_a_bad_threshold_is_refused():
    monitor = HealthMonitor()
    with pytest.raises(ValueError, match='finite'):
        monitor.update(0.001, math.nan, 0.0, 0.0)
    with pytest.raises(ThresholdError, match='jam_window_s: must be a finite number > 0'):
        MonitorThresholds(jam_window_s=0.0)
    with pytest.raises(ThresholdError, match='residual_error_rad: must be >= residual_warn'):
        TH.replace(residual_error_rad=0.001)
    with pytest.raises(ThresholdError, match='jam_speed: not a threshold'):
        TH.replace(jam_speed=1.0)


def test_the_monitor_runs_from_the_runtime_dependencies_alone():
    # scipy, cma and progpy are eha_identify's (the health extra): with them made
    # unimportable (None in sys.modules), the command, the node and a monitor still work.
    code = ("import sys; sys.modules.update(dict.fromkeys(('scipy', 'cma', 'progpy')))\n"
            'import eha_ros.cli.monitor as cli, eha_ros.ros.monitor_node\n'
            "setup = cli.monitor_setup(cli.build_parser().parse_args(['--params', "
            "'aircraft.yaml', '--actuator', 'rudder']))\n"
            'from eha_ros.health.monitor import HealthMonitor\n'
            "monitor = HealthMonitor(setup['params']['rudder'])\n"
            'for k in range(1, 600): monitor.update(k * 1e-3, 0.01, 0.0, 0.0)\n'
            'print(monitor.status().time_s)')
    done = subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, timeout=120, env=dict(os.environ, PYTHONPATH=REPO))
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == pytest.approx(0.599)


def test_the_page_lists_every_threshold_with_its_default():
    with open(os.path.join(REPO, 'docs', 'prognostics.md'), encoding='utf-8') as stream:
        page = stream.read()
    for name, value in TH.as_dict().items():
        assert f'| `{name}` | {value:g} | {THRESHOLD_INFO[name]} |' in page, name
