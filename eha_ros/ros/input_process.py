"""What the ``eha_node`` process sets for its inputs: acknowledgements, the heap, priorities.

- **the acknowledgements under sim time**: a reader answers a writer's heartbeat after its
  ``heartbeatResponseDelay`` (5 ms by default). A lock-step driver waits for the node's
  acknowledgement of its inputs before it advances ``/clock`` (``eha_replay --publish
  --clock``, the autopilot in the aircraft loop), so under ``use_sim_time``
  :func:`set_sim_time_profile` gives the process's readers a default profile that answers
  at once (``SIM_TIME_RESPONSE_DELAY_NS``), and its writers a heartbeat every
  ``SIM_TIME_HEARTBEAT_NS`` (the node waits for no acknowledgement). The program sets it
  before rclpy creates its participant; a profile file the user has set is kept.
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
import os
from typing import Collection, Dict, Optional

from .dds_heartbeat import PROFILES_VARIABLE, write_profile

__all__ = ['HEAP_MMAP_BYTES', 'HEAP_TRIM_BYTES', 'keep_freed_heap', 'lower_other_threads',
           'OTHER_THREADS_NICE', 'set_sim_time_profile', 'SIM_TIME_HEARTBEAT_NS',
           'SIM_TIME_RESPONSE_DELAY_NS', 'thread_nices']

# The nice EhaNode gives the middleware's threads by default (lower_other_threads): none.
OTHER_THREADS_NICE = 0
SIM_TIME_RESPONSE_DELAY_NS = 0  # under sim time: a heartbeat answered at once
SIM_TIME_HEARTBEAT_NS = 100_000_000  # under sim time: the writers' heartbeat period
HEAP_MMAP_BYTES = 4 * 2 ** 20
HEAP_TRIM_BYTES = 16 * 2 ** 20
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters


def set_sim_time_profile() -> Optional[str]:
    """Give this process's readers and writers the sim-time acknowledgements; return the file.

    The readers answer heartbeats at once, the writers heartbeat every
    ``SIM_TIME_HEARTBEAT_NS``. Call before rclpy creates the participant (``rclpy.init``);
    the caller removes the file when done. None (nothing set) when
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` is already set: the user's profile holds.
    """
    if os.environ.get(PROFILES_VARIABLE):
        return None
    path = write_profile(SIM_TIME_HEARTBEAT_NS, SIM_TIME_RESPONSE_DELAY_NS)
    os.environ[PROFILES_VARIABLE] = path
    return path


def keep_freed_heap() -> bool:
    """Set glibc's thresholds to ``HEAP_MMAP_BYTES`` and ``HEAP_TRIM_BYTES``; return success.

    False where the C library is not glibc (nothing changed).
    """
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the C library's, among the process's symbols
    except (OSError, AttributeError):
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
