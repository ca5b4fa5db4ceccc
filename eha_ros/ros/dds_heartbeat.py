"""Fast DDS profiles for this package's processes: heartbeats and acknowledgements.

A reliable writer learns that its sample arrived only at the reader's next acknowledgement,
which Fast DDS solicits with a heartbeat every 3 s by default; ``wait_for_all_acked`` then
takes seconds. Lock-step players (``eha_replay --publish --clock``, the tests' probe) set
a few milliseconds for their own writers through ``FASTRTPS_DEFAULT_PROFILES_FILE``. The
reader answers a heartbeat after its ``heartbeatResponseDelay`` (5 ms by default): a
process whose readers' acknowledgements another waits for at every step (the actuator
node in the lock-step aircraft loop) can have them answer at once.
"""

import os
import tempfile
from typing import Optional

__all__ = ['PROFILES_VARIABLE', 'write_profile']

PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def _duration(tag: str, ns: int) -> str:
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return f'<{tag}><sec>{sec}</sec><nanosec>{nanosec}</nanosec></{tag}>'


def write_profile(heartbeat_ns: Optional[int] = None,
                  response_delay_ns: Optional[int] = None) -> str:
    """Write a profile of default writer and reader settings to a temporary file; return it.

    ``heartbeat_ns``: the writers' heartbeat period; ``response_delay_ns``: the readers'
    heartbeat response delay (each [ns]; None: Fast DDS's default). The caller sets
    ``os.environ[PROFILES_VARIABLE]`` to the path before rclpy creates its participant
    (or passes it to a child process), and removes the file when done.
    """
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">']
    if heartbeat_ns is not None:
        parts += ['  <data_writer profile_name="eha_writer" is_default_profile="true">',
                  f'    <times>{_duration("heartbeatPeriod", heartbeat_ns)}</times>',
                  '  </data_writer>']
    if response_delay_ns is not None:
        parts += ['  <data_reader profile_name="eha_reader" is_default_profile="true">',
                  f'    <times>{_duration("heartbeatResponseDelay", response_delay_ns)}</times>',
                  '  </data_reader>']
    parts.append('</profiles>\n')
    with tempfile.NamedTemporaryFile('w', suffix='.xml', prefix='eha_dds_',
                                     delete=False) as profile:
        profile.write('\n'.join(parts))
    return os.path.abspath(profile.name)
