"""A flight's summary in numbers and its plot; a faulty flight against its healthy twin.

``summary(run)`` gives the figures ``eha_flight`` prints: the bank and pitch tracking
errors (RMS and peak, at the law's updates, and settled: the largest over the last
``SETTLE_WINDOW_S`` of each hold of the reference), each surface's travel and peak rate, each
actuator's peak hinge load against its stall torque. ``fault_effects(faulty, healthy)``
states each fault's effect: per faulted actuator its travel and peak rate in both runs,
the tracking errors, the time to reach 90 % of the first bank or pitch reference step,
and, for an oscillatory failure, the yaw rate's amplitude at the oscillation frequency.
``plot_flight`` draws the aircraft's response, the surfaces and the hinge loads (the
healthy run dashed beside a faulty one).
"""

import math
from typing import Dict, List, Optional

import numpy as np

from .loop import FlightRun

__all__ = ['fault_effects', 'format_effects', 'format_summary', 'plot_flight',
           'settled_error', 'SETTLE_WINDOW_S', 'step_times', 'summary']

# The end of each hold of a reference where its error counts as settled [s].
SETTLE_WINDOW_S = 1.0


def _errors(run: FlightRun, axis: str):
    error = np.degrees(run.law_output(f'{axis}_rad') - run.law_output(f'{axis}_ref_rad'))
    return float(np.sqrt(np.mean(error ** 2))), float(np.max(np.abs(error)))


def settled_error(run: FlightRun, axis: str, window_s: float = SETTLE_WINDOW_S) -> float:
    """Return the largest tracking error [deg] over the last ``window_s`` of each hold.

    A hold of the reference lasts from one of its changes to the next (or the run's
    start or end); a hold shorter than ``window_s`` counts whole.
    """
    ref = run.law_output(f'{axis}_ref_rad')
    error = np.abs(run.law_output(f'{axis}_rad') - ref)
    changes = list(np.flatnonzero(np.abs(np.diff(ref)) > 1e-9) + 1)
    window = max(1, int(round(window_s / run.dt)))
    worst = 0.0
    for start, end in zip([0] + changes, changes + [len(ref)]):
        worst = max(worst, float(np.max(error[max(start, end - window):end])))
    return math.degrees(worst)


def summary(run: FlightRun) -> Dict[str, object]:
    """Return the figures of one flight (angles in deg, rates in deg/s, loads in N*m)."""
    figures = {}
    for axis in ('bank', 'pitch'):
        figures[f'{axis}_rms_error_deg'], figures[f'{axis}_peak_error_deg'] = _errors(run, axis)
        figures[f'{axis}_settled_error_deg'] = settled_error(run, axis)
    surfaces = {}
    for i, name in enumerate(run.names):
        angle = np.degrees(run.true_angle[:, i])
        load = run.load[:, i]
        peak = float(np.max(np.abs(load)))
        surfaces[name] = {
            'min_deg': float(angle.min()), 'max_deg': float(angle.max()),
            'peak_rate_deg_s': float(np.max(np.abs(np.degrees(run.velocity[:, i])))),
            'peak_load_nm': peak, 'stall_torque_nm': float(run.stall_torque[i]),
            'peak_load_of_stall': peak / float(run.stall_torque[i])}
    figures['surfaces'] = surfaces
    figures['model_s_per_wall_s'] = (len(run.t) * run.dt / run.wall_time_s
                                     if run.wall_time_s > 0 else math.inf)
    return figures


def format_summary(run: FlightRun, figures: Optional[Dict] = None) -> List[str]:
    """Return the summary's lines."""
    figures = figures or summary(run)
    lines = [f"  bank error: RMS {figures['bank_rms_error_deg']:.2f} deg, peak "
             f"{figures['bank_peak_error_deg']:.2f} deg; pitch error: RMS "
             f"{figures['pitch_rms_error_deg']:.2f} deg, peak "
             f"{figures['pitch_peak_error_deg']:.2f} deg"]
    for name, s in figures['surfaces'].items():
        lines.append(f"  {name:15s} travel {s['min_deg']:7.2f} .. {s['max_deg']:6.2f} deg, "
                     f"peak rate {s['peak_rate_deg_s']:6.1f} deg/s, peak hinge load "
                     f"{s['peak_load_nm']:5.1f} N*m = {100 * s['peak_load_of_stall']:4.1f} % "
                     f"of stall ({s['stall_torque_nm']:.1f} N*m)")
    return lines


def step_times(run: FlightRun, axis: str) -> List[Optional[float]]:
    """Return, per step of the reference, the time [s] until 90 % of it (None: never).

    Within the step's hold (until the reference changes again or the run ends).
    """
    ref = run.law_output(f'{axis}_ref_rad')
    value = run.law_output(f'{axis}_rad')
    changes = np.flatnonzero(np.abs(np.diff(ref)) > 1e-9) + 1
    ends = list(changes[1:]) + [len(ref)]
    times = []
    for start, end in zip(changes, ends):
        before, target = ref[start - 1], ref[start]
        moved = (value[start:end] - before) * np.sign(target - before)
        reached = np.flatnonzero(moved >= 0.9 * abs(target - before))
        times.append(float(reached[0] * run.dt) if len(reached) else None)
    return times


def _amplitude_at(run: FlightRun, values: np.ndarray, hz: float, start_s: float) -> float:
    """Return the amplitude of ``values`` (sampled at ``run.state_t``) at ``hz`` after start."""
    t = run.state_t
    keep = t >= start_s
    t, v = t[keep], values[keep] - np.mean(values[keep])
    if len(t) < 4:
        return 0.0
    phase = 2.0 * math.pi * hz * t
    return float(2.0 * abs(np.mean(v * np.exp(-1j * phase))))


def fault_effects(faulty: FlightRun, healthy: FlightRun) -> Dict[str, object]:
    """Return the numbers that say what the faults did (faulty against healthy)."""
    effects: Dict[str, object] = {}
    for axis in ('bank', 'pitch'):
        effects[f'{axis}_rms_error_deg'] = (_errors(healthy, axis)[0], _errors(faulty, axis)[0])
        effects[f'{axis}_90pct_times_s'] = (step_times(healthy, axis),
                                            step_times(faulty, axis))
    actuators = {}
    for name, schedule in faulty.scenario.faults.items():
        i = faulty.names.index(name)
        start = min(event.time_s for event in schedule.events)
        after = faulty.t > start
        entry = {'from_s': start}
        for label, run in (('healthy', healthy), ('faulty', faulty)):
            angle = np.degrees(run.true_angle[after, i])
            entry[f'{label}_travel_deg'] = float(angle.max() - angle.min())
            entry[f'{label}_peak_rate_deg_s'] = float(
                np.max(np.abs(np.degrees(run.velocity[after, i]))))
        oscillation = [e for e in schedule.events if e.name == 'oscillation_hz']
        if oscillation:
            hz = float(oscillation[-1].value)
            entry['oscillation_hz'] = hz
            entry['yaw_rate_amplitude_deg_s'] = tuple(
                _amplitude_at(run, np.degrees(run.field('r_flu')), hz, start)
                for run in (healthy, faulty))
        actuators[name] = entry
    effects['actuators'] = actuators
    others = {}
    for i, name in enumerate(faulty.names):
        if name in faulty.scenario.faults:
            continue
        others[name] = tuple(float(np.max(np.abs(np.degrees(run.true_angle[:, i]))))
                             for run in (healthy, faulty))
    effects['other_peak_deflection_deg'] = others
    return effects


def _pair(values, unit, digits=2):
    def text(v):
        return 'never' if v is None else f'{v:.{digits}f}'
    return f'{text(values[0])} -> {text(values[1])} {unit}'


def format_effects(effects: Dict[str, object]) -> List[str]:
    """Return the lines stating the faults' effects (healthy -> faulty)."""
    lines = ['  fault effects (healthy -> faulty):',
             '    bank error RMS ' + _pair(effects['bank_rms_error_deg'], 'deg')
             + '; pitch error RMS ' + _pair(effects['pitch_rms_error_deg'], 'deg'),
             ]
    for axis in ('bank', 'pitch'):
        healthy, faulty = effects[f'{axis}_90pct_times_s']
        if healthy:
            lines.append(f'    time to 90 % of each {axis} reference step: '
                         + ', '.join(_pair(pair, 's') for pair in zip(healthy, faulty)))
    for name, entry in effects['actuators'].items():
        line = (f"    {name} (from {entry['from_s']:g} s): travel "
                + _pair((entry['healthy_travel_deg'], entry['faulty_travel_deg']), 'deg')
                + ', peak rate '
                + _pair((entry['healthy_peak_rate_deg_s'], entry['faulty_peak_rate_deg_s']),
                        'deg/s', 1))
        if 'yaw_rate_amplitude_deg_s' in entry:
            line += (f", yaw rate at {entry['oscillation_hz']:g} Hz "
                     + _pair(entry['yaw_rate_amplitude_deg_s'], 'deg/s', 3))
        lines.append(line)
    moved = ', '.join(f'{name} ' + _pair(values, 'deg', 1)
                      for name, values in effects['other_peak_deflection_deg'].items()
                      if max(values) > 0.05)
    if moved:
        lines.append('    peak deflection of the others: ' + moved)
    return lines


def plot_flight(path: str, run: FlightRun, healthy: Optional[FlightRun] = None,
                title: str = '') -> None:
    """Write a PNG: bank and pitch with references, yaw rate, surfaces, hinge loads.

    With ``healthy``, that run is drawn dashed under ``run`` (the faulty one).
    """
    from ..sim.figures import _DPI, _figure, _legend
    figure, (attitude, yaw, surface, load) = _figure(4, (1.4, 0.8, 1.2, 1.2),
                                                     title or run.scenario.name)
    runs = [(healthy, '--', 0.9, ' healthy')] if healthy is not None else []
    runs.append((run, '-', 1.4, ''))
    for flight, style, width, suffix in runs:
        t = flight.t
        attitude.plot(t, np.degrees(flight.law_output('bank_rad')), color='C0', ls=style,
                      lw=width, label='bank' + suffix)
        attitude.plot(t, np.degrees(flight.law_output('pitch_rad')), color='C1', ls=style,
                      lw=width, label='pitch' + suffix)
        yaw.plot(flight.state_t, np.degrees(flight.field('r_flu')), color='C2', ls=style,
                 lw=width, label='yaw rate (FLU z)' + suffix)
        for i, name in enumerate(flight.names):
            if suffix and name not in run.scenario.faults:
                continue
            color = f'C{i % 10}'
            surface.plot(t, np.degrees(flight.true_angle[:, i]), color=color, ls=style,
                         lw=width, label=name + suffix)
            load.plot(t, flight.load[:, i], color=color, ls=style, lw=width,
                      label=name + suffix)
    attitude.plot(run.t, np.degrees(run.law_output('bank_ref_rad')), color='0.4', ls=':',
                  lw=1.0, label='bank reference')
    attitude.plot(run.t, np.degrees(run.law_output('pitch_ref_rad')), color='0.6', ls=':',
                  lw=1.0, label='pitch reference')
    stall = float(np.min(run.stall_torque))
    for sign in (1, -1):
        load.axhline(sign * stall, color='k', lw=0.8, ls='-.')
    load.text(run.t[0], stall, ' stall', va='bottom', fontsize=8)
    attitude.set_ylabel('attitude [deg]')
    yaw.set_ylabel('yaw rate [deg/s]')
    surface.set_ylabel('surface θ [deg]')
    load.set_ylabel('hinge load TLD [N·m]')
    for ax in (attitude, yaw, surface, load):
        _legend(ax)
    figure.savefig(path, dpi=_DPI)
