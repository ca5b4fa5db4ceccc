"""rosbag2 Jazzy's reader rules for an MCAP file, written from its C++ source.

``ros2 bag info`` and ``ros2 bag play`` open an MCAP file through rosbag2's MCAP storage
plugin, whose ``MCAPStorage::read_metadata`` (rosbag2_storage_mcap/src/mcap_storage.cpp,
branch ``jazzy``) does, in this order:

1. reads the summary; for every metadata record named ``rosbag2``: takes its
   ``serialized_metadata`` value, ``YAML::Load``s it and runs
   ``YAML::convert<rosbag2_storage::BagMetadata>::decode`` on the document's ROOT
   (rosbag2_storage/include/rosbag2_storage/yaml.hpp): any exception ends the open;
2. ``mcap_reader_->statistics().value()``: a Statistics record is mandatory
   (``std::bad_optional_access`` otherwise);
3. for every channel: its schema must exist; ``offered_qos_profiles`` channel metadata,
   if present, is decoded by ``to_rclcpp_qos_vector(text, version)``
   (rosbag2_storage/src/rosbag2_storage/qos.cpp) with the version from step 1.

A bag directory is opened by ``SequentialReader::open``
(rosbag2_cpp/src/rosbag2_cpp/readers/sequential_reader.cpp): see
:func:`check_bag_directory`.

yaml-cpp's conversions are strict in ways PyYAML and the Python MCAP readers are not:
``node["key"].as<T>()`` throws on a missing key, a string is any scalar (or ``null``),
an integer must be the whole scalar, an unsigned one has no sign, a sequence must be a
sequence. This module applies exactly those rules to composed YAML nodes (no implicit
typing), so a file that passes here is one rosbag2's decoder accepts.
"""

import os
import re

from mcap.reader import make_reader
import yaml

__all__ = ['Rosbag2RuleError', 'check_bag_directory', 'check_file', 'decode_bag_metadata',
           'decode_qos_vector']


class Rosbag2RuleError(ValueError):
    """The input breaks a rule of rosbag2's reader; the message names the key."""


_NULL = ('~', 'null', 'Null', 'NULL', '')
_TRUE = ('y', 'Y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON')
_FALSE = ('n', 'N', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF')
_LIMITS = {'int32_t': (-2**31, 2**31 - 1), 'int': (-2**31, 2**31 - 1),
           'uint32_t': (0, 2**32 - 1), 'uint64_t': (0, 2**64 - 1)}
# rmw's policy names (rmw/src/qos_string_conversions.c); an unknown name decodes as
# UNKNOWN there without an error, which a recorder should never write.
_POLICIES = {
    'history': ('system_default', 'keep_last', 'keep_all'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'best_available'),
    'durability': ('system_default', 'transient_local', 'volatile', 'best_available'),
    'liveliness': ('system_default', 'automatic', 'manual_by_topic', 'best_available'),
}


def _is_null(node):
    return isinstance(node, yaml.ScalarNode) and node.style is None and node.value in _NULL


def _get(node, key, where):
    """``node[key]`` of a map; a missing key is yaml-cpp's InvalidNode on ``as<T>()``."""
    if not isinstance(node, yaml.MappingNode):
        raise Rosbag2RuleError(f'{where}: a map is needed to read key {key!r}')
    for key_node, value in node.value:
        if isinstance(key_node, yaml.ScalarNode) and key_node.value == key:
            return value
    raise Rosbag2RuleError(f'{where}.{key}: missing (yaml-cpp InvalidNode)')


def _string(node, where):
    if _is_null(node):
        return 'null'  # yaml-cpp's as<std::string>() of a null node
    if not isinstance(node, yaml.ScalarNode):
        raise Rosbag2RuleError(f'{where}: a scalar is needed for a string')
    return node.value


def _integer(node, ctype, where):
    text = _string(node, where)
    signed = not ctype.startswith('u')
    pattern = r'[-+]?[0-9]+' if signed else r'\+?[0-9]+'
    if _is_null(node) or not re.fullmatch(pattern, text):
        raise Rosbag2RuleError(f'{where}: {text!r} is not a {ctype}')
    value = int(text)
    low, high = _LIMITS[ctype]
    if not low <= value <= high:
        raise Rosbag2RuleError(f'{where}: {value} is out of range for {ctype}')
    return value


def _boolean(node, where):
    text = _string(node, where)
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise Rosbag2RuleError(f'{where}: {text!r} is not a bool')


def _sequence(node, where):
    if not isinstance(node, yaml.SequenceNode):
        raise Rosbag2RuleError(f'{where}: a sequence is needed')
    return node.value


def _nanoseconds(node, where):
    return _integer(_get(node, 'nanoseconds', where), 'uint64_t', where + '.nanoseconds')


def _time_point(node, where):
    return _integer(_get(node, 'nanoseconds_since_epoch', where), 'uint64_t',
                    where + '.nanoseconds_since_epoch')


def _rmw_time(node, where):
    return (_integer(_get(node, 'sec', where), 'uint64_t', where + '.sec'),
            _integer(_get(node, 'nsec', where), 'uint64_t', where + '.nsec'))


def _qos(node, where):
    """``convert<rclcpp::QoS>::decode``: v8 integers or v9 policy names, auto-detected."""
    history_node = _get(node, 'history', where)
    qos = {}
    try:
        history = _integer(history_node, 'int', where + '.history')
        numeric = 0 <= history <= 3
    except Rosbag2RuleError:
        numeric = False
    for policy in ('history', 'reliability', 'durability', 'liveliness'):
        value_where = f'{where}.{policy}'
        if numeric:
            qos[policy] = _integer(_get(node, policy, where), 'int', value_where)
        else:
            name = _string(_get(node, policy, where), value_where)
            if name not in _POLICIES[policy]:
                raise Rosbag2RuleError(f'{value_where}: {name!r} is not an rmw {policy} name')
            qos[policy] = name
    if qos['history'] in ('keep_last', 1):
        qos['depth'] = _integer(_get(node, 'depth', where), 'int', where + '.depth')
    for duration in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        qos[duration] = _rmw_time(_get(node, duration, where), f'{where}.{duration}')
    qos['avoid_ros_namespace_conventions'] = _boolean(
        _get(node, 'avoid_ros_namespace_conventions', where),
        where + '.avoid_ros_namespace_conventions')
    qos['format'] = 8 if numeric else 9
    return qos


def _qos_vector(node, where):
    return [_qos(item, f'{where}[{i}]') for i, item in enumerate(_sequence(node, where))]


def decode_qos_vector(text, version):
    """``to_rclcpp_qos_vector``: the profiles of an ``offered_qos_profiles`` text."""
    if text == '':
        return []
    return _qos_vector(yaml.compose(text), 'offered_qos_profiles')


def _topic_metadata(node, version, where):
    topic = {key: _string(_get(node, key, where), f'{where}.{key}')
             for key in ('name', 'type', 'serialization_format')}
    qos_node = _get(node, 'offered_qos_profiles', where)
    if version >= 9:
        topic['offered_qos_profiles'] = _qos_vector(qos_node, where + '.offered_qos_profiles')
    elif version >= 4:
        topic['offered_qos_profiles'] = decode_qos_vector(
            _string(qos_node, where + '.offered_qos_profiles'), version)
    if version >= 7:
        topic['type_description_hash'] = _string(
            _get(node, 'type_description_hash', where), where + '.type_description_hash')
    return topic


def _file_information(node, where):
    return {'path': _string(_get(node, 'path', where), where + '.path'),
            'starting_time': _time_point(_get(node, 'starting_time', where),
                                         where + '.starting_time'),
            'duration': _nanoseconds(_get(node, 'duration', where), where + '.duration'),
            'message_count': _integer(_get(node, 'message_count', where), 'uint64_t',
                                      where + '.message_count')}


def _custom_data(node, where):
    # convert<unordered_map<string, string>>::decode iterates the node: a map's values
    # must be strings; a null node (rosbag2 writes ``custom_data: ~``) iterates nothing.
    if _is_null(node):
        return {}
    if isinstance(node, yaml.SequenceNode):
        raise Rosbag2RuleError(f'{where}: a map is needed')
    if not isinstance(node, yaml.MappingNode):
        return {}
    return {_string(key, where): _string(value, f'{where}.{key.value}')
            for key, value in node.value}


def decode_bag_metadata(text, root_key=None):
    """``YAML::convert<rosbag2_storage::BagMetadata>::decode`` of a YAML text.

    :param root_key: ``'rosbag2_bagfile_information'`` for a metadata.yaml file (rosbag2's
        MetadataIo reads that key); None for an MCAP ``serialized_metadata`` (the root).
    :returns: the decoded fields as a dict.
    :raises Rosbag2RuleError: naming the first rule the text breaks.
    """
    node = yaml.compose(text)
    where = 'root'
    if root_key is not None:
        node = _get(node, root_key, where)
        where = root_key
    metadata = {'version': _integer(_get(node, 'version', where), 'int', where + '.version')}
    version = metadata['version']
    metadata['storage_identifier'] = _string(_get(node, 'storage_identifier', where),
                                             where + '.storage_identifier')
    metadata['duration'] = _nanoseconds(_get(node, 'duration', where), where + '.duration')
    metadata['starting_time'] = _time_point(_get(node, 'starting_time', where),
                                            where + '.starting_time')
    metadata['message_count'] = _integer(_get(node, 'message_count', where), 'uint64_t',
                                         where + '.message_count')
    topics_where = where + '.topics_with_message_count'
    metadata['topics_with_message_count'] = [
        {'topic_metadata': _topic_metadata(_get(item, 'topic_metadata', f'{topics_where}[{i}]'),
                                           version, f'{topics_where}[{i}].topic_metadata'),
         'message_count': _integer(_get(item, 'message_count', f'{topics_where}[{i}]'),
                                   'uint64_t', f'{topics_where}[{i}].message_count')}
        for i, item in enumerate(_sequence(_get(node, 'topics_with_message_count', where),
                                           topics_where))]
    paths_where = where + '.relative_file_paths'
    metadata['relative_file_paths'] = [
        _string(item, paths_where)
        for item in _sequence(_get(node, 'relative_file_paths', where), paths_where)]
    if version >= 3:
        for key in ('compression_format', 'compression_mode'):
            metadata[key] = _string(_get(node, key, where), f'{where}.{key}')
    if version >= 5:
        files_where = where + '.files'
        metadata['files'] = [_file_information(item, f'{files_where}[{i}]') for i, item in
                             enumerate(_sequence(_get(node, 'files', where), files_where))]
    if version >= 6:
        metadata['custom_data'] = _custom_data(_get(node, 'custom_data', where),
                                               where + '.custom_data')
    if version >= 8:
        metadata['ros_distro'] = _string(_get(node, 'ros_distro', where), where + '.ros_distro')
    return metadata


def check_file(path):
    """Open ``path`` as ``MCAPStorage::read_metadata`` does; return what it reads.

    :returns: ``{'metadata': [decoded rosbag2 records, in file order], 'statistics':
        the Statistics record, 'qos': {topic: [profiles]}}``.
    :raises Rosbag2RuleError: naming the first rule the file breaks.
    """
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None:
            raise Rosbag2RuleError(f'{path}: no summary section')
        records = [record for record in reader.iter_metadata() if record.name == 'rosbag2']
    decoded, version = [], 8  # rosbag2 assumes < 9 without serialized_metadata
    for record in records:
        text = record.metadata.get('serialized_metadata', '')
        if text:
            decoded.append(decode_bag_metadata(text))
            version = decoded[-1]['version']
    if summary.statistics is None:
        raise Rosbag2RuleError(f'{path}: no Statistics record (statistics().value() throws)')
    qos = {}
    for channel in summary.channels.values():
        if channel.schema_id not in summary.schemas:
            raise Rosbag2RuleError(f'{path}: no schema for topic {channel.topic}')
        if 'offered_qos_profiles' in channel.metadata:
            qos[channel.topic] = decode_qos_vector(channel.metadata['offered_qos_profiles'],
                                                   version)
    return {'metadata': decoded, 'statistics': summary.statistics, 'qos': qos}


def check_bag_directory(path):
    """Open the bag directory ``path`` as ``SequentialReader::open`` does, every file.

    ``MetadataIo::read_metadata`` decodes ``metadata.yaml`` under
    ``rosbag2_bagfile_information``; an empty ``relative_file_paths`` or
    ``topics_with_message_count`` makes ``open`` return with a warning and nothing to
    play (an error here); the paths are resolved against the directory (version >= 4);
    every topic must have the first one's serialization format; each file is then
    opened by the storage plugin (:func:`check_file`) when the reader reaches it.

    :returns: ``{'metadata': the decoded metadata.yaml, 'files': {path: check_file()}}``.
    :raises Rosbag2RuleError: naming the first rule the bag breaks.
    """
    where = os.path.join(path, 'metadata.yaml')
    if not os.path.isfile(where):
        raise Rosbag2RuleError(f'{path}: no metadata.yaml')
    with open(where, encoding='utf-8') as stream:
        metadata = decode_bag_metadata(stream.read(), root_key='rosbag2_bagfile_information')
    if not metadata['relative_file_paths']:
        raise Rosbag2RuleError(f'{where}: no relative_file_paths: nothing to play')
    topics = metadata['topics_with_message_count']
    if not topics:
        raise Rosbag2RuleError(f'{where}: no topics_with_message_count: nothing to play')
    formats = {topic['topic_metadata']['serialization_format'] for topic in topics}
    if len(formats) != 1:
        raise Rosbag2RuleError(f'{where}: topics of several serialization formats {formats}')
    base = path if metadata['version'] >= 4 else os.path.dirname(path)
    files = {}
    for relative in metadata['relative_file_paths']:
        file = relative if os.path.isabs(relative) else os.path.join(base, relative)
        if not os.path.isfile(file):
            raise Rosbag2RuleError(f'{where}: the file {relative} does not exist')
        files[file] = check_file(file)
    return {'metadata': metadata, 'files': files}
