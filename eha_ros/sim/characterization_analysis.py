"""Signal analysis of acceptance-test records: sine fits, crossings, step figures, loops.

Pure functions on sampled records (numpy arrays), no knowledge of the actuator or of
how the record was obtained, so the same figures come out of a model run and of a live
actuator. Angles are in whatever unit the caller uses (the procedures pass degrees).
"""

import math

import numpy as np

__all__ = ['crossing', 'fit_sine', 'hysteresis_width', 'max_window_slope', 'step_figures']


def fit_sine(times_s: np.ndarray, values: np.ndarray, frequency_hz: float,
             harmonics: int = 5) -> complex:
    """Least-squares fit of ``a*sin(w*t) + b*cos(w*t) + c + d*t + harmonics``; return ``a + 1j*b``.

    The returned phasor ``G*exp(1j*phi)`` is the response ``G*sin(w*t + phi)`` at the
    excitation frequency ``w = 2*pi*frequency_hz``, with the mean and a linear drift
    (a slowly settling integrator, creep under friction) removed. Over whole periods
    the harmonics that the nonlinearities create (rate limit, stick-slip) are orthogonal
    to the fundamental, but not to the drift term: they are fitted too (up to
    ``harmonics`` times w) so that they cannot leak into it. Only the harmonics below
    the Nyquist frequency of the sampling: one at or above it is sampled as a lower
    frequency (as the fundamental itself, for 3*f = 1/dt - f), and fitting it would
    take part of the fundamental away.
    """
    w = 2.0 * math.pi * frequency_hz
    t = np.asarray(times_s, dtype=float)
    span = t[-1] - t[0] if len(t) > 1 else 1.0
    nyquist_hz = 0.5 * (len(t) - 1) / span if len(t) > 1 else math.inf
    columns = [np.sin(w * t), np.cos(w * t), np.ones_like(t), (t - t[0]) / span]
    for n in range(2, harmonics + 1):
        if n * frequency_hz < nyquist_hz:
            columns += [np.sin(n * w * t), np.cos(n * w * t)]
    coefficients = np.linalg.lstsq(np.column_stack(columns), np.asarray(values, dtype=float),
                                   rcond=None)[0]
    return complex(coefficients[0], coefficients[1])


def crossing(x: np.ndarray, y: np.ndarray, level: float, log_x: bool = True) -> float:
    """Return the first ``x`` where ``y`` falls through ``level``, interpolated; else None.

    ``y`` is sampled at increasing ``x``; the interpolation is linear in ``y`` and in
    ``log(x)`` (``log_x``) as on a Bode plot. None when ``y`` starts below ``level``
    (no crossing from above) or never reaches it.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(y) == 0 or y[0] < level:
        return None
    for i in range(1, len(y)):
        if y[i] < level:
            fraction = (y[i - 1] - level) / (y[i - 1] - y[i])
            if log_x:
                return float(math.exp(math.log(x[i - 1])
                                      + fraction * (math.log(x[i]) - math.log(x[i - 1]))))
            return float(x[i - 1] + fraction * (x[i] - x[i - 1]))
    return None


def max_window_slope(times_s: np.ndarray, values: np.ndarray, window_s: float,
                     sign: float = 1.0) -> float:
    """Return the largest ``sign*(y(t + window) - y(t))/window`` over the record.

    The sustained rate of a slew: a finite difference over ``window_s`` smooths noise
    and a single late sample, and equals the speed where the speed is constant.
    """
    t = np.asarray(times_s, dtype=float)
    y = np.asarray(values, dtype=float)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    lag = max(1, int(round(window_s / dt)))
    if lag >= len(y):
        raise ValueError(f'the record ({len(y)} samples) is shorter than the window')
    return float(np.max(sign * (y[lag:] - y[:-lag]) / (t[lag:] - t[:-lag])))


def step_figures(times_s: np.ndarray, values: np.ndarray, start: float, target: float,
                 settling_band: float) -> dict:
    """Return rise time, overshoot, settling time and final error of a step response.

    ``times_s`` start at the step (t = 0 is when the command changed), ``values`` are
    the response, ``start`` and ``target`` the commanded levels before and after.

    - ``rise_time_s``: from 10 % to 90 % of the commanded change (None if never reached);
    - ``overshoot_pct``: the largest excursion beyond the target, in % of the change;
    - ``settling_time_s``: the last time outside ``target +- settling_band*|change|``
      (None if the record ends outside the band);
    - ``steady_state_error``: ``|target - value|`` at the end of the record, which with
      dry friction includes the stick-slip dead band.
    """
    t = np.asarray(times_s, dtype=float)
    y = (np.asarray(values, dtype=float) - start) / (target - start)
    figures = {'rise_time_s': None, 'overshoot_pct': float(max(0.0, np.max(y) - 1.0) * 100.0),
               'settling_time_s': None,
               'steady_state_error': float(abs(target - values[-1]))}
    above_10 = np.nonzero(y >= 0.1)[0]
    above_90 = np.nonzero(y >= 0.9)[0]
    if len(above_10) and len(above_90):
        figures['rise_time_s'] = float(_level_time(t, y, 0.9, above_90[0])
                                       - _level_time(t, y, 0.1, above_10[0]))
    outside = np.nonzero(np.abs(y - 1.0) > settling_band)[0]
    if len(outside) == 0:
        figures['settling_time_s'] = 0.0
    elif outside[-1] < len(y) - 1:
        figures['settling_time_s'] = float(t[outside[-1] + 1])
    return figures


def _level_time(t, y, level, index):
    """Time at which ``y`` reaches ``level`` between samples ``index - 1`` and ``index``."""
    if index == 0:
        return t[0]
    fraction = (level - y[index - 1]) / (y[index] - y[index - 1])
    return t[index - 1] + fraction * (t[index] - t[index - 1])


def hysteresis_width(command: np.ndarray, response: np.ndarray, amplitude: float,
                     central_fraction: float = 0.8) -> float:
    """Return the widest gap between the falling and rising branches of a triangle loop.

    ``command`` is one full triangle period from its maximum ``+amplitude`` down to
    ``-amplitude`` and back up; ``response`` the position. Both branches are
    interpolated on command levels within the central ``central_fraction`` of the range
    (the turn-arounds excluded) and the largest ``response_falling - response_rising``
    is the loop width (the response lags the command in both directions).
    """
    command = np.asarray(command, dtype=float)
    response = np.asarray(response, dtype=float)
    turn = int(np.argmin(command))
    falling_c, falling_y = command[:turn + 1][::-1], response[:turn + 1][::-1]
    rising_c, rising_y = command[turn:], response[turn:]
    levels = np.linspace(-central_fraction * amplitude, central_fraction * amplitude, 201)
    falling = np.interp(levels, falling_c, falling_y)
    rising = np.interp(levels, rising_c, rising_y)
    return float(np.max(falling - rising))
