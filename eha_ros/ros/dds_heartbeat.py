"""A Fast DDS profile with a short writer heartbeat, for processes that wait on acks.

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

__all__ = ['PROFILES_VARIABLE', 'write_heartbeat_profile']

PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'

_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="eha_fast_heartbeat" is_default_profile="true">
    <times><heartbeatPeriod><sec>0</sec><nanosec>{nanosec}</nanosec></heartbeatPeriod></times>
  </data_writer>{reader}
</profiles>
"""
_READER = """
  <data_reader profile_name="eha_prompt_acknowledgement" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>{sec}</sec><nanosec>{nanosec}</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>"""


def write_heartbeat_profile(period_ns: int, response_delay_ns: Optional[int] = None) -> str:
    """Write the profile (heartbeat every ``period_ns`` [ns]) to a temporary file; return it.

    ``response_delay_ns``: also the readers' heartbeat response delay [ns] (default: Fast
    DDS's). The caller sets ``os.environ[PROFILES_VARIABLE]`` to the path before rclpy
    creates its participant (or passes it to a child process), and removes the file when
    done.
    """
    reader = ''
    if response_delay_ns is not None:
        sec, nanosec = divmod(int(response_delay_ns), 1_000_000_000)
        reader = _READER.format(sec=sec, nanosec=nanosec)
    with tempfile.NamedTemporaryFile('w', suffix='.xml', prefix='eha_dds_',
                                     delete=False) as profile:
        profile.write(_PROFILE.format(nanosec=int(period_ns), reader=reader))
    return os.path.abspath(profile.name)
