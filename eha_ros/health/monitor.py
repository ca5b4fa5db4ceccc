"""Live health monitoring: the first-order model as a digital twin beside an actuator.

A ``HealthMonitor`` is fed the actuator's samples, ``update(t, command, load,
measured)``: the command Com [rad] and load TLD [N*m] held over the step that ends at
``t`` [s], and the measured angle [rad] at ``t`` (what ``joint_states`` carries). It
steps the first-order model on the same inputs (the twin, from the actuator's first
measured angle), and from the residual r = measured - twin it runs three detectors and
an estimator (docs/prognostics.md, "Monitoring a live actuator"):

- **jam**: the measured angle has stayed within ``still_rad`` of where it stood for at
  least ``jam_window_s`` while the twin has moved on by more than ``jam_motion_rad`` from
  where it stood then, and the residual exceeds ``jam_residual_rad``.
- **runaway**: the surface moves away from its command (measured - command and the
  measured speed over 10 ms of one sign) at more than ``runaway_speed_rad_s``, the
  residual beyond ``runaway_residual_rad`` and of the motion's sign, for
  ``runaway_confirm_s``.
- **oscillatory failure (OFC)**: the residual, high-passed at a quarter of
  ``ofc_min_hz``, crosses ``+level`` and ``-level`` in turn (a Schmitt trigger; the
  level ``ofc_amplitude_rad`` plus the residual a command timing error of
  ``command_timing_s`` makes at the twin's speed) four times, the three half-periods
  between in [1/(2 ofc_max_hz), 1/(2 ofc_min_hz)] and agreeing within ``ofc_tolerance``:
  a line at f is found at most 2.5 periods after it shows in the residual.

A failure once detected stays reported (``failures``: each kind with its time, the
first one first). The slow degradations ``ESTIMATED`` (friction growth, internal
leakage, valve null bias) are estimated by a bank of twins: the twin is a fleet with one
member per point of the grid ``GRID`` (every combination of the three, the healthy
actuator among them), all stepped on the same inputs in one kernel call per sample, each
from the first sample on with its own constant degradations, so that each member's state
is the one its degradations give. Each member's squared residual is summed with a
forgetting time ``estimate_memory_s``; the estimate is the best member refined along each
degradation's axis by the parabola through it and its neighbours, and the parabola's
curvature, in units of the best member's residual variance (at least
``estimate_noise_rad`` squared), gives the standard deviation
(Delta chi^2 = 1: it assumes white residuals, so with model mismatch it is optimistic).
An estimate is *identified* when that deviation is within ``verdicts.resolution``; only
then does its verdict (``verdicts.verdict``) raise the level. What the angle alone
shows: friction whenever the actuator moves, leakage whenever it is loaded, a valve bias
only while the loop's integrator has not yet taken it out (with Ki > 0 a constant bias
leaves no trace in a steady angle, and its estimate stays *not identified*). The
detectors and the residual use the best member, so a slow degradation does not look like
a failure. The sums stop while a failure is reported or the residual is above its error
threshold. No rclpy: ``eha_ros.ros.monitor_node`` is the node around it.
"""

from collections import deque
from dataclasses import asdict, dataclass, fields
import math
from typing import Deque, Dict, List, Optional, Tuple

import numpy as np

from .verdicts import HEALTHY_VALUES, resolution, verdict
from ..model.faults import Faults
from ..model.fleet import ActuatorFleet
from ..model.parameters import EhaParameters
from ..recording.status_levels import ERROR, OK, WARN

__all__ = ['ESTIMATED', 'FAILURE_KINDS', 'GRID', 'HealthMonitor', 'HealthStatus',
           'MonitorThresholds', 'THRESHOLD_INFO', 'ThresholdError']

# The failures detected, in the order they are checked at each sample.
FAILURE_KINDS = ('runaway', 'jam', 'oscillation')
# The degradations estimated and the values of each in the grid of twins (the
# catalogue's units, the healthy value among them); the grid is every combination.
GRID = {
    'friction_factor': (0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0),
    'leakage_m3_per_s_pa': (0.0, 2e-14, 5e-14, 1e-13, 1.5e-13, 2.5e-13, 4e-13),
    'valve_bias_a': (-1e-3, -3e-4, 0.0, 3e-4, 1e-3),
}
ESTIMATED = tuple(GRID)
# A weak preference for the healthy member [rad^2 per grid step squared], so that it is
# the best member until the residuals tell the members apart.
_PREFERENCE = 1e-12
_SPEED_S = 0.01  # the measured speed is the change over this time [s]
# The residuals' correlation time: one independent sample per this time [s] (the loop's
# fastest time constants are tens of ms).
_CORRELATION_S = 0.02


# name -> what it is, with its unit: the node's parameter descriptors and the docs.
THRESHOLD_INFO = {
    'settle_s': 'nothing is detected nor estimated this long after the first sample [s]',
    'residual_warn_rad': 'the residual rms [rad] from which the level is WARN',
    'residual_error_rad': 'the residual rms [rad] from which the level is ERROR',
    'residual_window_s': 'the time the residual rms is taken over [s]',
    'still_rad': 'jam: the surface is still while within this of where it stood [rad]',
    'jam_window_s': 'jam: how long the surface must have been still [s]',
    'jam_motion_rad': 'jam: how far the twin must have moved meanwhile [rad]',
    'jam_residual_rad': 'jam: the residual it must exceed [rad]',
    'runaway_speed_rad_s': 'runaway: the speed away from the command it must exceed [rad/s]',
    'runaway_residual_rad': 'runaway: the residual and the error it must exceed [rad]',
    'runaway_confirm_s': 'runaway: how long it must last [s]',
    'ofc_amplitude_rad': 'OFC: the Schmitt trigger level on the high-passed residual [rad]',
    'ofc_min_hz': 'OFC: the lowest frequency detected [Hz]',
    'ofc_max_hz': 'OFC: the highest frequency detected [Hz]',
    'ofc_tolerance': 'OFC: how far the half-periods may differ (a fraction)',
    'estimate_memory_s': 'the forgetting time of the degradation estimates [s]',
    'estimate_noise_rad': 'the residual noise the estimates are weighed against, at least [rad]',
    'command_timing_s': "how far the command's timing may be off the actuator's [s]",
}


class ThresholdError(ValueError):
    """A threshold out of its rule; the message names it and the rule."""


@dataclass(frozen=True)
class MonitorThresholds:
    """The monitor's thresholds; SI units as the names say (node parameters of the same name).

    ``settle_s``: the twins start at the first sample's angle with the rest of their
    state at rest, so for this long nothing is detected, estimated nor counted in the
    residual's rms. ``residual_warn_rad``, ``residual_error_rad``: the residual's rms over
    ``residual_window_s`` from which the level is WARN, ERROR. The detectors' (module
    docstring): ``jam_*``, ``still_rad``, ``runaway_*``, ``ofc_*``.
    ``estimate_memory_s``: the forgetting time of the estimator's sums of squares;
    ``estimate_noise_rad``: the residual noise the estimates are weighed against (at
    least: more residual than that scales their deviations up); ``command_timing_s``:
    how far the command's timing may be off the actuator's (a sample weighs less the
    faster the twin moves: a timing error t makes a residual of speed * t).
    """

    settle_s: float = 0.5
    residual_warn_rad: float = 0.01
    residual_error_rad: float = 0.05
    residual_window_s: float = 0.1
    still_rad: float = 1e-3
    jam_window_s: float = 0.05
    jam_motion_rad: float = 0.01
    jam_residual_rad: float = 0.01
    runaway_speed_rad_s: float = 0.5
    runaway_residual_rad: float = 0.02
    runaway_confirm_s: float = 0.005
    ofc_amplitude_rad: float = 5e-4
    ofc_min_hz: float = 3.0
    ofc_max_hz: float = 50.0
    ofc_tolerance: float = 0.5
    estimate_memory_s: float = 10.0
    estimate_noise_rad: float = 1e-4
    command_timing_s: float = 0.002

    def __post_init__(self) -> None:
        """Refuse a threshold that is not a finite number > 0, or inconsistent ones."""
        for item in fields(self):
            value = getattr(self, item.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value > 0):
                raise ThresholdError(f'{item.name}: must be a finite number > 0 (got {value!r})')
        if self.residual_error_rad < self.residual_warn_rad:
            raise ThresholdError('residual_error_rad: must be >= residual_warn_rad '
                                 f'(got {self.residual_error_rad!r} < {self.residual_warn_rad!r})')
        if self.ofc_max_hz <= self.ofc_min_hz:
            raise ThresholdError(f'ofc_max_hz: must be > ofc_min_hz (got {self.ofc_max_hz!r} '
                                 f'<= {self.ofc_min_hz!r})')

    def as_dict(self) -> Dict[str, float]:
        """Return ``{name: value}``."""
        return asdict(self)

    def replace(self, **changes: float) -> 'MonitorThresholds':
        """Return a validated copy with ``changes`` (unknown names refused)."""
        unknown = set(changes) - set(self.as_dict())
        if unknown:
            raise ThresholdError(f'{sorted(unknown)[0]}: not a threshold (thresholds are '
                                 f'{", ".join(self.as_dict())})')
        return MonitorThresholds(**dict(self.as_dict(), **changes))


@dataclass
class HealthStatus:
    """What the monitor says now.

    ``level`` (``status_levels``: OK, WARN, ERROR) and ``message``; ``time_s`` of the
    last sample; ``residual_rad`` (last) and ``residual_rms_rad``; ``failures``: ``[(kind,
    detected at [s])]``, the first detected first; ``oscillation_hz``: the frequency of a
    detected OFC (from its latest three half-periods); ``estimates``: ``{name: (value,
    standard deviation, identified, verdict)}`` (verdict ``not identified`` until it is).
    """

    level: int
    message: str
    time_s: float
    residual_rad: float
    residual_rms_rad: float
    failures: List[Tuple[str, float]]
    oscillation_hz: float
    estimates: Dict[str, Tuple[float, float, bool, str]]

    def values(self) -> List[Tuple[str, str]]:
        """Return the status as ``(key, text)`` pairs, as a ``DiagnosticStatus`` lists them."""
        failure, at = self.failures[0] if self.failures else ('', math.nan)
        pairs = [('time_s', f'{self.time_s:.6f}'), ('residual_rad', f'{self.residual_rad:.6g}'),
                 ('residual_rms_rad', f'{self.residual_rms_rad:.6g}'),
                 ('failure', failure), ('failure_time_s', '' if not failure else f'{at:.6f}'),
                 ('failures', ', '.join(f'{k}@{t:.6f}' for k, t in self.failures)),
                 ('oscillation_hz', '' if math.isnan(self.oscillation_hz)
                  else f'{self.oscillation_hz:.4g}')]
        for name, (value, deviation, identified, text) in self.estimates.items():
            pairs += [(name, f'{value:.6g}'), (name + '_sd', f'{deviation:.3g}'),
                      (name + '_verdict', text)]
        return pairs


class HealthMonitor:
    """The twins, the detectors and the estimator of one actuator (module docstring).

    :param params: the actuator's nominal parameters (the twins').
    :param dt: the model step [s] the twins run at (the actuator's, 1 ms at 1 kHz).
    :param thresholds: a ``MonitorThresholds`` (default: its defaults).
    :param estimate: whether to estimate the degradations (off: one healthy twin).
    """

    def __init__(self, params: Optional[EhaParameters] = None, dt: float = 1e-3,
                 thresholds: Optional[MonitorThresholds] = None, estimate: bool = True) -> None:
        """Create the twins at rest; they start at the first sample's measured angle."""
        self.params = params or EhaParameters()
        self.thresholds = thresholds or MonitorThresholds()
        self.names = ESTIMATED if estimate else ()
        self._axes = [np.array(GRID[name]) for name in self.names]
        self._shape = tuple(len(axis) for axis in self._axes)
        grids = np.meshgrid(*self._axes, indexing='ij') if self.names else []
        points = np.stack([g.ravel() for g in grids], axis=1) if grids else np.zeros((1, 0))
        n = len(points)
        self.twin = ActuatorFleet('first_order', self.params, n=n, dt=dt)
        self.dt = self.twin.dt
        distance = np.zeros(n)
        for j, (name, axis) in enumerate(zip(self.names, self._axes)):
            healthy = int(np.searchsorted(axis, float(HEALTHY_VALUES[name])))
            distance += (np.searchsorted(axis, points[:, j]) - healthy) ** 2
        for i, point in enumerate(points):
            if self.names:
                self.twin.set_faults(i, Faults(**dict(zip(self.names, point.tolist()))))
        self._preference = _PREFERENCE * distance
        self._sums = np.zeros(n)
        self._weight = 0.0
        self._previous_twin = 0.0
        self._timing_residual = 0.0
        self._best = int(np.argmin(self._preference))
        self._inputs = (np.zeros((1, n)), np.zeros((1, n)))
        self._started = False
        self._t = self._first = math.nan
        self._residual = 0.0
        self._mean_square = 0.0
        self.failures: List[Tuple[str, float]] = []
        self.oscillation_hz = math.nan
        th = self.thresholds
        self._rms_weight = min(1.0, self.dt / th.residual_window_s)
        self._forget = math.exp(-self.dt / th.estimate_memory_s)
        self._recent: Deque[Tuple[float, float]] = deque()
        self._runaway_since = math.nan
        self._still_at = self._still_twin = self._still_since = math.nan
        self._high_pass = 1.0 / (1.0 + 2.0 * math.pi * (th.ofc_min_hz / 4.0) * self.dt)
        self._filtered = 0.0
        self._previous_residual = 0.0
        self._schmitt = 0
        self._crossings: List[float] = []

    def update(self, t: float, command: float, load: float, measured: float,
               timing_s: Optional[float] = None) -> None:
        """Take one sample: inputs held over the step(s) ending at ``t`` [s], angle at ``t``.

        The twins run the steps from the previous sample's time to ``t`` (a sample every
        few steps is fine; a sample not later than the previous one is ignored).
        ``timing_s``: how far the inputs' timing may be off the actuator's for this sample
        [s] (default ``command_timing_s``; 0 for the inputs the actuator itself says its
        step was given).

        :raises ValueError: a non-finite value.
        """
        if not all(math.isfinite(v) for v in (t, command, load, measured)):
            raise ValueError(f'sample at t={t!r}: every value must be finite')
        if not self._started:
            self._started = True
            self._t = self._first = t
            self.twin.angle[:] = measured
            self._previous_twin = measured
            self._recent.append((t, measured))
            self._still_at, self._still_twin, self._still_since = measured, measured, t
            return
        steps = int(round((t - self._t) / self.dt))
        if steps < 1:
            return
        self._t = t
        commands, loads = self._inputs
        if steps == 1:
            commands.fill(command)
            loads.fill(load)
        else:
            commands = np.full((steps, self.twin.n), float(command))
            loads = np.full_like(commands, float(load))
        self.twin.advance(commands, loads)
        residuals = measured - self.twin.measured_angle
        th = self.thresholds
        settled = t - self._first >= th.settle_s - 1e-9
        # The best twin's speed: a command timing error of command_timing_s makes a
        # residual of that speed times it.
        twin = measured - float(residuals[self._best])
        speed = (twin - self._previous_twin) / (steps * self.dt)
        self._timing_residual = abs(speed) * (th.command_timing_s if timing_s is None
                                              else timing_s)
        if (settled and self.names and not self.failures
                and self._mean_square < th.residual_error_rad ** 2):
            forget = self._forget ** steps
            # Each sample weighs as the inverse of its variance: the noise and the
            # timing's residual.
            weight = 1.0 / (th.estimate_noise_rad ** 2 + self._timing_residual ** 2)
            self._sums *= forget
            self._sums += weight * residuals * residuals
            self._weight = forget * self._weight + 1.0
            self._best = int(np.argmin(self._sums + self._preference))
        residual = float(residuals[self._best])
        self._previous_twin = measured - residual
        self._residual = residual
        if settled:
            weight = min(1.0, self._rms_weight * steps)
            self._mean_square += weight * (residual * residual - self._mean_square)
        self._detect(t, command, measured, measured - residual, residual, steps, settled)

    def _detect(self, t: float, command: float, measured: float, twin: float,
                residual: float, steps: int, armed: bool) -> None:
        """Run the three detectors on the sample at ``t`` (reporting only if ``armed``)."""
        th = self.thresholds
        report = self._report if armed else (lambda kind, at: False)
        # Runaway: away from the command at speed, the residual of the motion's sign.
        recent = self._recent
        recent.append((t, measured))
        while len(recent) > 2 and t - recent[1][0] >= _SPEED_S:
            recent.popleft()
        then, before = recent[0]
        speed = (measured - before) / (t - then) if t - then >= _SPEED_S - 1e-9 else 0.0
        away = measured - command
        if (abs(speed) > th.runaway_speed_rad_s and speed * away > 0.0
                and abs(away) > th.runaway_residual_rad
                and abs(residual) > th.runaway_residual_rad and speed * residual > 0.0):
            if math.isnan(self._runaway_since):
                self._runaway_since = t
            if t - self._runaway_since >= th.runaway_confirm_s - 1e-9:
                report('runaway', t)
        else:
            self._runaway_since = math.nan
        # Jam: the surface still since it last moved, the twin gone on since then.
        if abs(measured - self._still_at) > th.still_rad:
            self._still_at, self._still_twin, self._still_since = measured, twin, t
        elif (t - self._still_since >= th.jam_window_s - 1e-9
              and abs(twin - self._still_twin) > th.jam_motion_rad
              and abs(residual) > th.jam_residual_rad):
            report('jam', t)
        # OFC: a Schmitt trigger on the high-passed residual, its half-periods regular.
        self._filtered = self._high_pass ** steps * (
            self._filtered + residual - self._previous_residual)
        self._previous_residual = residual
        level = th.ofc_amplitude_rad + self._timing_residual
        side = 1 if self._filtered > level else (-1 if self._filtered < -level else 0)
        longest = 1.0 / (2.0 * th.ofc_min_hz)
        if self._crossings and t - self._crossings[-1] > longest * (1.0 + th.ofc_tolerance):
            self._crossings.clear()
        if side and side != self._schmitt:
            self._schmitt = side
            self._crossings = self._crossings[-3:] + [t]
            if len(self._crossings) == 4:
                halves = np.diff(self._crossings)
                shortest = 1.0 / (2.0 * th.ofc_max_hz)
                if (halves.min() >= shortest and halves.max() <= longest
                        and halves.max() <= halves.min() * (1.0 + th.ofc_tolerance)):
                    if report('oscillation', t) or self._has_failure('oscillation'):
                        # Found now, or found before: the latest three half-periods.
                        self.oscillation_hz = 1.0 / (2.0 * float(halves.mean()))

    def _has_failure(self, kind: str) -> bool:
        """Return whether failure ``kind`` is reported."""
        return any(k == kind for k, _ in self.failures)

    def _report(self, kind: str, t: float) -> bool:
        """Add failure ``kind`` detected at ``t`` unless reported already; True if new."""
        if self._has_failure(kind):
            return False
        self.failures.append((kind, float(t)))
        return True

    def estimate(self) -> Dict[str, Tuple[float, float]]:
        """Return ``{name: (estimate, standard deviation)}`` in the catalogue's units.

        The deviation is infinite where the residuals do not tell the members along that
        degradation's axis apart.
        """
        if not self.names:
            return {}
        cost = self._sums + self._preference
        best = int(np.argmin(cost))
        # Chi-square: the weighted sums, one independent sample per _CORRELATION_S, scaled
        # by the best member's reduced chi-square where it exceeds 1 (more noise than
        # assumed).
        reduced = max(1.0, self._sums[best] / max(self._weight, 1.0))
        cost = (cost * min(1.0, self.dt / _CORRELATION_S) / reduced).reshape(self._shape)
        index = np.unravel_index(best, self._shape)
        result = {}
        for j, (name, axis) in enumerate(zip(self.names, self._axes)):
            line = cost[index[:j] + (slice(None),) + index[j + 1:]]
            result[name] = _refine(axis, line, int(index[j]))
        return result

    def status(self) -> HealthStatus:
        """Return the monitor's ``HealthStatus`` now."""
        th = self.thresholds
        rms = math.sqrt(self._mean_square)
        estimates, worst, problems = {}, OK, []
        for name, (value, deviation) in self.estimate().items():
            identified = deviation <= resolution(name)
            text = verdict(name, value)[0] if identified else 'not identified'
            estimates[name] = (value, deviation, identified, text)
            if text in ('degraded', 'failed'):
                worst = max(worst, WARN if text == 'degraded' else ERROR)
                problems.append(f'{name} {text} ({value:.3g})')
        if self.failures:
            level = ERROR
            kind, at = self.failures[0]
            message = f'{kind} detected at {at:.3f} s'
            if kind == 'oscillation':
                message += f' ({self.oscillation_hz:.3g} Hz)'
            if len(self.failures) > 1:
                message += '; then ' + ', '.join(k for k, _ in self.failures[1:])
        else:
            level, message = worst, '; '.join(problems)
            if rms >= th.residual_error_rad:
                level, message = ERROR, f'residual {rms:.3g} rad rms'
            elif rms >= th.residual_warn_rad:
                level = max(level, WARN)
                message = '; '.join([f'residual {rms:.3g} rad rms'] + problems)
            message = message or ('ok' if self._started else 'waiting for samples')
        return HealthStatus(level=level, message=message, time_s=float(self._t),
                            residual_rad=self._residual, residual_rms_rad=rms,
                            failures=list(self.failures), oscillation_hz=self.oscillation_hz,
                            estimates=estimates)


def _refine(axis: np.ndarray, cost: np.ndarray, i: int) -> Tuple[float, float]:
    """Return the minimum of ``cost`` (chi-square) along ``axis`` near point ``i``, its spread.

    Inside the axis: the vertex of the parabola through points i - 1, i, i + 1 (kept
    between them) and sqrt(2/its second derivative); at an end, the end and the spread
    the rise to its neighbour gives. The spread is infinite where the cost does not rise.
    """
    if len(axis) == 1:
        return float(axis[0]), math.inf
    if 0 < i < len(axis) - 1:
        x, y = axis[i - 1:i + 2], cost[i - 1:i + 2]
        left, right = (y[1] - y[0]) / (x[1] - x[0]), (y[2] - y[1]) / (x[2] - x[1])
        curvature = 2.0 * (right - left) / (x[2] - x[0])
        if curvature <= 0.0:
            return float(axis[i]), math.inf
        slope = left + 0.5 * curvature * (x[1] - x[0])  # the derivative at x[1]
        vertex = min(max(x[1] - slope / curvature, x[0]), x[2])
        return float(vertex), math.sqrt(2.0 / curvature)
    j = 1 if i == 0 else i - 1
    rise = cost[j] - cost[i]
    if rise <= 0.0:
        return float(axis[i]), math.inf
    return float(axis[i]), float(abs(axis[j] - axis[i]) / math.sqrt(rise))
