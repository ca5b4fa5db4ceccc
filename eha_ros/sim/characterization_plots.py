"""PNG figures of an acceptance run: Bode plot per amplitude, step response, hysteresis loop."""

import os
from typing import List, Optional

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from .characterization import Results  # noqa: E402

__all__ = ['plot_bode', 'plot_hysteresis', 'plot_step', 'write_plots']


def plot_bode(results: Results, path: str, reference: Optional[tuple] = None) -> None:
    """Write the Bode plot: gain [dB] and phase [deg] against frequency, one curve per amplitude.

    ``reference``: optional ``(label, frequencies_hz, complex response)`` drawn dashed
    (the linearised model).
    """
    figure, (gain_axis, phase_axis) = plt.subplots(2, 1, sharex=True, figsize=(8, 7))
    for amplitude, curve in sorted(results.frequency.items()):
        f = np.asarray(curve['frequencies_hz'])
        order = np.argsort(f)
        gain_db = 20.0 * np.log10(np.maximum(np.asarray(curve['gain']), 1e-12))
        label = f'{amplitude:g} deg'
        gain_axis.semilogx(f[order], gain_db[order], 'o-', markersize=3, label=label)
        phase_axis.semilogx(f[order], np.asarray(curve['phase_deg'])[order], 'o-',
                            markersize=3, label=label)
    if reference is not None:
        label, f, response = reference
        gain_axis.semilogx(f, 20.0 * np.log10(np.abs(response)), 'k--', linewidth=1,
                           label=label)
        phase_axis.semilogx(f, np.degrees(np.unwrap(np.angle(response))), 'k--',
                            linewidth=1, label=label)
    gain_axis.axhline(-3.0, color='grey', linewidth=0.8, linestyle=':')
    phase_axis.axhline(-90.0, color='grey', linewidth=0.8, linestyle=':')
    gain_axis.set_ylabel('gain |theta/Com| [dB]')
    phase_axis.set_ylabel('phase [deg]')
    phase_axis.set_xlabel('frequency [Hz]')
    gain_axis.set_title('Frequency response by sine dwell, one curve per amplitude')
    gain_axis.legend(loc='lower left', fontsize=8)
    for axis in (gain_axis, phase_axis):
        axis.grid(True, which='both', alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_step(results: Results, path: str) -> None:
    """Write the step response: position [deg] against time [s], with the settling band."""
    step = results.step
    figure, axis = plt.subplots(figsize=(8, 4.5))
    axis.plot(step['time_s'], step['response_deg'], label='position theta')
    axis.axhline(step['step_deg'], color='k', linestyle='--', linewidth=1, label='command')
    band = results.sequence.step_settling_band * step['step_deg']
    axis.axhspan(step['step_deg'] - band, step['step_deg'] + band, color='grey', alpha=0.2,
                 label=f'settling band +-{results.sequence.step_settling_band * 100:g} %')
    text = (f'rise {_s(step["rise_time_s"], "s")}, overshoot '
            f'{step["overshoot_pct"]:.3g} %, settling {_s(step["settling_time_s"], "s")}, '
            f'error {step["steady_state_error"]:.3g} deg')
    axis.set_title(f'{step["step_deg"]:g} deg step response: {text}', fontsize=10)
    axis.set_xlabel('time since the step [s]')
    axis.set_ylabel('position [deg]')
    axis.legend(loc='lower right')
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _s(value, unit):
    return '-' if value is None else f'{value:.3g} {unit}'


def plot_hysteresis(results: Results, path: str) -> None:
    """Write the command-position loop of the slow triangle (error against command)."""
    loop = results.hysteresis
    command = np.asarray(loop['command_deg'])
    response = np.asarray(loop['response_deg'])
    figure, axis = plt.subplots(figsize=(8, 4.5))
    turn = int(np.argmin(command))
    axis.plot(command[:turn + 1], response[:turn + 1] - command[:turn + 1],
              label='command falling')
    axis.plot(command[turn:], response[turn:] - command[turn:], label='command rising')
    axis.set_xlabel('command [deg]')
    axis.set_ylabel('position - command [deg]')
    axis.set_title(f'Hysteresis loop, +-{results.sequence.hysteresis_amplitude_deg:g} deg '
                   f'triangle of {results.sequence.hysteresis_period_s:g} s: width '
                   f'{loop["width_deg"]:.3g} deg', fontsize=10)
    axis.legend(loc='center right')
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def write_plots(results: Results, directory: str,
                reference: Optional[tuple] = None) -> List[str]:
    """Write ``bode.png``, ``step.png``, ``hysteresis.png`` (those measured); return paths."""
    os.makedirs(directory, exist_ok=True)
    written = []
    for name, measured, plot in (('bode', results.frequency, plot_bode),
                                 ('step', results.step, plot_step),
                                 ('hysteresis', results.hysteresis, plot_hysteresis)):
        if measured:
            path = os.path.join(directory, name + '.png')
            if name == 'bode':
                plot(results, path, reference)
            else:
                plot(results, path)
            written.append(path)
    return written
