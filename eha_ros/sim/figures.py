"""PNG figures: a single run, the paper's Fig. 1 (inertia sweep) and Fig. 4 claims, faults.

matplotlib is imported only when a figure is drawn, and through its object-oriented API
with the Agg canvas (no pyplot, no display, no global backend change).
"""

import math
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from .fault_schedule import FaultSchedule
from .scenario import load_scenario, Scenario
from .simulation import run_metrics, simulate, SimulationResult
from .. import make_model
from ..model.parameters import EhaParameters, preset

__all__ = ['FAULT_CASES', 'FAULT_ONSET_S', 'FIGURE_SCENARIO', 'INERTIAS_KG_M2', 'fault_effects',
           'fig4', 'inertia_sweep', 'plot_run', 'run_models']

FIGURE_SCENARIO = 'paper_fig4'
# The inertias J [kg*m^2] of the paper's Fig. 1 claim.
INERTIAS_KG_M2 = (1e-4, 1e-3, 1e-2, 1e-1, 1.0)
# The faults of the catalogue as the faults figure injects them, from FAULT_ONSET_S [s]
# (after the step has settled, before the load): label -> fault specs
# (``fault_schedule``).
FAULT_ONSET_S = 0.3
_AT = f'@{FAULT_ONSET_S:g}'
FAULT_CASES = {
    'friction ×5 (ramp 0.3 s)': (f'friction_factor=5{_AT}~0.3',),
    'jam': (f'jam=true{_AT}',),
    'runaway +1': (f'runaway=1{_AT}',),
    'spool stuck': (f'spool_stuck=true{_AT}',),
    'valve bias 2 mA': (f'valve_bias_a=0.002{_AT}',),
    'torque motor ×0.2': (f'torque_motor_factor=0.2{_AT}',),
    'supply ×0.15': (f'supply_factor=0.15{_AT}',),
    'leakage (GP halved)': (f'leakage_m3_per_s_pa=1.45e-13{_AT}',),
    'OFC liquid, current 3 mA 5 Hz': ('oscillation_hz=5', f'oscillation_amplitude=0.003{_AT}'),
    'OFC solid, sensor 2° 3 Hz': ('oscillation_hz=3', 'oscillation_at=sensor',
                                  'oscillation_mode=solid',
                                  f'oscillation_amplitude=0.035{_AT}'),
    'sensor bias 2°': (f'sensor_bias_rad=0.035{_AT}',),
    'sensor drift 5°/s': (f'sensor_drift_rad_per_s=0.087{_AT}',),
    'sensor noise 0.3°': (f'sensor_noise_rad=0.005{_AT}',),
    'sensor frozen': (f'sensor_frozen=true{_AT}',),
    'bypass': (f'bypass=true{_AT}',),
}
_PRESET_COLORS = {'reversible': 'tab:blue', 'irreversible': 'tab:red'}
_DPI = 120
_WIDTH_IN = 11
WIDTH_PX = _WIDTH_IN * _DPI  # the width of a figure in its PNG [px]


def _figure(rows, height_ratios, title):
    """Return a figure and its ``rows`` stacked axes sharing the time axis."""
    from matplotlib.figure import Figure
    figure = Figure(figsize=(_WIDTH_IN, 2.2 * sum(height_ratios) + 0.8), layout='constrained')
    axes = figure.subplots(rows, 1, sharex=True, height_ratios=height_ratios)
    figure.suptitle(title, fontsize=13)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('time t [s]')
    return figure, axes


def _legend(ax):
    """Put the legend of ``ax`` outside, right of the plot, so it never hides a curve."""
    ax.legend(fontsize=9, loc='center left', bbox_to_anchor=(1.01, 0.5), frameon=False)


def plot_run(result: SimulationResult, path: str, title: str = 'eha_sim run') -> None:
    """Write a PNG of one ``SimulationResult``: angle, velocity, torques, pressure.

    Panels: the true angle theta, the measured angle (what the position sensor reads, the
    outputs table's ``measured_angle``) and command Com [deg]; velocity omega [deg/s];
    torques T12, TFR and TLD [N*m]; pressure P12 [MPa], shaded where friction holds the
    actuator (stuck).
    """
    figure, (angle_ax, speed_ax, torque_ax, pressure_ax) = _figure(4, (1.4, 1, 1, 1), title)
    t = result.t
    angle_ax.plot(t, np.degrees(result.command), color='0.5', ls='--', lw=1.2,
                  label='command Com')
    angle_ax.plot(t, np.degrees(result.angle), color='tab:blue', lw=1.6,
                  label='true angle θ')
    angle_ax.plot(t, np.degrees(result.measured_angle), color='tab:cyan', ls=':', lw=1.4,
                  label='measured angle')
    angle_ax.set_ylabel('angle [deg]')
    _legend(angle_ax)
    speed_ax.plot(t, np.degrees(result.velocity), color='tab:green', lw=1.2)
    speed_ax.set_ylabel('velocity ω [deg/s]')
    for values, label, color in ((result.motor_torque, 'motor T12 = Disp·P12', 'tab:blue'),
                                 (result.friction_torque, 'friction TFR', 'tab:orange'),
                                 (result.load_torque, 'load TLD', 'tab:red')):
        torque_ax.plot(t, values, color=color, lw=1.2, label=label)
    torque_ax.set_ylabel('torque [N·m]')
    _legend(torque_ax)
    pressure_ax.plot(t, result.pressure / 1e6, color='tab:purple', lw=1.2,
                     label='pressure P12')
    pressure_ax.fill_between(t, 0, 1, where=result.stuck, step='pre', color='0.6', alpha=0.3,
                             lw=0, transform=pressure_ax.get_xaxis_transform(),
                             label='stuck (friction holds)')
    pressure_ax.set_ylabel('P12 [MPa]')
    _legend(pressure_ax)
    figure.savefig(path, dpi=_DPI)


def run_models(case: Scenario, params: EhaParameters,
               models: Sequence[str] = ('first_order', 'second_order')
               ) -> Dict[str, SimulationResult]:
    """Run ``case`` (a ``Scenario``) with ``params`` on each model: {name: result}."""
    return {name: simulate(make_model(name, params, case.dt_s), case.command, case.load,
                           case.duration_s) for name in models}


def _draw_inputs(ax, result):
    ax.plot(result.t, result.load_torque, color='tab:red', lw=1.2)
    ax.set_ylabel('load TLD [N·m]')


def inertia_sweep(path: str, case: Optional[Scenario] = None,
                  inertias_kg_m2: Sequence[float] = INERTIAS_KG_M2) -> Dict[float, float]:
    """Write the Fig. 1 claim: first vs second order over inertias; return max |dtheta|.

    ``case`` is the test ``Scenario`` (default paper_fig4, the 20 deg step with the 2 Hz
    10 N*m load from 0.5 s). The first-order model ignores J (one curve); the
    second-order model is run at each J. Return ``{J: max |theta2 - theta1| [rad]}``.
    """
    case = case or load_scenario(FIGURE_SCENARIO)
    params = case.params()
    first = run_models(case, params, ('first_order',))['first_order']
    figure, (angle_ax, diff_ax, load_ax) = _figure(3, (1.6, 1.3, 0.6), (
        f'First- vs second-order model over inertia J ({case.name}, {case.preset})'))
    angle_ax.plot(first.t, np.degrees(first.command), color='0.6', ls=':', lw=1.2,
                  label='command')
    colors = _colors(len(inertias_kg_m2))
    differences = {}
    for inertia, color in zip(inertias_kg_m2, colors):
        second = run_models(case, params.replace(inertia_kg_m2=inertia),
                            ('second_order',))['second_order']
        difference = np.abs(second.angle - first.angle)
        differences[inertia] = float(np.max(difference))
        label = f'2nd order, J = {inertia:g} kg·m²'
        angle_ax.plot(second.t, np.degrees(second.angle), color=color, lw=1.4, label=label)
        diff_ax.plot(second.t, np.maximum(np.degrees(difference), 1e-6), color=color, lw=1.2,
                     label=f'J = {inertia:g} kg·m²: max {math.degrees(differences[inertia]):.3g}°')
    angle_ax.plot(first.t, np.degrees(first.angle), color='black', ls='--', lw=1.6,
                  label='1st order (independent of J)')
    angle_ax.set_ylabel('angle θ [deg]')
    _legend(angle_ax)
    diff_ax.set_yscale('log')
    diff_ax.set_ylim(1e-5, None)
    diff_ax.set_ylabel('|θ2nd − θ1st| [deg]')
    _legend(diff_ax)
    _draw_inputs(load_ax, first)
    figure.savefig(path, dpi=_DPI)
    return differences


def _colors(n):
    from matplotlib import colormaps
    return colormaps['viridis'](np.linspace(0.0, 0.85, n))


def fig4(path: str, case: Optional[Scenario] = None
         ) -> Dict[Tuple[str, str], SimulationResult]:
    """Write the Fig. 4 claim: the test case, first vs second order, both presets.

    ``case`` is the test ``Scenario`` (default paper_fig4); its parameters apply on top of
    each preset. Panels: angle [deg], tracking error Com - theta [deg], load [N*m].
    Return ``{(preset, model): SimulationResult}``.
    """
    case = case or load_scenario(FIGURE_SCENARIO)
    results = {}
    for name in _PRESET_COLORS:
        for model, result in run_models(case, preset(name, **case.parameters)).items():
            results[name, model] = result
    figure, (angle_ax, error_ax, load_ax) = _figure(3, (1.5, 1.3, 0.6), (
        f'Step under sinusoidal load ({case.name}): first vs second order, '
        'reversible and irreversible'))
    any_result = next(iter(results.values()))
    angle_ax.plot(any_result.t, np.degrees(any_result.command), color='0.6', ls=':', lw=1.2,
                  label='command')
    for (name, model), result in results.items():
        color = _PRESET_COLORS[name]
        style = ({'lw': 3.0, 'alpha': 0.45} if model == 'second_order'
                 else {'lw': 1.2, 'ls': '--'})
        label = f'{name}, {model.replace("_", " ")}'
        angle_ax.plot(result.t, np.degrees(result.angle), color=color, label=label, **style)
        error_ax.plot(result.t, np.degrees(result.command - result.angle), color=color,
                      label=label, **style)
    angle_ax.set_ylabel('angle θ [deg]')
    _legend(angle_ax)
    error_ax.set_ylabel('error Com − θ [deg]\n(zoomed)')
    error_ax.set_ylim(*_zoom_limits(results))
    _draw_inputs(load_ax, any_result)
    figure.savefig(path, dpi=_DPI)
    return results


def _zoom_limits(results):
    """Error-axis limits [deg] that show the tracking ripple once the step has settled."""
    errors = []
    for result in results.values():
        settle_time_s = run_metrics(result).settle_time_s
        settled = result.t >= (settle_time_s if settle_time_s is not None else 0.0)
        errors.append(np.degrees(result.command - result.angle)[settled])
    errors = np.concatenate(errors)
    low, high = float(np.min(errors)), float(np.max(errors))
    margin = max(0.15 * (high - low), 0.05)
    return low - margin, high + margin


def fault_effects(path: str, case: Optional[Scenario] = None) -> Dict[str, float]:
    """Write each fault of ``FAULT_CASES`` on the test case beside the healthy run.

    ``case`` is the test ``Scenario`` (default paper_fig4: the 20 deg step, then the
    2 Hz 10 N*m load from 0.5 s), run on its model with each fault injected at
    ``FAULT_ONSET_S`` on top of the case's own faults. One panel per fault: the command,
    the healthy angle and the faulted one [deg]; for a sensor fault the measured angle
    too. Return ``{label: max |theta - theta_healthy| [rad]}``.
    """
    case = case or load_scenario(FIGURE_SCENARIO)
    params = case.params()

    def run(schedule):
        return simulate(make_model(case.model, params, case.dt_s), case.command, case.load,
                        case.duration_s, schedule)
    healthy = run(case.faults)
    from matplotlib.figure import Figure
    columns = 3
    rows = math.ceil(len(FAULT_CASES) / columns)
    figure = Figure(figsize=(15, 2.5 * rows + 0.8), layout='constrained')
    axes = figure.subplots(rows, columns, sharex=True, squeeze=False).ravel()
    figure.suptitle(f'The fault catalogue on {case.name} ({case.model}, {case.preset}): each '
                    f'fault injected at {FAULT_ONSET_S:g} s beside the healthy run',
                    fontsize=13)
    differences = {}
    for ax, (label, specs) in zip(axes, FAULT_CASES.items()):
        result = run(FaultSchedule(case.faults.events + FaultSchedule.parse(specs).events))
        differences[label] = float(np.max(np.abs(result.angle - healthy.angle)))
        ax.plot(result.t, np.degrees(result.command), color='0.6', ls=':', lw=1.0,
                label='command')
        ax.plot(healthy.t, np.degrees(healthy.angle), color='black', ls='--', lw=1.0,
                label='healthy θ')
        ax.plot(result.t, np.degrees(result.angle), color='tab:red', lw=1.4,
                label='faulted θ (true)')
        measured = getattr(result, 'measured_angle', None)  # once an output of the table
        if measured is not None and np.any(measured != result.angle):
            ax.plot(result.t, np.degrees(measured), color='tab:blue', lw=0.8, alpha=0.7,
                    label='faulted, measured')
        ax.axvline(FAULT_ONSET_S, color='tab:orange', lw=0.8)
        ax.set_title(label, fontsize=10)
        ax.grid(True, alpha=0.3)
    for ax in axes[len(FAULT_CASES):]:
        ax.set_visible(False)
    for ax in axes[::columns]:
        ax.set_ylabel('angle [deg]')
    for ax in axes[-columns:]:
        ax.set_xlabel('time t [s]')
    handles = {}
    for ax in axes[:len(FAULT_CASES)]:
        for handle, name in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(name, handle)
    figure.legend(list(handles.values()), list(handles), loc='outside lower center',
                  ncol=len(handles), frameon=False)
    figure.savefig(path, dpi=_DPI)
    return differences
