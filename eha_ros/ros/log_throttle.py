"""A throttle checked before the logger is called, for messages of the stepping thread.

rclpy's own ``throttle_duration_sec`` decides whether to log only after finding the
caller's frame and source file (``inspect.getframeinfo`` and ``os.path.realpath`` at
every call, suppressed or not): about 0.1 to 0.8 ms a call on this 2-core machine. A node
rejecting a flood of NaN inputs would call it for each, and that alone can hold its
stepping thread past a second. :class:`LogThrottle` makes the suppressed calls a clock
reading. No rclpy.
"""

import time

__all__ = ['LogThrottle']


class LogThrottle:
    """True at most once per ``period_s`` of the steady clock: ``if throttle(): log(...)``."""

    def __init__(self, period_s: float) -> None:
        """Let the first call through."""
        self._period_ns = round(period_s * 1e9)
        self._next_ns = 0

    def due(self) -> bool:
        """Return whether a call now would return True (the period is left as it is)."""
        return time.monotonic_ns() >= self._next_ns

    def __call__(self) -> bool:
        """Return True when a message may be logged now (and start a new period)."""
        now = time.monotonic_ns()
        if now < self._next_ns:
            return False
        self._next_ns = now + self._period_ns
        return True
