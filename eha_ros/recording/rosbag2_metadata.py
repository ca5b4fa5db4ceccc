"""rosbag2's bag information (``BagMetadata``, version 9) as rosbag2 Jazzy writes it.

rosbag2 writes the same document in two places: the ``serialized_metadata`` value of the
``rosbag2`` metadata record inside each MCAP file (the document at the root), and a bag
directory's ``metadata.yaml`` (under the key ``rosbag2_bagfile_information``). Its MCAP
plugin decodes the record with yaml-cpp, which requires every key of the version and
each value's type: ``version`` int; ``storage_identifier``, ``compression_format``,
``compression_mode``, ``ros_distro`` strings; ``duration.nanoseconds``,
``starting_time.nanoseconds_since_epoch`` and ``message_count`` unsigned integers;
``topics_with_message_count`` a sequence of ``{topic_metadata: {name, type,
serialization_format, offered_qos_profiles: [QoS maps], type_description_hash},
message_count}``; ``relative_file_paths`` a sequence of strings; ``files`` a sequence
of ``{path, starting_time, duration, message_count}``; ``custom_data`` a map of strings
to strings. The reader then takes the counts and times from the file's Statistics
record and the topics from its channels, so a document written when a file is opened,
with zero counts, is as valid as the one written when it is closed.
"""

from typing import Mapping, Optional, Sequence

import yaml

__all__ = ['BAG_METADATA_VERSION', 'BagTopic', 'bag_metadata_yaml', 'ROOT_KEY']

BAG_METADATA_VERSION = 9
ROOT_KEY = 'rosbag2_bagfile_information'
ROS_DISTRO = 'jazzy'


class BagTopic:
    """One topic of a bag: what a channel says of it, and how many messages it holds."""

    __slots__ = ('name', 'type', 'offered_qos_profiles', 'type_description_hash',
                 'message_count')

    def __init__(self, name: str, type_name: str, offered_qos_profiles: str,
                 type_description_hash: str, message_count: int = 0):
        """Describe a topic; ``offered_qos_profiles`` is the channel's metadata text."""
        self.name = name
        self.type = type_name
        self.offered_qos_profiles = offered_qos_profiles
        self.type_description_hash = type_description_hash
        self.message_count = message_count


def bag_metadata_yaml(*, files: Sequence[Mapping], topics: Sequence[BagTopic],
                      custom_data: Optional[Mapping[str, str]] = None,
                      root_key: Optional[str] = None) -> str:
    """Return the version 9 bag information YAML of a bag made of ``files``.

    :param files: one mapping per file, in order: ``path`` (relative to the bag),
        ``starting_time_ns``, ``duration_ns``, ``message_count``. The bag's starting
        time and duration span the files that hold messages.
    :param topics: the bag's topics; ``offered_qos_profiles`` texts are embedded as the
        sequence of QoS maps version 9 stores.
    :param custom_data: string keys and string values (anything else is refused, as
        rosbag2's decoder refuses it).
    :param root_key: ``ROOT_KEY`` for a ``metadata.yaml`` file; None for the MCAP record.
    """
    custom = dict(custom_data or {})
    for key, value in custom.items():
        if not (isinstance(key, str) and isinstance(value, str)):
            raise TypeError(f'custom_data: keys and values must be strings ({key!r})')
    timed = [f for f in files if f['message_count']]  # an empty file has no times
    start = min((f['starting_time_ns'] for f in timed), default=0)
    end = max((f['starting_time_ns'] + f['duration_ns'] for f in timed), default=0)
    document = {
        'version': BAG_METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f['message_count'] for f in files),
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': topic.name,
                'type': topic.type,
                'serialization_format': 'cdr',
                'offered_qos_profiles': yaml.safe_load(topic.offered_qos_profiles) or [],
                'type_description_hash': topic.type_description_hash,
            },
            'message_count': topic.message_count,
        } for topic in topics],
        # Chunk compression is the storage's own; rosbag2's file/message compression is off.
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in files],
        'files': [{
            'path': f['path'],
            'starting_time': {'nanoseconds_since_epoch': f['starting_time_ns']},
            'duration': {'nanoseconds': f['duration_ns']},
            'message_count': f['message_count'],
        } for f in files],
        'custom_data': custom,
        'ros_distro': ROS_DISTRO,
    }
    if root_key is not None:
        document = {root_key: document}
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=False)
