"""The node's recorded extras: other nodes' topics recorded into the run's bag.

``record_topics`` (a node parameter, docs/node.md) lists them as ``'/topic:pkg/msg/Type'``
(``pkg/Type`` is taken as ``pkg/msg/Type``). :func:`parse_record_topics` checks each entry
as the recorder needs it: an absolute ROS topic name (a token of letters, digits and ``_``
not starting with a digit after each ``/``), a message type whose definition and type hash
are installed (``ros_types``), no topic twice and none of the node's own recorded topics.
Their messages are recorded as received, on a channel each, with no step-table row: they
are not actuator inputs, and replay does not apply them (docs/run_file.md).
"""

import re
from typing import Iterable, List, Tuple

from .ros_types import message_definition, split_type_name, type_description_hash

__all__ = ['parse_record_topic', 'parse_record_topics', 'RECORD_TOPIC_LOSS_KINDS']

# The kinds of a recorded extra's losses ('<topic>/<kind>' in the run file's totals):
# reported lost by the middleware on the way, or still queued at the stop after the
# drain's recording time (taken and counted, not recorded).
RECORD_TOPIC_LOSS_KINDS = ('lost', 'unrecorded_at_shutdown')
_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')


def _check_topic(topic: str) -> None:
    if not topic.startswith('/'):
        raise ValueError(f'topic {topic!r} is not absolute (it must start with /)')
    tokens = topic[1:].split('/')
    if topic == '/' or not all(_TOKEN.match(token) for token in tokens):
        raise ValueError(f'topic {topic!r} is not a ROS topic name (after each /: a letter or '
                         '_, then letters, digits or _)')


def parse_record_topic(entry: str) -> Tuple[str, str]:
    """Return ``(topic, 'pkg/msg/Type')`` of one entry ``'/topic:pkg/msg/Type'``.

    :raises ValueError: naming what is wrong (the form, the name, the type).
    """
    topic, colon, msg_type = entry.strip().partition(':')
    if not colon or not msg_type:
        raise ValueError(f'{entry!r} is not TOPIC:TYPE (e.g. /aircraft/imu:sensor_msgs/msg/Imu)')
    _check_topic(topic)
    try:
        package, name = split_type_name(msg_type)
    except ValueError as error:
        raise ValueError(f'{topic}: {error}') from None
    full = f'{package}/msg/{name}'
    try:
        message_definition(full)
        type_description_hash(full)
    except (LookupError, OSError) as error:
        raise ValueError(f'{topic}: unknown message type {full}: '
                         + ' '.join(str(error).split())) from None
    return topic, full


def parse_record_topics(entries: Iterable[str],
                        own_topics: Iterable[str] = ()) -> List[Tuple[str, str]]:
    """Return ``[(topic, type)]`` of the entries, in order.

    :param own_topics: the topics the node records itself (refused: they would be two
        channels of one topic).
    :raises ValueError: naming the first bad entry.
    """
    own = set(own_topics)
    parsed, seen = [], set()
    for entry in entries:
        topic, msg_type = parse_record_topic(entry)
        if topic in seen:
            raise ValueError(f'topic {topic} is listed twice')
        if topic in own:
            raise ValueError(f'topic {topic} is one the node records itself')
        seen.add(topic)
        parsed.append((topic, msg_type))
    return parsed
