"""The acceptance-test procedures (SAE ARP1281-style) and the figures they measure.

One continuous test sequence, played on a target (``characterization_target``) that
only accepts commands and loads, as a rig does: the procedures never reset the
actuator, each one brings it to its starting condition by commanding it.

- **frequency response**: sine dwell ``Com = A*sin(2*pi*f*t)`` at each amplitude A and
  frequency f; gain and phase at f fitted over whole periods after settling; per
  amplitude the -3 dB bandwidth, the -90 deg frequency and the phase lag at given
  frequencies. Amplitude matters: below the friction dead band the actuator hardly
  moves, above the slew rate (2*pi*f*A > rate) the response turns triangular and lags.
- **no-load rate**: a large step each way; the largest slope over a short window.
- **stall**: at a held deflection the opposing load is raised (ramped, then held) in
  trials, bisected, until the actuator can no longer hold: it is back-driven beyond a
  departure angle. The largest motor torque developed (JointState effort), including a
  last trial pushing further against the largest load, is the stall torque Disp*PSR;
  the load it fails at adds what friction helps to hold (never, if self-locking).
- **threshold and resolution** (the servo-valve definitions): after the actuator came to
  rest at 0, a command step of growing size; the threshold is the smallest step that
  produces detectable motion when it reverses the direction of the last motion (static
  friction and the friction offset of the approach to overcome), the resolution the
  same when it continues in the same direction.
- **hysteresis**: a slow triangle; the widest gap between the falling and rising
  branches of the command-position loop.
- **step response**: rise time (10-90 %), overshoot, settling time, steady-state error.
"""

from dataclasses import dataclass, field, fields
import math
from typing import Callable, Optional, TYPE_CHECKING, Union

import numpy as np

from .characterization_analysis import (crossing, fit_sine, hysteresis_width,
                                        max_window_slope, step_figures)

if TYPE_CHECKING:  # the targets are not imported at run time (LiveTarget needs rclpy)
    from .characterization_target import ModelTarget
    from ..ros.characterization_target import LiveTarget

__all__ = ['BYTES_PER_SAMPLE', 'Figure', 'MAX_SEGMENT_BYTES', 'PROCEDURES', 'Results',
           'Sequence', 'SequenceError', 'figure_names', 'run_sequence']

# In the order they run: the precise small-signal tests first, from rest; the stall
# trials, which wind the integrator up, last.
PROCEDURES = ('threshold', 'hysteresis', 'step', 'frequency', 'rate', 'stall')
DEG = math.pi / 180.0
# The memory one played segment may take [bytes], and what it takes per sample: the
# command, load and time arrays, the target's record and the Python floats it steps
# through. ``Sequence.check`` refuses a sequence whose longest segment exceeds it.
MAX_SEGMENT_BYTES = 2 ** 30
BYTES_PER_SAMPLE = 256
# The fewest samples a measurement window may have: the sine fit of the dwell (a sine,
# a cosine, a mean and a drift), the rate's slope window inside its hold, the threshold's
# creep window inside its settling.
_MIN_WINDOW_SAMPLES = 8
# The window [s] over which the threshold ladder measures the creep before each step.
_CREEP_S = 0.1


class SequenceError(ValueError):
    """A sequence setting that is unknown or out of range; the message names it.

    ``setting`` is the name of the setting (``frequencies_hz``), '' if several.
    """

    def __init__(self, message: str, setting: str = '') -> None:
        """Keep ``message`` and the ``setting`` it is about."""
        super().__init__(message)
        self.setting = setting


@dataclass(frozen=True)
class Sequence:
    """The settings of the test sequence (angles in deg, times in s, loads in N*m).

    ``procedures`` to run; sine dwell at each of ``amplitudes_deg`` and
    ``frequencies_hz``, settling ``max(settle_periods, settle_min_s*f)`` whole periods
    and fitting over the next ``max(measure_periods, measure_min_s*f)``; the phase lag
    reported at ``phase_lag_frequencies_hz``. Rate: a step ``rate_from_deg`` ->
    ``rate_to_deg`` and back, each held ``rate_hold_s``, the slope over
    ``rate_window_s``. Stall: at ``stall_deflection_deg`` each way, trials ramping the
    opposing load over ``stall_ramp_s`` and holding it ``stall_hold_s`` (then unloaded
    ``stall_recover_s``), bisected between 0 and ``stall_load_max_nm`` to a relative
    ``stall_tolerance``; a trial fails when the actuator is back-driven more than
    ``stall_departure_deg``; a last trial per direction under the largest load commands
    ``stall_push_deg`` further against it (the motor torque). Threshold and resolution:
    ``threshold_steps_deg`` from rest at 0 (approached from +-``threshold_preload_deg``,
    settled ``threshold_settle_s``), each held ``threshold_hold_s``; motion beyond
    ``threshold_detect_deg`` counts.
    Hysteresis: a +-``hysteresis_amplitude_deg`` triangle of ``hysteresis_period_s``.
    Step: ``step_deg`` held ``step_hold_s``, settling band ``step_settling_band``
    (fraction of the step).
    """

    procedures: tuple = PROCEDURES
    amplitudes_deg: tuple = (0.2, 1.0, 5.0, 15.0)
    frequencies_hz: tuple = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0,
                             7.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0)
    phase_lag_frequencies_hz: tuple = (1.0, 3.0)
    settle_periods: float = 1.0
    settle_min_s: float = 0.5
    measure_periods: float = 2.0
    measure_min_s: float = 1.0
    rate_from_deg: float = -25.0
    rate_to_deg: float = 25.0
    rate_hold_s: float = 0.5
    rate_window_s: float = 0.02
    stall_deflection_deg: float = 10.0
    stall_load_max_nm: float = 100.0
    stall_ramp_s: float = 0.5
    stall_hold_s: float = 0.5
    stall_recover_s: float = 1.0
    stall_departure_deg: float = 10.0
    stall_tolerance: float = 0.002
    stall_push_deg: float = 5.0
    threshold_steps_deg: tuple = (0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.12, 0.15,
                                  0.17, 0.2, 0.22, 0.25, 0.3, 0.4, 0.5)
    threshold_preload_deg: float = 1.0
    threshold_settle_s: float = 1.0
    threshold_hold_s: float = 0.5
    threshold_detect_deg: float = 0.002
    hysteresis_amplitude_deg: float = 2.0
    hysteresis_period_s: float = 10.0
    step_deg: float = 5.0
    step_hold_s: float = 1.5
    step_settling_band: float = 0.05

    @classmethod
    def from_dict(cls, values: dict) -> 'Sequence':
        """Return the defaults with ``values`` applied; unknown or bad values raise.

        :raises SequenceError: naming the setting.
        """
        known = {f.name: f for f in fields(cls)}
        changes = {}
        for name, value in (values or {}).items():
            if name not in known:
                raise SequenceError(f'sequence: unknown setting {name!r}; settings are '
                                    + ', '.join(known))
            default = known[name].default
            if isinstance(default, tuple):
                items = value if isinstance(value, (list, tuple)) else [value]
                if name == 'procedures':
                    unknown = [p for p in items if p not in PROCEDURES]
                    if unknown:
                        raise SequenceError(f'sequence.procedures: unknown {unknown[0]!r}; '
                                            f'procedures are {", ".join(PROCEDURES)}')
                    changes[name] = tuple(items)
                    continue
                changes[name] = tuple(_positive(f'sequence.{name}', v) for v in items)
                if not changes[name]:
                    raise SequenceError(f'sequence.{name}: must not be empty')
            elif name in ('rate_from_deg', 'rate_to_deg'):
                changes[name] = _number(f'sequence.{name}', value)
            else:
                changes[name] = _positive(f'sequence.{name}', value)
        sequence = cls(**changes)
        if sequence.rate_from_deg == sequence.rate_to_deg:
            raise SequenceError('sequence: rate_from_deg and rate_to_deg must differ')
        return sequence

    def check(self, dt: float) -> None:
        """Refuse what a target stepping every ``dt`` [s] cannot measure or hold in memory.

        The dwell and phase-lag frequencies must lie below the Nyquist frequency
        ``1/(2*dt)`` (a sine at or above it is sampled as a lower one, aliased); every
        segment the procedures play must fit ``MAX_SEGMENT_BYTES``; the measurement
        windows (the dwell's fit, the rate's slope window within its hold, the threshold
        creep window within its settling) need ``_MIN_WINDOW_SAMPLES`` samples.

        :raises SequenceError: naming the setting and the bound.
        """
        nyquist = 0.5 / dt
        for name in ('frequencies_hz', 'phase_lag_frequencies_hz'):
            high = [f for f in getattr(self, name) if f >= nyquist]
            if high:
                raise SequenceError(f'sequence.{name}: {high[0]:g} Hz is not below the '
                                    f'Nyquist frequency {nyquist:g} Hz of dt {dt:g} s',
                                    name)
        segments = []  # (setting, samples of one segment it sets)
        if 'frequency' in self.procedures:
            for frequency in self.frequencies_hz:
                n_settle, n_total = _dwell_samples(self, frequency, dt)
                if n_total - n_settle < _MIN_WINDOW_SAMPLES:
                    raise SequenceError(
                        f'sequence.frequencies_hz: the fit at {frequency:g} Hz has '
                        f'{n_total - n_settle} samples of dt {dt:g} s, fewer than '
                        f'{_MIN_WINDOW_SAMPLES}; raise measure_periods or measure_min_s',
                        'frequencies_hz')
                segments.append(('frequencies_hz', n_total))
        seconds = {'rate': [('rate_hold_s', self.rate_hold_s)],
                   'stall': [('stall_ramp_s', self.stall_ramp_s + self.stall_hold_s),
                             ('stall_recover_s', self.stall_recover_s)],
                   'threshold': [('threshold_settle_s', self.threshold_settle_s),
                                 ('threshold_hold_s', self.threshold_hold_s)],
                   'hysteresis': [('hysteresis_period_s', 2.25 * self.hysteresis_period_s),
                                  ('threshold_settle_s', self.threshold_settle_s)],
                   'step': [('step_hold_s', self.step_hold_s),
                            ('threshold_settle_s', self.threshold_settle_s)]}
        for procedure, settings in seconds.items():
            if procedure in self.procedures:
                segments += [(name, _samples(value, dt)) for name, value in settings]
        longest = MAX_SEGMENT_BYTES // BYTES_PER_SAMPLE
        for name, samples in segments:
            if samples > longest:
                raise SequenceError(
                    f'sequence.{name}: a segment of {samples} samples of dt {dt:g} s, '
                    f'about {samples * BYTES_PER_SAMPLE / 2 ** 30:.3g} GiB; the limit is '
                    f'{MAX_SEGMENT_BYTES / 2 ** 30:g} GiB, {longest} samples', name)
        windows = {'rate': ('rate_hold_s', self.rate_hold_s, self.rate_window_s),
                   'threshold': ('threshold_settle_s', self.threshold_settle_s, _CREEP_S)}
        for procedure, (name, hold_s, window_s) in windows.items():
            if procedure in self.procedures and (
                    _samples(hold_s, dt) < _samples(window_s, dt) + _MIN_WINDOW_SAMPLES):
                raise SequenceError(
                    f'sequence.{name}: {hold_s:g} s must exceed its {window_s:g} s window '
                    f'by {_MIN_WINDOW_SAMPLES} samples of dt {dt:g} s', name)


def _samples(seconds, dt):
    """Return the samples of a segment of ``seconds`` (``_Rig.samples``)."""
    return max(1, int(round(seconds / dt)))


def _dwell_samples(sequence, frequency, dt):
    """Return ``(settling samples, total samples)`` of the sine dwell at ``frequency``.

    Whole periods: ``max(settle_periods, settle_min_s*f)`` to settle, then
    ``max(measure_periods, measure_min_s*f)`` to fit.
    """
    period = 1.0 / frequency
    settle = int(math.ceil(max(sequence.settle_periods, sequence.settle_min_s * frequency)))
    measure = int(math.ceil(max(sequence.measure_periods, sequence.measure_min_s * frequency)))
    n_settle = int(round(settle * period / dt))
    return n_settle, n_settle + int(round(measure * period / dt))


def _number(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise SequenceError(f'{name}: must be a finite number (got {value!r})')
    return float(value)


def _positive(name, value):
    value = _number(name, value)
    if value <= 0.0:
        raise SequenceError(f'{name}: must be > 0 (got {value!r})')
    return value


@dataclass
class Figure:
    """One measured figure: ``value`` in ``unit``; ``bound`` '>' or '<' if only a bound.

    ``value`` is None when the figure could not be measured (e.g. a step that never
    reached 90 %); ``bound`` '>' means the true value lies above ``value`` (a bandwidth
    beyond the highest frequency tested, a stall load beyond the largest load tried).
    """

    value: Optional[float]
    unit: str
    bound: str = ''
    description: str = ''


@dataclass
class Results:
    """Everything a sequence measured: the figures and the curves behind them."""

    target: str
    dt: float
    sequence: Sequence
    figures: dict = field(default_factory=dict)
    frequency: dict = field(default_factory=dict)
    rate: dict = field(default_factory=dict)
    stall: dict = field(default_factory=dict)
    threshold: dict = field(default_factory=dict)
    hysteresis: dict = field(default_factory=dict)
    step: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)


def _label(value, unit):
    return f'{value:g}{unit}'


def figure_names(sequence: Sequence) -> list:
    """Return the names of the figures ``sequence`` measures, in report order."""
    names = []
    if 'frequency' in sequence.procedures:
        for amplitude in sequence.amplitudes_deg:
            a = _label(amplitude, 'deg')
            names += [f'bandwidth_hz_at_{a}', f'f90_hz_at_{a}']
            names += [f'phase_lag_deg_at_{_label(f, "hz")}_{a}'
                      for f in sequence.phase_lag_frequencies_hz]
    if 'rate' in sequence.procedures:
        names += ['no_load_rate_deg_s', 'rate_positive_deg_s', 'rate_negative_deg_s']
    if 'stall' in sequence.procedures:
        names += ['stall_torque_nm', 'stall_load_positive_nm', 'stall_load_negative_nm']
    if 'threshold' in sequence.procedures:
        names += ['threshold_deg', 'resolution_deg']
    if 'hysteresis' in sequence.procedures:
        names += ['hysteresis_deg']
    if 'step' in sequence.procedures:
        names += ['step_rise_time_s', 'step_overshoot_pct', 'step_settling_time_s',
                  'step_steady_state_error_deg']
    return names


class _Rig:
    """Plays segments on a target and keeps the held command and load between them."""

    def __init__(self, target):
        self.target = target
        self.dt = target.dt
        self.command = 0.0
        self.load = 0.0

    def samples(self, seconds):
        return _samples(seconds, self.dt)

    def play(self, command_rad, load_nm=None):
        command_rad = np.asarray(command_rad, dtype=float)
        load_nm = (np.full(len(command_rad), self.load) if load_nm is None
                   else np.asarray(load_nm, dtype=float))
        record = self.target.play(command_rad, load_nm)
        self.command, self.load = float(command_rad[-1]), float(load_nm[-1])
        return record

    def hold(self, command_rad, seconds, load_nm=None):
        n = self.samples(seconds)
        load = self.load if load_nm is None else load_nm
        return self.play(np.full(n, command_rad), np.full(n, load))


def _frequency_response(rig, sequence, results):
    dt = rig.dt
    for amplitude in sequence.amplitudes_deg:
        gains, phases = [], []
        for frequency in sequence.frequencies_hz:
            n_settle, n_total = _dwell_samples(sequence, frequency, dt)
            k = np.arange(n_total)
            w = 2.0 * math.pi * frequency
            record = rig.play(amplitude * DEG * np.sin(w * k * dt), np.zeros(n_total))
            times = (k[n_settle:] + 1) * dt
            phasor = fit_sine(times, record.angle[n_settle:] / DEG, frequency) / amplitude
            gains.append(abs(phasor))
            phases.append(math.atan2(phasor.imag, phasor.real))
        phases = np.degrees(np.unwrap(phases))
        results.frequency[amplitude] = {'frequencies_hz': list(sequence.frequencies_hz),
                                        'gain': [float(g) for g in gains],
                                        'phase_deg': [float(p) for p in phases]}
        rig.hold(0.0, 0.5)
    frequencies = np.array(sequence.frequencies_hz)
    order = np.argsort(frequencies)
    for amplitude, curve in results.frequency.items():
        a = _label(amplitude, 'deg')
        gain_db = 20.0 * np.log10(np.maximum(np.array(curve['gain'])[order], 1e-12))
        phase = np.array(curve['phase_deg'])[order]
        f = frequencies[order]
        results.figures[f'bandwidth_hz_at_{a}'] = _crossing_figure(
            f, gain_db, -3.0, f'-3 dB bandwidth at {a}')
        results.figures[f'f90_hz_at_{a}'] = _crossing_figure(
            f, phase, -90.0, f'-90 deg phase frequency at {a}')
        for f_lag in sequence.phase_lag_frequencies_hz:
            # Interpolated in log(f) between the dwell frequencies; not extrapolated.
            lag = (-float(np.interp(math.log(f_lag), np.log(f), phase))
                   if f[0] <= f_lag <= f[-1] else None)
            results.figures[f'phase_lag_deg_at_{_label(f_lag, "hz")}_{a}'] = Figure(
                lag, 'deg', '', f'phase lag at {f_lag:g} Hz, {a}')


def _crossing_figure(frequencies, values, level, description):
    found = crossing(frequencies, values, level)
    if found is not None:
        return Figure(found, 'Hz', '', description)
    if values[0] < level:
        return Figure(float(frequencies[0]), 'Hz', '<', description)
    return Figure(float(frequencies[-1]), 'Hz', '>', description)


def _rate(rig, sequence, results):
    start, end = sequence.rate_from_deg * DEG, sequence.rate_to_deg * DEG
    rig.hold(start, sequence.rate_hold_s, 0.0)
    sign = 1.0 if end > start else -1.0
    rates = {}
    for target, direction in ((end, sign), (start, -sign)):
        record = rig.hold(target, sequence.rate_hold_s)
        times = (np.arange(len(record.angle)) + 1) * rig.dt
        rates[direction] = max_window_slope(times, record.angle / DEG,
                                            sequence.rate_window_s, direction)
    rig.hold(0.0, sequence.rate_hold_s)
    results.rate = {'positive_deg_s': rates[1.0], 'negative_deg_s': rates[-1.0]}
    results.figures['no_load_rate_deg_s'] = Figure(min(rates.values()), 'deg/s', '',
                                                   'no-load rate, slower direction')
    results.figures['rate_positive_deg_s'] = Figure(rates[1.0], 'deg/s', '',
                                                    'no-load rate, positive')
    results.figures['rate_negative_deg_s'] = Figure(rates[-1.0], 'deg/s', '',
                                                    'no-load rate, negative')


def _stall_trial(rig, sequence, direction, load_nm, push_deg=0.0):
    """Ramp the opposing load to ``load_nm``, hold it; return (held, peak |effort|).

    ``push_deg`` commands that much further against the load while it is held.
    """
    deflection = direction * sequence.stall_deflection_deg * DEG
    n_ramp, n_hold = rig.samples(sequence.stall_ramp_s), rig.samples(sequence.stall_hold_s)
    load = direction * load_nm * np.concatenate([np.arange(1, n_ramp + 1) / n_ramp,
                                                 np.ones(n_hold)])
    command = np.concatenate([np.full(n_ramp, deflection),
                              np.full(n_hold, deflection + direction * push_deg * DEG)])
    record = rig.play(command, load)
    departure = direction * (record.angle - deflection)
    held = bool(np.min(departure) > -sequence.stall_departure_deg * DEG)
    effort = float(np.max(np.abs(record.effort))) if np.all(np.isfinite(record.effort)) \
        else math.nan
    rig.hold(deflection, sequence.stall_recover_s, 0.0)
    return held, effort


def _stall(rig, sequence, results):
    loads, trials, efforts = {}, [], []
    for direction in (1.0, -1.0):
        rig.hold(direction * sequence.stall_deflection_deg * DEG, sequence.stall_recover_s,
                 0.0)
        low, high = 0.0, sequence.stall_load_max_nm
        held, effort = _stall_trial(rig, sequence, direction, high)
        trials.append((direction, high, held))
        efforts.append(effort)
        if held:
            loads[direction] = (high, '>')
        else:
            while high - low > sequence.stall_tolerance * high:
                middle = 0.5 * (low + high)
                held, effort = _stall_trial(rig, sequence, direction, middle)
                trials.append((direction, middle, held))
                efforts.append(effort)
                low, high = (middle, high) if held else (low, middle)
            loads[direction] = (0.5 * (low + high), '')
        # The motor's own limit: under the largest load, command further against it, so
        # that even a self-locking actuator, which holds by friction, has to push.
        efforts.append(_stall_trial(rig, sequence, direction, sequence.stall_load_max_nm,
                                    sequence.stall_push_deg)[1])
    rig.hold(0.0, sequence.stall_recover_s, 0.0)
    results.stall = {'load_positive_nm': loads[1.0][0], 'load_negative_nm': loads[-1.0][0],
                     'trials': trials, 'peak_effort_nm': max(efforts)}
    for name, direction in (('positive', 1.0), ('negative', -1.0)):
        results.figures[f'stall_load_{name}_nm'] = Figure(
            loads[direction][0], 'N*m', loads[direction][1],
            f'opposing load the actuator can no longer hold, {name} deflection')
    peak = results.stall['peak_effort_nm']
    if math.isfinite(peak):
        results.figures['stall_torque_nm'] = Figure(
            peak, 'N*m', '', 'largest motor torque developed against the load (effort)')
    else:  # a target without effort: the load it held is the stall figure
        value, bound = min(loads.values())
        results.figures['stall_torque_nm'] = Figure(value, 'N*m', bound,
                                                    'opposing load held (no effort reported)')


def _ladder(rig, sequence, approach):
    """Play steps of growing size from rest at 0, after approaching 0 from ``approach`` [rad].

    Return one row per step: the error left at rest before it, the largest motion in
    the step's direction beyond the extrapolated creep (the slow drift an integrator
    keeps up under dry friction), and whether that exceeds the detection level.
    """
    rows = []
    n_creep = rig.samples(_CREEP_S)
    for size in sequence.threshold_steps_deg:
        rig.hold(approach, 0.5 * sequence.threshold_settle_s, 0.0)
        settle = rig.hold(0.0, sequence.threshold_settle_s).angle
        # Only a creep in the step's direction could pass for motion the step produced.
        creep = max(0.0, (settle[-1] - settle[-1 - n_creep]) / (n_creep * rig.dt))
        hold = rig.hold(size * DEG, sequence.threshold_hold_s).angle
        times = (np.arange(len(hold)) + 1) * rig.dt
        excess = np.max(hold - settle[-1] - creep * times) / DEG
        rows.append({'step_deg': size, 'residual_before_deg': -settle[-1] / DEG,
                     'creep_deg_s': creep / DEG, 'motion_deg': float(excess),
                     'residual_after_deg': size - hold[-1] / DEG,
                     'moved': bool(excess >= sequence.threshold_detect_deg)})
    rig.hold(0.0, sequence.threshold_settle_s, 0.0)
    return rows


def _ladder_figure(rows, sequence, text):
    moved = [row['step_deg'] for row in rows if row['moved']]
    if not moved:
        return Figure(max(sequence.threshold_steps_deg), 'deg', '>', f'{text}: no step moved')
    smallest = min(moved)
    bound = '<' if smallest == min(sequence.threshold_steps_deg) else ''
    return Figure(smallest, 'deg', bound, text)


def _threshold(rig, sequence, results):
    preload = sequence.threshold_preload_deg * DEG
    reversal = _ladder(rig, sequence, preload)
    same = _ladder(rig, sequence, -preload)
    results.threshold = {'reversal': reversal, 'same_direction': same}
    results.figures['threshold_deg'] = _ladder_figure(
        reversal, sequence, 'smallest step reversing the motion that moves it')
    results.figures['resolution_deg'] = _ladder_figure(
        same, sequence, 'smallest step in the same direction that moves it')


def _triangle(times_s, amplitude, period):
    """Return a triangle from 0 rising to +amplitude at period/4, to -amplitude at 3/4."""
    phase = (times_s / period + 0.25) % 1.0
    return amplitude * (1.0 - 4.0 * np.abs(phase - 0.5))


def _hysteresis(rig, sequence, results):
    amplitude, period = sequence.hysteresis_amplitude_deg, sequence.hysteresis_period_s
    rig.hold(0.0, sequence.threshold_settle_s, 0.0)
    n = rig.samples(2.25 * period)
    k = np.arange(n)
    record = rig.play(_triangle(k * rig.dt, amplitude, period) * DEG, np.zeros(n))
    first = int(round(1.25 * period / rig.dt))
    last = int(round(2.25 * period / rig.dt))
    # The response after step k belongs to time (k + 1)*dt: pair it with the command then.
    command = _triangle((k[first:last] + 1) * rig.dt, amplitude, period)
    response = record.angle[first:last] / DEG
    width = hysteresis_width(command, response, amplitude)
    rig.hold(0.0, sequence.threshold_settle_s)
    results.hysteresis = {'command_deg': command, 'response_deg': response,
                          'width_deg': width}
    results.figures['hysteresis_deg'] = Figure(
        width, 'deg', '', f'loop width, +-{amplitude:g} deg triangle of {period:g} s')


def _step(rig, sequence, results):
    before = rig.hold(0.0, sequence.threshold_settle_s, 0.0).angle[-1] / DEG
    record = rig.hold(sequence.step_deg * DEG, sequence.step_hold_s)
    times = np.concatenate([[0.0], (np.arange(len(record.angle)) + 1) * rig.dt])
    response = np.concatenate([[before], record.angle / DEG])
    figures = step_figures(times, response, before, sequence.step_deg,
                           sequence.step_settling_band)
    rig.hold(0.0, sequence.threshold_settle_s)
    results.step = {'time_s': times, 'response_deg': response, 'step_deg': sequence.step_deg,
                    **figures}
    band = f'+-{sequence.step_settling_band * 100:g} %'
    for name, unit, key, text in (
            ('step_rise_time_s', 's', 'rise_time_s', 'rise time 10-90 %'),
            ('step_overshoot_pct', '%', 'overshoot_pct', 'overshoot'),
            ('step_settling_time_s', 's', 'settling_time_s', f'settling time to {band}'),
            ('step_steady_state_error_deg', 'deg', 'steady_state_error',
             'steady-state error (incl. stick-slip dead band)')):
        results.figures[name] = Figure(figures[key], unit, '',
                                       f'{sequence.step_deg:g} deg step: {text}')


_RUNNERS = {'frequency': _frequency_response, 'rate': _rate, 'stall': _stall,
            'threshold': _threshold, 'hysteresis': _hysteresis, 'step': _step}


def run_sequence(target: Union['ModelTarget', 'LiveTarget'], sequence: Optional[Sequence] = None,
                 progress: Optional[Callable[[str], None]] = None) -> Results:
    """Run the procedures of ``sequence`` on ``target`` in order; return the results.

    ``target`` is a ``ModelTarget`` (offline) or a ``LiveTarget`` (ROS), or anything
    with their ``dt``, ``description``, ``timing()`` and ``play(command, load)``.
    ``progress(name)``, if given, is called before each procedure.

    :raises SequenceError: if the sequence does not suit ``target.dt`` (``Sequence.check``).
    """
    sequence = Sequence() if sequence is None else sequence
    sequence.check(target.dt)
    rig = _Rig(target)
    results = Results(target.description, target.dt, sequence)
    for name in PROCEDURES:
        if name in sequence.procedures:
            if progress is not None:
                progress(name)
            _RUNNERS[name](rig, sequence, results)
    ordered = {name: results.figures[name] for name in figure_names(sequence)
               if name in results.figures}
    results.figures = ordered
    results.timing = target.timing()
    return results
