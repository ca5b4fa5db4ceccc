"""What the ``eha_node`` process sets before its first input, so that a flood costs a tick little.

Process-wide settings, made by the program before rclpy creates its participant:

- **the take's wait on the middleware**: Fast DDS takes a sample under its reader's lock,
  which the reception thread holds for every sample it receives, and waits for it up to
  the reader's ``max_blocking_time`` (100 ms by default). Under a flood the reception
  thread takes the lock back sample after sample, so a take can wait that long, and the
  tick with it. :func:`set_reader_profile` gives the process's readers a default profile
  of ``READER_WAIT_US``: a take that cannot have the lock by then returns nothing, and
  the message stays queued for the next tick. (A profile file the user has set is kept.)
- **the acknowledgements under sim time**: a reader answers a writer's heartbeat after its
  ``heartbeatResponseDelay`` (5 ms by default). A lock-step driver waits for the node's
  acknowledgement of its inputs before it advances ``/clock`` (``eha_replay --publish
  --clock``, the autopilot in the aircraft loop), so under ``use_sim_time`` the profile
  also has the readers answer at once (``SIM_TIME_RESPONSE_DELAY_NS``), and its writers
  heartbeat every ``SIM_TIME_HEARTBEAT_NS`` (the node waits for no acknowledgement).
- **the heap**: glibc gives a freed block larger than its thresholds back to the kernel
  (``munmap``, or the heap trimmed), so every large message taken costs its pages'
  faults again when the next one is copied. :func:`keep_freed_heap` keeps blocks up to
  ``HEAP_MMAP_BYTES`` on the heap and up to ``HEAP_TRIM_BYTES`` of free heap before it is
  trimmed: what a flood of large messages takes and frees is reused, and the memory
  above that goes back after it.

No rclpy (the profile is a file and an environment variable, the heap a C call).
"""

import ctypes
import ctypes.util
import os
from typing import Optional

from .dds_heartbeat import PROFILES_VARIABLE, write_profile

__all__ = ['HEAP_MMAP_BYTES', 'HEAP_TRIM_BYTES', 'keep_freed_heap', 'READER_WAIT_US',
           'set_reader_profile', 'SIM_TIME_HEARTBEAT_NS', 'SIM_TIME_RESPONSE_DELAY_NS']

READER_WAIT_US = 100  # the longest a take waits for the middleware's reader lock [us]
SIM_TIME_RESPONSE_DELAY_NS = 0  # under sim time: a heartbeat answered at once
SIM_TIME_HEARTBEAT_NS = 100_000_000  # under sim time: the writers' heartbeat period
HEAP_MMAP_BYTES = 4 * 2 ** 20
HEAP_TRIM_BYTES = 16 * 2 ** 20
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters


def set_reader_profile(sim_time: bool = False) -> Optional[str]:
    """Give this process's Fast DDS readers a take wait of ``READER_WAIT_US``; return the file.

    ``sim_time``: the readers also answer heartbeats at once, the writers heartbeat every
    ``SIM_TIME_HEARTBEAT_NS``. Call before rclpy creates the participant (``rclpy.init``);
    the caller removes the file when done. None (nothing set) when
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` is already set: the user's profile holds.
    """
    if os.environ.get(PROFILES_VARIABLE):
        return None
    if sim_time:
        path = write_profile(SIM_TIME_HEARTBEAT_NS, SIM_TIME_RESPONSE_DELAY_NS,
                             READER_WAIT_US * 1000)
    else:
        path = write_profile(take_wait_ns=READER_WAIT_US * 1000)
    os.environ[PROFILES_VARIABLE] = path
    return path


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
