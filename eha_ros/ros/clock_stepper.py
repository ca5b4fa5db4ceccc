"""How many model steps are due at a clock reading: the emulator's clock lock.

A periodic wake-up does not come once per model step (a thread or a timer wakes late, a
simulator's ``/clock`` may advance several steps at once or pause), so each tick asks
``ClockStepper.due(now_ns)`` for the number of steps whose due time has passed and runs
exactly those. Step ``n`` is due at ``origin + n/rate`` in exact integer arithmetic on
nanoseconds, the rate as a fraction, so model time equals clock time since ``start`` to
within one step over any run length. A clock that jumps back (``clock_jumps_back``) or
leaps forward more than ``max_steps_per_tick`` steps (``skipped_steps``) is counted and
re-anchors the lock, the model state untouched: docs/conventions.md, "Time stamps in the
node".

The count of steps done belongs to the caller's model (``model.steps``): ``due(now_ns,
done)`` takes it, so the lock and the model cannot disagree on how many steps were made
(a step the model refused still counts as done if the model counts it). Without
``done`` the stepper counts the steps it handed out itself.

No rclpy: it is pure arithmetic on integers, unit-tested without ROS.
"""

from fractions import Fraction
import math
from typing import Optional, Union

from .diagnostics import Counters

__all__ = ['ClockStepper', 'StepperCounters']

_NS_PER_S = 10 ** 9


class StepperCounters(Counters):
    """Timing counters since ``start``; ``recent_worst_latency_ns`` is since the last reset.

    ``ticks`` calls of ``due``; ``idle_ticks`` of them had no step due; ``steps`` handed
    out; ``catch_up_steps`` beyond the first of a tick; ``late_ticks`` had more than one
    step due (a tick was dropped or ran late); ``worst_latency_ns`` the largest delay
    between the due time of a tick's first step and the tick; ``clock_jumps_back``;
    ``skipped_steps`` dropped by the catch-up limit.
    """

    __slots__ = ('ticks', 'idle_ticks', 'steps', 'catch_up_steps', 'late_ticks',
                 'worst_latency_ns', 'recent_worst_latency_ns', 'clock_jumps_back',
                 'skipped_steps')


class ClockStepper:
    """Steps due from a clock for a model stepped at ``rate_hz``.

    :param rate_hz: model steps per second (any finite positive number; the float's
        exact value is used, so ``1/rate_hz`` is the model's dt).
    :param max_steps_per_tick: the most steps one ``due`` call hands out (default one
        second of steps); beyond it steps are skipped and counted.
    """

    def __init__(self, rate_hz: Union[int, float],
                 max_steps_per_tick: Optional[int] = None) -> None:
        """Create an unstarted stepper; ``start`` anchors it to a clock reading."""
        if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f'rate_hz: must be a finite number > 0 (got {rate_hz!r})')
        self.rate_hz = rate_hz
        # steps per nanosecond as an exact fraction num/den
        per_ns = Fraction(rate_hz) / _NS_PER_S
        self._num, self._den = per_ns.numerator, per_ns.denominator
        if max_steps_per_tick is None:
            max_steps_per_tick = max(1, math.ceil(rate_hz))
        if max_steps_per_tick < 1:
            raise ValueError(f'max_steps_per_tick: must be >= 1 (got {max_steps_per_tick!r})')
        self.max_steps_per_tick = int(max_steps_per_tick)
        self.counters = StepperCounters()
        self.started = False
        self._origin_ns = 0
        self._origin_step = 0
        self._last_now_ns = 0

    @property
    def period_ns(self) -> int:
        """The nominal tick period [ns], rounded to the nearest nanosecond."""
        return round(self._den / self._num)

    def start(self, origin_ns: int, step: int = 0) -> None:
        """Anchor the lock: step ``step`` is at ``origin_ns``; steps after it follow the clock."""
        self.started = True
        self._origin_ns = int(origin_ns)
        self._origin_step = int(step)
        self._last_now_ns = int(origin_ns)
        self.counters.steps = int(step)

    def steps_at(self, now_ns: int) -> int:
        """Return the number of steps whose due time is at or before ``now_ns``."""
        return self._origin_step + (now_ns - self._origin_ns) * self._num // self._den

    def step_time_ns(self, step: int) -> int:
        """Return the clock time [ns] at which step ``step`` is due (rounded up to 1 ns)."""
        return self._origin_ns + -((self._origin_step - step) * self._den // self._num)

    def due(self, now_ns: int, done: Optional[int] = None) -> int:
        """Return how many steps to run at clock reading ``now_ns`` [ns] and count them.

        :param done: the steps the model has done (default: the steps handed out so far).
        """
        if not self.started:
            raise RuntimeError('ClockStepper.due called before start')
        c = self.counters
        c.ticks += 1
        if done is None:
            done = c.steps
        c.steps = done
        if now_ns < self._last_now_ns:
            c.clock_jumps_back += 1
            self._last_now_ns = now_ns
            self._origin_ns = now_ns
            self._origin_step = done
            c.idle_ticks += 1
            return 0
        self._last_now_ns = now_ns
        count = self.steps_at(now_ns) - done
        if count <= 0:
            c.idle_ticks += 1
            return 0
        latency = now_ns - self.step_time_ns(done + 1)
        if latency > c.worst_latency_ns:
            c.worst_latency_ns = latency
        if latency > c.recent_worst_latency_ns:
            c.recent_worst_latency_ns = latency
        if count > self.max_steps_per_tick:
            c.skipped_steps += count - self.max_steps_per_tick
            count = self.max_steps_per_tick
            self._origin_ns = now_ns
            self._origin_step = done + count
        if count > 1:
            c.late_ticks += 1
            c.catch_up_steps += count - 1
        c.steps = done + count
        return count

    def reset_recent(self) -> None:
        """Start a new window for ``recent_worst_latency_ns``."""
        self.counters.recent_worst_latency_ns = 0
