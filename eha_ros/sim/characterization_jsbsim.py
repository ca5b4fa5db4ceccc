"""The equivalent signal-level actuator fitted to the acceptance results, as JSBSim XML.

JSBSim's ``FGActuator`` applies, in this order, a first-order lag ``C1/(s + C1)``
(``<lag>``, C1 in 1/s, Tustin-discretised), a rate limit (``<rate_limit>``, units of the
output per s), a dead band around zero (``<deadband_width>``: the output is the input
less half the width, zero inside it) and a backlash (``<hysteresis_width>``: the output
moves only once the input is more than half the width away from it).

The fit, from the measured figures:

- ``lag``: the C1 whose ``C1/(jw + C1)`` best matches (least squares on the complex
  response) the measured frequency response at the chosen amplitude, over the
  frequencies up to its -3 dB bandwidth (where a first-order lag can describe it);
- ``rate_limit``: the slower of the two measured no-load rates;
- ``hysteresis_width``: the measured loop width of the slow triangle (stick-slip and
  the friction offset of each direction). A backlash of width h needs a command
  reversal of h before the output moves: the measured reversal threshold should be
  close to it (0.2 against 0.21 deg with the defaults), a consistency check;
- ``deadband_width``: twice the measured resolution (the smallest step in the same
  direction that moves the actuator): JSBSim's dead band needs a command of half its
  width from neutral before the output moves. 0 when the resolution is below the
  smallest step tried (the first-order model keeps creeping, so it has none).
"""

import math
from typing import Optional, Sequence

import numpy as np

from .characterization import Results

__all__ = ['fit_actuator', 'fit_lag_per_s', 'jsbsim_actuator_xml']


def fit_lag_per_s(frequencies_hz: Sequence[float], gain: Sequence[float],
                  phase_deg: Sequence[float], up_to_hz: Optional[float] = None) -> float:
    """Return the C1 [1/s] of the first-order lag that best fits the response."""
    f = np.asarray(frequencies_hz, dtype=float)
    measured = np.asarray(gain) * np.exp(1j * np.radians(phase_deg))
    keep = f <= (up_to_hz if up_to_hz else f[-1])
    if np.count_nonzero(keep) < 2:
        keep = np.ones_like(f, dtype=bool)
    w = 2.0 * math.pi * f[keep]
    target = measured[keep]
    candidates = np.geomspace(0.5, 2000.0, 4000)
    errors = [np.sum(np.abs(c / (1j * w + c) - target) ** 2) for c in candidates]
    best = int(np.argmin(errors))
    # Refine around the best grid point by golden-section search.
    low, high = candidates[max(best - 1, 0)], candidates[min(best + 1, len(candidates) - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(60):
        a, b = high - ratio * (high - low), low + ratio * (high - low)
        if (np.sum(np.abs(a / (1j * w + a) - target) ** 2)
                < np.sum(np.abs(b / (1j * w + b) - target) ** 2)):
            high = b
        else:
            low = a
    return float(0.5 * (low + high))


def fit_actuator(results: Results, amplitude_deg: Optional[float] = None) -> dict:
    """Return the fitted ``lag_per_s``, ``rate_limit_deg_s``, dead band and hysteresis [deg].

    ``amplitude_deg`` picks the frequency-response curve for the lag (default: the
    amplitude of those measured closest to 1 deg). A figure the results lack is None.
    """
    fit = {'lag_per_s': None, 'rate_limit_deg_s': None, 'deadband_width_deg': None,
           'hysteresis_width_deg': None, 'amplitude_deg': None}
    if results.frequency:
        if amplitude_deg is None:
            amplitude_deg = min(results.frequency, key=lambda a: abs(math.log(a)))
        curve = results.frequency[amplitude_deg]
        bandwidth = results.figures.get(f'bandwidth_hz_at_{amplitude_deg:g}deg')
        up_to = bandwidth.value if bandwidth is not None and not bandwidth.bound else None
        fit['lag_per_s'] = fit_lag_per_s(curve['frequencies_hz'], curve['gain'],
                                         curve['phase_deg'], up_to)
        fit['amplitude_deg'] = amplitude_deg
    figures = results.figures
    if 'no_load_rate_deg_s' in figures:
        fit['rate_limit_deg_s'] = figures['no_load_rate_deg_s'].value
    if 'hysteresis_deg' in figures:
        fit['hysteresis_width_deg'] = figures['hysteresis_deg'].value
    resolution = figures.get('resolution_deg')
    if resolution is not None and resolution.value is not None:
        fit['deadband_width_deg'] = 0.0 if resolution.bound == '<' else 2.0 * resolution.value
    if 'threshold_deg' in figures:
        fit['reversal_threshold_deg'] = figures['threshold_deg'].value
    return fit


def jsbsim_actuator_xml(fit: dict, name: str = 'eha',
                        input_property: Optional[str] = None) -> str:
    """Return the fitted actuator as a JSBSim ``<actuator>`` element (degrees)."""
    input_property = input_property or f'fcs/{name}-cmd-deg'
    lines = [f'<actuator name="fcs/{name}-actuator">',
             '  <!-- fitted by eha_characterize; angles in deg, rate in deg/s -->',
             f'  <input>{input_property}</input>']
    if fit.get('lag_per_s'):
        lines.append(f'  <lag>{fit["lag_per_s"]:.4g}</lag>'
                     f'  <!-- C1 [1/s] of C1/(s+C1), fitted at {fit["amplitude_deg"]:g} deg -->')
    if fit.get('rate_limit_deg_s'):
        lines.append(f'  <rate_limit>{fit["rate_limit_deg_s"]:.4g}</rate_limit>')
    if fit.get('deadband_width_deg') is not None:
        lines.append(f'  <deadband_width>{fit["deadband_width_deg"]:.4g}</deadband_width>')
    if fit.get('hysteresis_width_deg') is not None:
        lines.append(f'  <hysteresis_width>{fit["hysteresis_width_deg"]:.4g}'
                     '</hysteresis_width>')
    lines += [f'  <output>fcs/{name}-pos-deg</output>', '</actuator>']
    return '\n'.join(lines)
