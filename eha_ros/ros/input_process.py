"""What the ``eha_node`` process sets so that a flood of inputs costs its stepping thread little.

- **the heap**: glibc gives a freed block larger than its thresholds back to the kernel
  (``munmap``, or the heap trimmed), so every large message taken costs its pages'
  faults again when the next one is copied. :func:`keep_freed_heap` keeps blocks up to
  ``HEAP_MMAP_BYTES`` on the heap and up to ``HEAP_TRIM_BYTES`` of free heap before it is
  trimmed: what a flood of large messages takes and frees is reused, and the memory
  above that goes back after it. The program calls it before rclpy starts.
- **the middleware's threads' priority** (off by default, ``OTHER_THREADS_NICE``):
  Fast DDS's reception thread copies every message of a flood into the subscription's
  queue, on the same cores as the stepping thread. Without real-time privileges a
  process cannot raise a thread's priority, but it may lower one:
  :func:`lower_other_threads` gives the threads that Python did not make (the
  middleware's reception, event and timer threads) a higher nice
  (``EhaNode(other_threads_nice=N)`` does it when its stepping thread starts), and
  Python's own threads keep theirs (the main thread runs the executor and the stop, the
  recorders' writers must keep up). Under load it makes the stepping thread's ticks
  shorter and its takes faster, but the reception behind: a message's arrival time is
  the reception's, so a flood's backlog arrives, and looks fresh to the command
  watchdog, seconds late (docs/node.md).

A take does not wait a bounded time for the middleware: Fast DDS 2.14 takes a sample
under its reader's lock and honours the reader's ``max_blocking_time`` there only when
built with ``HAVE_STRICT_REALTIME`` (ROS's build is not: ``fastrtps/config.h``), so a
take waits until the reception thread lets the lock go. No rclpy.
"""

import ctypes
import ctypes.util
import os
from typing import Collection, Dict

__all__ = ['HEAP_MMAP_BYTES', 'HEAP_TRIM_BYTES', 'keep_freed_heap', 'lower_other_threads',
           'OTHER_THREADS_NICE', 'thread_nices']

# The nice EhaNode gives the middleware's threads by default (lower_other_threads): none.
OTHER_THREADS_NICE = 0
HEAP_MMAP_BYTES = 4 * 2 ** 20
HEAP_TRIM_BYTES = 16 * 2 ** 20
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters


def keep_freed_heap() -> bool:
    """Set glibc's thresholds to ``HEAP_MMAP_BYTES`` and ``HEAP_TRIM_BYTES``; return success.

    False where the C library is not glibc (nothing changed).
    """
    name = ctypes.util.find_library('c')
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, HEAP_MMAP_BYTES)
                and mallopt(_M_TRIM_THRESHOLD, HEAP_TRIM_BYTES))


def thread_nices() -> Dict[int, int]:
    """Return ``{thread id: nice}`` of this process's threads (``/proc/self/task``)."""
    nices = {}
    for name in os.listdir('/proc/self/task'):
        try:
            nices[int(name)] = os.getpriority(os.PRIO_PROCESS, int(name))
        except OSError:  # ended since the listing
            continue
    return nices


def lower_other_threads(keep: Collection[int], nice: int) -> int:
    """Give every thread of this process but those of ``keep`` (thread ids) at least ``nice``.

    An unprivileged process may raise a thread's nice (lower its priority), not lower
    it back: the threads ``keep`` stay as they are, the others yield the CPU to them. A
    thread created later inherits its creator's nice. Returns how many were changed.
    """
    changed = 0
    for tid, current in thread_nices().items():
        if tid in keep or current >= nice:
            continue
        try:
            os.setpriority(os.PRIO_PROCESS, tid, nice)
        except OSError:  # ended since the listing
            continue
        changed += 1
    return changed
