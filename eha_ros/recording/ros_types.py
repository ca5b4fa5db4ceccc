"""The ROS side of a rosbag2 MCAP file: message definitions, type hashes and QoS metadata.

What a schema and a channel of a ``ros2`` profile file hold (the ``.msg`` text in
rosbag2's order, the ``RIHS01_`` type hash, the ``offered_qos_profiles`` YAML), read from
the ``share/<pkg>/msg/`` directories of the installed ROS packages (every
``AMENT_PREFIX_PATH`` entry, then ``sys.prefix``); nothing here imports rclpy. The
container is :mod:`eha_ros.recording.mcap_writer`'s. See docs/recording.md.
"""

from collections.abc import Mapping
from functools import lru_cache
import json
import os
import re
import sys

__all__ = [
    'MessageDefinitionNotFoundError',
    'message_definition',
    'offered_qos_profiles_yaml',
    'split_type_name',
    'type_description_hash',
]

# rosbag2 (rosbag2_cpp LocalMessageDefinitionSource) finds nested types with this
# expression, keeps them in a sorted set and appends each one once, depth first.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'))
_TYPE_NAME = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg)/)?([a-zA-Z][a-zA-Z0-9_]*)$')
_DEFINITION_SEPARATOR = '=' * 80 + '\n'

# rmw's RMW_DURATION_INFINITE as rosbag2 records it ({sec, nsec}).
_INFINITE_DURATION = (9223372036, 854775807)
_DEFAULT_QOS = {
    'history': 'keep_last',
    'depth': 10,
    'reliability': 'reliable',
    'durability': 'volatile',
    'deadline': _INFINITE_DURATION,
    'lifespan': _INFINITE_DURATION,
    'liveliness': 'automatic',
    'liveliness_lease_duration': _INFINITE_DURATION,
    'avoid_ros_namespace_conventions': False,
}
_QOS_PRESETS = {
    'reliable': {},
    'best_effort': {'reliability': 'best_effort'},
    'transient_local': {'durability': 'transient_local', 'depth': 1},
}
_QOS_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')


class MessageDefinitionNotFoundError(LookupError):
    """No installed ROS package provides the ``.msg`` (or type hash) of a message type."""


def _share_directories():
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [os.path.join(prefix, 'share') for prefix in prefixes]


def split_type_name(msg_type):
    """Return (package, type name) of ``pkg/msg/Type`` (or ``pkg/Type``)."""
    match = _TYPE_NAME.match(msg_type)
    if match is None:
        raise ValueError("message type %r is not of the form 'pkg/msg/Type'" % msg_type)
    return match.group(1), match.group(3)


def _find_interface_file(msg_type, extension):
    package, name = split_type_name(msg_type)
    searched = []
    for share in _share_directories():
        candidate = os.path.join(share, package, 'msg', name + extension)
        if os.path.isfile(candidate):
            return candidate
        searched.append(candidate)
    raise MessageDefinitionNotFoundError(
        'no %s file for %s; looked in: %s (set AMENT_PREFIX_PATH to the ROS prefix that '
        'holds share/%s)' % (extension, msg_type, ', '.join(searched), package))


@lru_cache(maxsize=None)
def _msg_text(msg_type):
    with open(_find_interface_file(msg_type, '.msg'), encoding='utf-8', newline='') as f:
        return f.read()


def _msg_dependencies(text, package):
    dependencies = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        dependencies.add(field_type if '/' in field_type else package + '/' + field_type)
    return sorted(dependencies)


@lru_cache(maxsize=None)
def message_definition(msg_type):
    """
    Return the full ``ros2msg`` definition rosbag2 stores as the schema of ``msg_type``.

    :param msg_type: ``pkg/msg/Type`` (or ``pkg/Type``).
    :raises MessageDefinitionNotFoundError: if a ``.msg`` file is not installed.
    """
    seen = set()

    def append_recursive(type_name):
        package, _ = split_type_name(type_name)
        text = _msg_text(type_name)
        parts = [text]
        for dependency in _msg_dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                parts.append('\n' + _DEFINITION_SEPARATOR + 'MSG: ' + dependency + '\n')
                parts.append(append_recursive(dependency))
        return ''.join(parts)

    return append_recursive(msg_type)


@lru_cache(maxsize=None)
def type_description_hash(msg_type):
    """
    Return the ROS 2 type description hash (``RIHS01_<sha256 hex>``) of ``msg_type``.

    It is read from the ``.json`` type description that rosidl installs beside the
    ``.msg`` file, the same value rclpy/rcl put in ``topic_type_hash``.

    :raises MessageDefinitionNotFoundError: if the type description is not installed.
    """
    package, name = split_type_name(msg_type)
    full_name = '%s/msg/%s' % (package, name)
    with open(_find_interface_file(msg_type, '.json'), encoding='utf-8') as f:
        description = json.load(f)
    for entry in description.get('type_hashes', ()):
        if entry.get('type_name') == full_name:
            return entry['hash_string']
    raise MessageDefinitionNotFoundError('no type hash for %s in its .json' % full_name)


def offered_qos_profiles_yaml(qos='reliable'):
    """
    Return the ``offered_qos_profiles`` channel metadata for one publisher.

    The text is what rosbag2 Jazzy (metadata version 9) writes with yaml-cpp: a list
    with one profile whose policies are rmw's lower-case names.

    :param qos: ``'reliable'`` (keep_last 10, reliable, volatile: rclpy's default),
        ``'best_effort'``, ``'transient_local'``, or a mapping overriding any of
        history, depth, reliability, durability, deadline, lifespan, liveliness,
        liveliness_lease_duration (durations as ``(sec, nsec)``) and
        avoid_ros_namespace_conventions.
    """
    if isinstance(qos, str):
        try:
            overrides = _QOS_PRESETS[qos]
        except KeyError:
            raise ValueError('unknown QoS preset %r; use one of %s or a mapping'
                             % (qos, ', '.join(sorted(_QOS_PRESETS)))) from None
    elif isinstance(qos, Mapping):
        unknown = set(qos) - set(_DEFAULT_QOS)
        if unknown:
            raise ValueError('unknown QoS policies: %s' % ', '.join(sorted(unknown)))
        overrides = qos
    else:
        raise TypeError('qos must be a preset name or a mapping, not %r' % (qos,))
    profile = dict(_DEFAULT_QOS, **overrides)
    lines = []
    for key in _DEFAULT_QOS:
        value = profile[key]
        if key in _QOS_DURATIONS:
            sec, nsec = value
            lines += ['%s:' % key, '  sec: %d' % sec, '  nsec: %d' % nsec]
        elif isinstance(value, bool):
            lines.append('%s: %s' % (key, 'true' if value else 'false'))
        else:
            lines.append('%s: %s' % (key, value))
    return '\n'.join(('- ' if i == 0 else '  ') + line for i, line in enumerate(lines))
