"""Wait until a condition holds, retrying an action, within a deadline."""

import time
from typing import Callable, Optional, Type

from rclpy.executors import Executor

__all__ = ['spin_until', 'wait_until']


def wait_until(condition: Callable[[], bool], timeout_s: float, what: str,
               wait: Callable[[], None], *, retry: Optional[Callable[[], None]] = None,
               retry_period_s: float = 0.1, error: Type[Exception] = TimeoutError) -> None:
    """Call ``wait()`` until ``condition()``; call ``retry()`` every ``retry_period_s``.

    :raises error: ``timed out after T s waiting for WHAT`` past ``timeout_s`` [s].
    """
    deadline = time.monotonic() + timeout_s
    next_retry = time.monotonic() + retry_period_s
    while not condition():
        now = time.monotonic()
        if now > deadline:
            raise error(f'timed out after {timeout_s:g} s waiting for {what}')
        if retry is not None and now > next_retry:
            retry()
            next_retry = now + retry_period_s
        wait()


def spin_until(executor: Executor, condition: Callable[[], bool], timeout_s: float, what: str,
               *, retry: Optional[Callable[[], None]] = None, retry_period_s: float = 0.1,
               spin_s: float = 0.005, error: Type[Exception] = TimeoutError) -> None:
    """Spin ``executor`` until ``condition()`` (``wait_until`` with a spin as the wait)."""
    wait_until(condition, timeout_s, what, lambda: executor.spin_once(timeout_sec=spin_s),
               retry=retry, retry_period_s=retry_period_s, error=error)
