"""The ROS domain ids of this machine's test sessions and benchmarks, one per process.

No ROS import: ``test/ros_helpers.py`` claims one for a test process at import, and
``bench/run_all.py`` one for a whole benchmark run, through :func:`claim_domain_id`.
"""

import fcntl
import os
import tempfile

__all__ = ['claim_domain_id', 'DOMAIN_IDS', 'DOMAIN_LOCK_DIR', 'domains_in_use']

# Where the domain locks live: one file per domain id, seen by every session on the machine.
DOMAIN_LOCK_DIR = os.path.join(tempfile.gettempdir(), 'eha_ros_test_domains')
# The domain ids a session may take: those whose DDS ports stay below Linux's ephemeral
# port range (ROS 2's advice for Linux: 0 to 101); 0, everyone's default, is left alone.
DOMAIN_IDS = range(1, 102)
# The DDS specification's port mapping (RTPS 9.6.1.1): domain d's ports start at
# PB + DG * d, and every port a participant binds lies in that block of DG ports.
DDS_PORT_BASE = 7400
DDS_DOMAIN_GAIN = 250


def domains_in_use():
    """Return the domain ids that have a DDS participant on this machine now.

    A participant binds UDP ports in its domain's block of the DDS specification's port
    mapping (7400 + 250 * id, 250 ports), so a bound port there is a live participant,
    whoever started it: a node left running by a killed session, a demo, a benchmark.
    """
    in_use = set()
    for table in ('/proc/net/udp', '/proc/net/udp6'):
        try:
            with open(table) as rows:
                next(rows)
                for row in rows:
                    port = int(row.split()[1].rpartition(':')[2], 16)
                    if port >= DDS_PORT_BASE:
                        in_use.add((port - DDS_PORT_BASE) // DDS_DOMAIN_GAIN)
        except FileNotFoundError:  # no IPv6 (or no procfs): nothing bound there
            continue
    return in_use


def claim_domain_id(ids=DOMAIN_IDS, directory=DOMAIN_LOCK_DIR):
    """Return the first of ``ids`` that is free, and the open file that holds it.

    An id is free when this process can take an exclusive ``flock`` on
    ``directory/<id>.lock`` and no DDS participant is on the domain (``domains_in_use``,
    checked once the lock is held). The lock lasts as long as the returned file stays
    open (for a test process, its lifetime) and the kernel releases it when the process
    ends however it ends, so no stale lock survives a crash. Another process that claims
    an id skips every locked one, so no two live processes that claim through this
    function share a domain, and the port check keeps off a domain that a process which
    does not claim (or a node a dead session left behind) is on. Node subprocesses do not
    inherit the descriptor (``subprocess`` closes it) and need not: they end with the
    claimer (``NodeProcess``).
    """
    os.makedirs(directory, exist_ok=True)
    for domain_id in ids:
        path = os.path.join(directory, f'{domain_id}.lock')
        try:
            handle = open(path, 'a')
        except PermissionError:  # another user's lock file: not ours to take
            continue
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        if domain_id in domains_in_use():
            handle.close()
            continue
        return domain_id, handle
    raise RuntimeError(f'every ROS domain id of {ids} is locked in {directory} or in use')
