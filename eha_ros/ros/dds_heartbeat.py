"""A Fast DDS profile with a short writer heartbeat, for processes that wait on acks.

A reliable writer learns that its sample arrived only at the reader's next acknowledgement,
which Fast DDS solicits with a heartbeat every 3 s by default; ``wait_for_all_acked`` then
takes seconds. Lock-step players (``eha_replay --publish --clock``, the tests' probe) set
a few milliseconds for their own writers through ``FASTRTPS_DEFAULT_PROFILES_FILE``.
"""

import os
import tempfile

__all__ = ['PROFILES_VARIABLE', 'write_heartbeat_profile']

PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'

_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="eha_fast_heartbeat" is_default_profile="true">
    <times><heartbeatPeriod><sec>0</sec><nanosec>{nanosec}</nanosec></heartbeatPeriod></times>
  </data_writer>
</profiles>
"""


def write_heartbeat_profile(period_ns: int) -> str:
    """Write the profile (heartbeat every ``period_ns`` [ns]) to a temporary file; return it.

    The caller sets ``os.environ[PROFILES_VARIABLE]`` to the path before rclpy creates its
    participant, and removes the file when done.
    """
    with tempfile.NamedTemporaryFile('w', suffix='.xml', prefix='eha_dds_',
                                     delete=False) as profile:
        profile.write(_PROFILE.format(nanosec=int(period_ns)))
    return os.path.abspath(profile.name)
