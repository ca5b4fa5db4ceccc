"""Write MCAP files the way rosbag2's MCAP storage plugin (ROS 2 Jazzy) writes them.

A file written by :class:`BagWriter` has profile ``ros2``; one schema per message type,
named ``pkg/msg/Type`` with encoding ``ros2msg`` and the full ``.msg`` text (each nested
type appended after a line of 80 ``=`` and ``MSG: pkg/Type``, in rosbag2's order); one
channel per topic with message encoding ``cdr`` and the metadata ``offered_qos_profiles``
(the YAML rosbag2 writes) and ``topic_type_hash`` (the type's ``RIHS01_`` hash); messages
in zstd-compressed chunks, each followed by its message indexes; a summary section (chunk
indexes, schemas, channels, statistics, metadata indexes), summary offsets and a footer
with the summary CRC. So ``ros2 bag info/play``, Foxglove, ``rosbags`` and the ``mcap``
readers accept it.

The ``.msg`` texts and type hashes come from the ``share/<pkg>/msg/`` directories of the
installed ROS packages (every ``AMENT_PREFIX_PATH`` entry, then ``sys.prefix``); nothing
here imports rclpy.

Crash safety. The file on disk is a complete, indexed MCAP file from the moment the
:class:`BagWriter` constructor returns. Messages collect in an open chunk in memory. The
chunk is closed and committed before a message is added if that message's log time is
``chunk_seconds`` or more after the chunk's first message, or if the chunk's first message
was written ``chunk_seconds`` or more of wall time ago; also by :meth:`BagWriter.flush`
and :meth:`BagWriter.close` (:meth:`BagWriter.add_metadata` commits its record at once).
A commit is one ``pwritev`` call at the offset where the previous data end record began:
the chunk, its message indexes, then a new data end record, summary section, summary
offsets, footer and closing magic. The file only grows, so every commit takes it from one
complete file to the next. A process killed with SIGKILL therefore leaves a file that
every reader opens through its index (``mcap``'s ``SeekingReader``, ``rosbags``,
``@mcap/core``'s ``McapIndexedReader``; rosbag2's C++ reader is not tested here) or by
scanning (``NonSeekingReader``, ``McapStreamReader``), and loses only the open
chunk: messages spanning less than ``chunk_seconds`` of log time (0.5 s by default; call
:meth:`BagWriter.flush` when writes may pause).

The exception is a kill during the commit's write call itself, which the kernel may cut
short (it checks for a fatal signal before each page it copies): the file is then torn.
:func:`finish_truncated_bag` repairs it, keeping every chunk that was whole. The summary
grows by one chunk index (77 bytes + 10 per topic in the chunk) per chunk, so a commit
rewrites it whole: at 1 kHz on 8 topics, 1.1 MB after 1 h and 9 MB after 8 h of run,
measured 0.14 ms and 1.0 ms per commit (every 0.5 s: 0.03 % and 0.2 % of a core), and
that is also the window in which a kill tears the file. A bag directory of split parts
(``bag_directory.BagDirectoryWriter``) bounds it by the part's length.

A file that leaves its path while the bag writes it (deleted, moved away, or replaced
by another file: ``st_nlink`` 0 or another inode at the path) is noticed at the next
commit, which raises :class:`BagFileGoneError` before writing; :meth:`BagWriter.relocate`
then copies the open file to a new path and the bag goes on there, nothing lost.

A commit whose write fails (``ENOSPC``, ``EFBIG``) may have written part of its bytes over
the previous tail. Before the ``OSError`` reaches the caller, the file is cut back to the
previous data end and the previous tail (kept in memory) is written there again, into
the space the cut freed: the file is again the previous commit's complete, indexed file.
The failed commit's records stay in memory and the next commit writes them. If writing
the previous tail back fails too, the file is cut after its last whole record (the
scanning readers read it) and the ``OSError`` says that it has no footer until a commit
succeeds or :func:`finish_truncated_bag` repairs it.
"""

from collections.abc import Mapping
import contextlib
from functools import lru_cache
import io
import json
import mmap
import os
import re
import struct
import sys
import time
from typing import NamedTuple, Optional
import zlib

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import (
    Channel, ChunkIndex, Header, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
import zstandard

from .rosbag2_metadata import bag_metadata_yaml, BagTopic

__all__ = [
    'BagFileGoneError',
    'BagOpenError',
    'BagWriter',
    'ClosingContext',
    'complete_message_count',
    'MCAP_MAGIC',
    'MessageDefinitionNotFoundError',
    'finish_truncated_bag',
    'message_definition',
    'offered_qos_profiles_yaml',
    'type_description_hash',
]

LIBRARY = 'eha_ros mcap_bag'

MCAP_MAGIC = b'\x89MCAP0\r\n'
_RECORD_PREFIX = struct.Struct('<BQ')
# Message: opcode, length, channel_id, sequence, log_time, publish_time; then the data.
_MESSAGE_PREFIX = struct.Struct('<BQHIQQ')
_MESSAGE_FIELDS_SIZE = _MESSAGE_PREFIX.size - _RECORD_PREFIX.size
# Message index: opcode, length, channel_id, byte length of the (log_time, offset) pairs.
_MESSAGE_INDEX_PREFIX = struct.Struct('<BQHI')
_MESSAGE_INDEX_ENTRY = struct.Struct('<QQ')
# Chunk: message_start_time, message_end_time, uncompressed_size, uncompressed_crc; then
# the compression name (u32 length + text) and the records (u64 length + bytes).
_CHUNK_FIELDS = struct.Struct('<QQQI')
_UINT32 = struct.Struct('<I')
_UINT64 = struct.Struct('<Q')
# Footer: opcode, length, summary_start, summary_offset_start, summary_crc.
_FOOTER = struct.Struct('<BQQQI')
_FOOTER_CRC_START = _FOOTER.size - _UINT32.size
_DATA_END = _RECORD_PREFIX.pack(Opcode.DATA_END, 4) + _UINT32.pack(0)
_UINT32_MASK = 0xFFFFFFFF
_UINT64_MAX = 2 ** 64 - 1
# Linux's IOV_MAX: the most buffers one pwritev call takes.
_IOV_MAX = 1024

_COMPRESSIONS = ('zstd', 'lz4', 'none', None)
ZSTD_LEVEL = 3  # zstd's own default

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


class BagOpenError(OSError):
    """The bag file could not be created."""


class BagFileGoneError(OSError):
    """The bag's file is no longer at its path: deleted, moved away or replaced.

    Raised by a commit before it writes anything: the records it would have written stay
    in memory. :meth:`BagWriter.relocate` copies the file (still open) to a new path and
    the next commit writes them there. ``reason`` says what happened to the file.
    """

    def __init__(self, path: str, reason: str) -> None:
        """Say that the file ``path`` ``reason`` (e.g. 'was deleted')."""
        super().__init__('the MCAP bag %s %s' % (path, reason))
        self.path = path
        self.reason = reason


class MessageDefinitionNotFoundError(LookupError):
    """No installed ROS package provides the ``.msg`` (or type hash) of a message type."""


def _share_directories():
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [os.path.join(prefix, 'share') for prefix in prefixes]


def _split_type_name(msg_type):
    match = _TYPE_NAME.match(msg_type)
    if match is None:
        raise ValueError("message type %r is not of the form 'pkg/msg/Type'" % msg_type)
    return match.group(1), match.group(3)


def _find_interface_file(msg_type, extension):
    package, name = _split_type_name(msg_type)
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
        package, _ = _split_type_name(type_name)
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
    package, name = _split_type_name(msg_type)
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


def _serialized(record):
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _compressor(compression, level):
    """Return the chunk record's compression name and a function compressing bytes."""
    if compression == 'zstd':
        return 'zstd', zstandard.ZstdCompressor(level=level).compress
    if compression == 'lz4':
        import lz4.frame  # optional, as for the mcap package
        return 'lz4', lz4.frame.compress
    return '', bytes


def _decompress(compression, data, uncompressed_size):
    if compression == 'zstd':
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=uncompressed_size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    if compression == '':
        return data
    raise ValueError('unknown chunk compression %r' % compression)


def _write_at(fd, buffers, offset):
    """Write ``buffers`` at ``offset``, in one ``pwritev`` unless the kernel writes less."""
    buffers = [buffer for buffer in buffers if len(buffer)]
    end = offset + sum(len(buffer) for buffer in buffers)
    while buffers:
        written = os.pwritev(fd, buffers[:_IOV_MAX], offset)
        if written == 0:
            raise OSError('pwritev wrote nothing at offset %d' % offset)
        offset += written
        while buffers and written >= len(buffers[0]):
            written -= len(buffers.pop(0))
        if written:
            buffers[0] = bytes(memoryview(buffers[0])[written:])
    return end


def _copy_file(source, destination):
    """Copy every byte of the open file ``source`` to the open file ``destination``."""
    size, offset = os.fstat(source).st_size, 0
    while offset < size:
        try:
            copied = os.copy_file_range(source, destination, size - offset, offset, offset)
        except (AttributeError, OSError):
            data = os.pread(source, min(size - offset, 1 << 20), offset)
            copied = os.pwrite(destination, data, offset) if data else 0
        if copied == 0:
            raise OSError('copying the bag stopped at byte %d of %d' % (offset, size))
        offset += copied


def _message_indexes(pairs):
    """
    Return the message index records of a chunk, as rosbag2's and mcap's writers order them.

    :param pairs: {channel id: packed (log time [ns], offset in the chunk) pairs}, in the
        order of each channel's first message in the chunk.
    :returns: (the records, {channel id: offset of its record from the first one},
        {channel id: message count}).
    """
    parts, offsets, counts, position = [], {}, {}, 0
    for channel_id, channel_pairs in pairs.items():
        offsets[channel_id] = position
        counts[channel_id] = len(channel_pairs) // _MESSAGE_INDEX_ENTRY.size
        parts.append(_MESSAGE_INDEX_PREFIX.pack(
            Opcode.MESSAGE_INDEX, 6 + len(channel_pairs), channel_id, len(channel_pairs)))
        parts.append(channel_pairs)
        position += _MESSAGE_INDEX_PREFIX.size + len(channel_pairs)
    return b''.join(parts), offsets, counts


class _Chunk(NamedTuple):
    """A chunk record with its message indexes, to be placed after the data section."""

    record: bytes  # b'' for a chunk already in the file
    length: int
    message_indexes: bytes
    message_index_offsets: dict
    message_counts: dict
    start_ns: int
    end_ns: int
    compression: str
    compressed_size: int
    uncompressed_size: int


class _MetadataRecord(NamedTuple):
    name: str
    record: bytes


def _seal_chunk(records, pairs, compression, compress):
    """Compress a chunk's records; ``pairs`` as for :func:`_message_indexes`."""
    data = compress(records)
    times = [log_time for channel_pairs in pairs.values()
             for log_time, _ in _MESSAGE_INDEX_ENTRY.iter_unpack(channel_pairs)]
    name = compression.encode()
    fields_size = _CHUNK_FIELDS.size + _UINT32.size + len(name) + _UINT64.size
    record = b''.join((
        _RECORD_PREFIX.pack(Opcode.CHUNK, fields_size + len(data)),
        _CHUNK_FIELDS.pack(min(times), max(times), len(records), zlib.crc32(records)),
        _UINT32.pack(len(name)), name, _UINT64.pack(len(data)), data))
    indexes, offsets, counts = _message_indexes(pairs)
    return _Chunk(record, len(record), indexes, offsets, counts, min(times), max(times),
                  compression, len(data), len(records))


class _Summary:
    """The summary of what the data section holds, kept serialized, and its layout."""

    def __init__(self, data_end):
        self.data_end = data_end  # where the data end record, and so the tail, begins
        self.schemas = {}  # schema id -> Schema record
        self.channels = {}  # channel id -> Channel record
        self.chunk_indexes = bytearray()
        self.chunk_indexes_crc = 0
        self.metadata_indexes = bytearray()
        self.message_counts = {}
        self.message_start_ns = 0
        self.message_end_ns = 0
        self.chunk_count = 0
        self.metadata_count = 0

    def save(self):
        """Return the state :meth:`restore` returns to (schemas and channels excepted)."""
        return (self.data_end, len(self.chunk_indexes), self.chunk_indexes_crc,
                len(self.metadata_indexes), dict(self.message_counts), self.message_start_ns,
                self.message_end_ns, self.chunk_count, self.metadata_count)

    def restore(self, saved):
        (self.data_end, chunk_indexes_size, self.chunk_indexes_crc, metadata_indexes_size,
         self.message_counts, self.message_start_ns, self.message_end_ns, self.chunk_count,
         self.metadata_count) = saved
        del self.chunk_indexes[chunk_indexes_size:]
        del self.metadata_indexes[metadata_indexes_size:]

    def add(self, item):
        """Place a _Chunk or _MetadataRecord at the data end; return its bytes to write."""
        start = self.data_end
        if isinstance(item, _MetadataRecord):
            self.metadata_indexes += _serialized(MetadataIndex(start, len(item.record), item.name))
            self.metadata_count += 1
            self.data_end += len(item.record)
            return [item.record]
        indexes_start = start + item.length
        chunk_index = _serialized(ChunkIndex(
            message_start_time=item.start_ns, message_end_time=item.end_ns,
            chunk_start_offset=start, chunk_length=item.length,
            message_index_offsets={channel_id: indexes_start + offset for channel_id, offset
                                   in item.message_index_offsets.items()},
            message_index_length=len(item.message_indexes), compression=item.compression,
            compressed_size=item.compressed_size, uncompressed_size=item.uncompressed_size))
        self.chunk_indexes += chunk_index
        self.chunk_indexes_crc = zlib.crc32(chunk_index, self.chunk_indexes_crc)
        if not self.message_counts:
            self.message_start_ns, self.message_end_ns = item.start_ns, item.end_ns
        self.message_start_ns = min(self.message_start_ns, item.start_ns)
        self.message_end_ns = max(self.message_end_ns, item.end_ns)
        for channel_id, count in item.message_counts.items():
            self.message_counts[channel_id] = self.message_counts.get(channel_id, 0) + count
        self.chunk_count += 1
        self.data_end = indexes_start + len(item.message_indexes)
        return [item.record, item.message_indexes]

    def tail(self):
        """
        Return the data end, summary, summary offsets, footer and magic, as buffers.

        The chunk and metadata index buffers are this summary's own bytearrays, which
        :meth:`add` extends: after :meth:`restore` to the state of this call they hold
        these bytes again, so the buffers are this tail again.
        """
        summary_start = self.data_end + len(_DATA_END)
        statistics = _serialized(Statistics(
            attachment_count=0, channel_count=len(self.channels),
            channel_message_counts=self.message_counts, chunk_count=self.chunk_count,
            message_count=sum(self.message_counts.values()),
            message_end_time=self.message_end_ns, message_start_time=self.message_start_ns,
            metadata_count=self.metadata_count, schema_count=len(self.schemas)))
        # Chunk indexes first: their CRC is kept, so only the small groups are summed here.
        groups = ((Opcode.CHUNK_INDEX, self.chunk_indexes),
                  (Opcode.SCHEMA, b''.join(self.schemas.values())),
                  (Opcode.CHANNEL, b''.join(self.channels.values())),
                  (Opcode.STATISTICS, statistics),
                  (Opcode.METADATA_INDEX, self.metadata_indexes))
        buffers, summary_offsets = [_DATA_END], []
        crc, position = self.chunk_indexes_crc, summary_start
        for opcode, group in groups:
            if group:
                if opcode != Opcode.CHUNK_INDEX:
                    crc = zlib.crc32(group, crc)
                buffers.append(group)
                summary_offsets.append(_serialized(SummaryOffset(opcode, position, len(group))))
                position += len(group)
        summary_offsets = b''.join(summary_offsets)
        footer = _FOOTER.pack(Opcode.FOOTER, _FOOTER.size - _RECORD_PREFIX.size,
                              summary_start, position, 0)[:_FOOTER_CRC_START]
        crc = zlib.crc32(footer, zlib.crc32(summary_offsets, crc))
        return buffers + [summary_offsets, footer + _UINT32.pack(crc) + MCAP_MAGIC]


def _header_end(view):
    if view[:len(MCAP_MAGIC)] != MCAP_MAGIC or len(view) < len(MCAP_MAGIC) + 9:
        raise ValueError('not an MCAP file: no MCAP magic and header')
    opcode, length = _RECORD_PREFIX.unpack_from(view, len(MCAP_MAGIC))
    end = len(MCAP_MAGIC) + _RECORD_PREFIX.size + length
    if opcode != Opcode.HEADER or end > len(view):
        raise ValueError('not an MCAP file: no whole header record after the magic')
    return end


def _is_complete(view, header_end):
    """Whether the file ends with a footer whose summary is intact (its CRC matches)."""
    footer_start = len(view) - len(MCAP_MAGIC) - _FOOTER.size
    if footer_start < header_end or view[-len(MCAP_MAGIC):] != MCAP_MAGIC:
        return False
    opcode, length, summary_start, _, crc = _FOOTER.unpack_from(view, footer_start)
    if (opcode, length) != (Opcode.FOOTER, _FOOTER.size - _RECORD_PREFIX.size):
        return False
    if summary_start == 0:
        return True
    data_end = summary_start - len(_DATA_END)
    if not header_end <= data_end <= footer_start - len(_DATA_END):
        return False
    if _RECORD_PREFIX.unpack_from(view, data_end) != (Opcode.DATA_END, 4):
        return False
    summary_crc = zlib.crc32(view[footer_start:footer_start + _FOOTER_CRC_START],
                             zlib.crc32(view[summary_start:footer_start]))
    return crc in (0, summary_crc)


def _read_chunk(view, start, end):
    """Return (_Chunk, schemas, channels) of the chunk record at ``start``; None if damaged."""
    fields = view[start + _RECORD_PREFIX.size:end]
    try:
        start_ns, end_ns, uncompressed_size, crc = _CHUNK_FIELDS.unpack_from(fields)
        position = _CHUNK_FIELDS.size
        (name_size,) = _UINT32.unpack_from(fields, position)
        compression = fields[position + 4:position + 4 + name_size].decode()
        position += 4 + name_size
        (data_size,) = _UINT64.unpack_from(fields, position)
        position += _UINT64.size
        if position + data_size != len(fields):
            return None
        records = _decompress(compression, fields[position:], uncompressed_size)
    except (struct.error, UnicodeDecodeError, ValueError, RuntimeError, zstandard.ZstdError):
        return None
    if len(records) != uncompressed_size or crc not in (0, zlib.crc32(records)):
        return None
    schemas, channels, pairs = {}, {}, {}
    offset = 0
    while offset < len(records):
        opcode, length = _RECORD_PREFIX.unpack_from(records, offset)
        record_end = offset + _RECORD_PREFIX.size + length
        if opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            (record_id,) = struct.unpack_from('<H', records, offset + _RECORD_PREFIX.size)
            (schemas if opcode == Opcode.SCHEMA else channels)[record_id] = (
                records[offset:record_end])
        elif opcode == Opcode.MESSAGE:
            channel_id, _, log_time = struct.unpack_from(
                '<HIQ', records, offset + _RECORD_PREFIX.size)
            pairs.setdefault(channel_id, bytearray()).extend(
                _MESSAGE_INDEX_ENTRY.pack(log_time, offset))
        offset = record_end
    indexes, offsets, counts = _message_indexes(pairs)
    chunk = _Chunk(b'', end - start, indexes, offsets, counts, start_ns, end_ns, compression,
                   data_size, uncompressed_size)
    return chunk, schemas, channels


def _read_metadata(view, start, end):
    record = view[start:end]
    stream = ReadDataStream(io.BytesIO(record[_RECORD_PREFIX.size:]))
    try:
        metadata = Metadata.read(stream)
    except (EndOfFile, UnicodeDecodeError, struct.error):
        return None
    if stream.count != len(record) - _RECORD_PREFIX.size:
        return None
    return _MetadataRecord(metadata.name, record)


def _scan_data_section(view, header_end):
    """
    Index the whole, intact records of a data section written by :class:`BagWriter`.

    :returns: (the _Summary, the offset to write the rest at, the buffers to write there
        before the tail: the message indexes of the last chunk if they were cut).
    """
    summary = _Summary(header_end)
    position = header_end
    while position + _RECORD_PREFIX.size <= len(view):
        opcode, length = _RECORD_PREFIX.unpack_from(view, position)
        end = position + _RECORD_PREFIX.size + length
        if end > len(view):
            break
        if opcode == Opcode.CHUNK:
            parsed = _read_chunk(view, position, end)
            if parsed is None:
                break
            chunk, schemas, channels = parsed
            for record_id, record in schemas.items():
                summary.schemas.setdefault(record_id, record)
            for record_id, record in channels.items():
                summary.channels.setdefault(record_id, record)
            summary.add(chunk)
            if view[end:summary.data_end] != chunk.message_indexes:
                return summary, end, [chunk.message_indexes]
        elif opcode == Opcode.METADATA:
            metadata = _read_metadata(view, position, end)
            if metadata is None:
                break
            summary.add(metadata)
        else:
            break
        position = summary.data_end
    return summary, position, []


def complete_message_count(path) -> Optional[int]:
    """
    Return the message count of the Statistics record of the complete MCAP file ``path``.

    None when the file is not complete (no whole header, footer, or summary that matches
    its CRC: what :func:`finish_truncated_bag` repairs) or its summary holds no Statistics
    record. Only the summary is read (a part of an hour's bag: a few hundred kB of chunk
    indexes, where parsing each with the ``mcap`` library took about 0.2 s).
    """
    with open(path, 'rb') as f:
        if os.fstat(f.fileno()).st_size < 2 * len(MCAP_MAGIC) + _FOOTER.size:
            return None
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
            view = memoryview(mapped)
            try:
                return _statistics_message_count(view)
            finally:
                view.release()


def _statistics_message_count(view):
    try:
        if not _is_complete(view, _header_end(view)):
            return None
    except ValueError:
        return None
    footer_start = len(view) - len(MCAP_MAGIC) - _FOOTER.size
    _, _, position, summary_offset_start, _ = _FOOTER.unpack_from(view, footer_start)
    end = summary_offset_start or footer_start
    if not position or not position <= end <= footer_start:
        return None
    while position + _RECORD_PREFIX.size <= end:
        opcode, length = _RECORD_PREFIX.unpack_from(view, position)
        position += _RECORD_PREFIX.size
        if opcode == Opcode.STATISTICS and _UINT64.size <= length <= end - position:
            return _UINT64.unpack_from(view, position)[0]
        position += length
    return None


def finish_truncated_bag(path):
    """
    Make an MCAP file torn by a kill during a write readable again.

    :class:`BagWriter` leaves a complete file after every commit; only a kill during a
    commit's write call (or a file of a writer that writes no summary until it closes)
    leaves one without an intact footer and summary. The file is cut after its last whole
    record of the data section (a chunk that decompresses to its CRC, with its message
    indexes, rewritten if they were cut, or a metadata record) and a new data end record,
    summary, footer and magic are written there, as :class:`BagWriter` writes them. A
    complete file is left unchanged.

    :returns: the number of bytes cut (0 if the file was complete).
    :raises ValueError: if the file does not start with the MCAP magic and a header.
    """
    with open(path, 'r+b') as f:
        size = os.fstat(f.fileno()).st_size
        if size < len(MCAP_MAGIC):
            raise ValueError('%s is not an MCAP file: %d bytes' % (path, size))
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as view:
            try:
                header_end = _header_end(view)
            except ValueError as error:
                raise ValueError('%s is %s' % (path, error)) from None
            if _is_complete(view, header_end):
                return 0
            summary, cut, buffers = _scan_data_section(view, header_end)
        end = _write_at(f.fileno(), buffers + summary.tail(), cut)
        os.ftruncate(f.fileno(), end)
    return size - cut


class ClosingContext:
    """A bag writer as a context manager: its ``close`` at the end, ``abandon`` on failure."""

    def __enter__(self):
        """Return the writer itself."""
        return self

    def __exit__(self, exc_type, exc_value, traceback):
        """Close the bag, also when the block raised; abandon it if closing fails."""
        try:
            self.close()
        except BaseException:
            self.abandon()
            raise


class BagWriter(ClosingContext):
    """
    A rosbag2-compatible MCAP writer for CDR-serialized ROS 2 messages.

    Use as a context manager, or call :meth:`close` to write the last chunk::

        with BagWriter('run.mcap') as bag:
            channel = bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
            bag.write(channel, payload, log_time_ns)

    The file is a complete MCAP file after every commit (see the module documentation).
    A commit that fails (``OSError``, e.g. a full disk) raises and keeps what it had to
    write in memory; the next commit writes it again from the same offset. Before it
    raises, the file is cut back to the end of the previous commit and the previous tail,
    which a short write may have overwritten, is written again, so the file stays the
    previous commit's complete file; if that fails too, the ``OSError`` says so.
    """

    def __init__(self, path, *, chunk_seconds=0.5, compression='zstd', metadata=None,
                 rosbag2_custom_data=None, zstd_level=ZSTD_LEVEL, overwrite=True):
        """
        Create (or truncate) ``path`` and write the MCAP header and an empty summary.

        :param path: the ``.mcap`` file to write.
        :param chunk_seconds: a chunk spans less than this much log time, and it is
            committed with the first write this much wall time after its first message;
            a SIGKILL loses at most the open chunk.
        :param compression: chunk compression, ``'zstd'`` (default), ``'lz4'`` or
            ``'none'``.
        :param zstd_level: the zstd compression level of the chunks.
        :param overwrite: False to refuse an existing ``path`` (``BagOpenError`` with
            ``errno.EEXIST``) instead of truncating it.
        :param metadata: optional mapping of metadata record name to a mapping of
            string keys and values, written at once (see :meth:`add_metadata`).
        :param rosbag2_custom_data: string keys and values for the ``custom_data`` of the
            ``rosbag2`` record. That record (rosbag2's bag information, which ``ros2 bag``
            requires) is written at once, with no messages yet, and again at
            :meth:`close` with the file's topics and counts; readers take the last one.
        :raises BagOpenError: if the file cannot be created or written.
        """
        if chunk_seconds <= 0:
            raise ValueError('chunk_seconds must be positive, not %r' % (chunk_seconds,))
        if compression not in _COMPRESSIONS:
            raise ValueError("compression must be 'zstd', 'lz4' or 'none', not %r"
                             % (compression,))
        self.path = os.fspath(path)
        self._compression, self._compress = _compressor(compression, zstd_level)
        header = MCAP_MAGIC + _serialized(Header(profile='ros2', library=LIBRARY))
        self._summary = _Summary(len(header))
        try:
            # Readable: relocate() copies it.
            self._file = open(self.path, 'w+b' if overwrite else 'x+b', buffering=0)
        except OSError as error:
            raise BagOpenError(error.errno, 'cannot create MCAP bag %r: %s'
                               % (self.path, error.strerror), self.path) from error
        self._tail = self._summary.tail()  # the tail on disk, at self._summary.data_end
        try:
            _write_at(self._file.fileno(), [header] + self._tail, 0)
        except OSError as error:
            self._file.close()
            raise BagOpenError(error.errno, 'cannot write MCAP bag %r: %s'
                               % (self.path, error.strerror), self.path) from error
        self._chunk_ns = int(chunk_seconds * 1e9)
        self._flush_due_log_ns = None
        self._flush_due_wall_ns = None
        self._chunk = bytearray()  # the open chunk's records
        self._chunk_pairs = {}  # channel id -> packed (log time, offset) pairs
        self._pending = []  # _Chunk and _MetadataRecord items a failed commit did not write
        self._torn = False  # a failed rollback may have left bytes past the next tail's end
        self._schema_ids = {}
        self._channels = {}
        self._sequences = {}
        self._closed = False
        self._topics = []  # BagTopic per channel, in channel id order
        self._first_log_ns = _UINT64_MAX  # the earliest and latest log times written
        self._last_log_ns = 0
        self._rosbag2_custom_data = dict(rosbag2_custom_data or {})
        try:
            for name, data in (metadata or {}).items():
                self.add_metadata(name, data)
            self.add_metadata('rosbag2', {'serialized_metadata': self._bag_information()})
        except OSError as error:
            self.abandon()
            raise BagOpenError(error.errno, 'cannot write MCAP bag %r: %s'
                               % (self.path, error.strerror or error), self.path) from error

    def _bag_information(self):
        """Return rosbag2's bag information YAML for what has been written so far."""
        for topic in self._topics:
            topic.message_count = self._sequences[self._channels[topic.name][0]]
        first = min(self._first_log_ns, self._last_log_ns)
        files = [{'path': os.path.basename(self.path), 'starting_time_ns': first,
                  'duration_ns': self._last_log_ns - first,
                  'message_count': sum(self._sequences.values())}]
        return bag_metadata_yaml(files=files, topics=self._topics,
                                 custom_data=self._rosbag2_custom_data)

    @property
    def committed_size(self) -> int:
        """Return the size of the file as the last commit left it, in bytes."""
        return self._summary.data_end + sum(len(buffer) for buffer in self._tail)

    def _check_open(self):
        if self._closed:
            raise ValueError('the MCAP bag %r is closed' % self.path)

    def add_topic(self, topic, msg_type, qos='reliable'):
        """
        Register a topic and return its channel id for :meth:`write`.

        :param topic: the topic name, e.g. ``'/left_tab/joint_states'``.
        :param msg_type: ``pkg/msg/Type``, e.g. ``'sensor_msgs/msg/JointState'``.
        :param qos: the publisher's offered QoS, see :func:`offered_qos_profiles_yaml`.
        :raises MessageDefinitionNotFoundError: if the type's ``.msg`` is not installed.
        :raises ValueError: if the topic was added before with another type.
        """
        self._check_open()
        package, name = _split_type_name(msg_type)
        schema_name = '%s/msg/%s' % (package, name)
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != schema_name:
                raise ValueError('topic %s already has type %s, not %s'
                                 % (topic, known[1], schema_name))
            return known[0]
        definition = message_definition(schema_name)
        metadata = {
            'offered_qos_profiles': offered_qos_profiles_yaml(qos),
            'topic_type_hash': type_description_hash(schema_name),
        }
        self._topics.append(BagTopic(topic, schema_name, metadata['offered_qos_profiles'],
                                     metadata['topic_type_hash']))
        schema_id = self._schema_ids.get(schema_name)
        if schema_id is None:
            schema_id = len(self._schema_ids) + 1
            record = _serialized(Schema(id=schema_id, name=schema_name, encoding='ros2msg',
                                        data=definition.encode()))
            self._schema_ids[schema_name] = schema_id
            self._summary.schemas[schema_id] = record
            self._chunk += record
        channel_id = len(self._channels) + 1
        record = _serialized(Channel(id=channel_id, topic=topic, message_encoding='cdr',
                                     schema_id=schema_id, metadata=metadata))
        self._summary.channels[channel_id] = record
        self._chunk += record
        self._channels[topic] = (channel_id, schema_name)
        self._sequences[channel_id] = 0
        return channel_id

    def topic(self, topic) -> BagTopic:
        """Return a new :class:`BagTopic` (message count 0) of a topic added before."""
        known = self._topics[self._channels[topic][0] - 1]
        return BagTopic(known.name, known.type, known.offered_qos_profiles,
                        known.type_description_hash)

    def write(self, topic_or_channel, data, log_time_ns, publish_time_ns=None):
        """
        Write one serialized message.

        :param topic_or_channel: a channel id from :meth:`add_topic` or its topic name.
        :param data: the CDR payload (bytes-like).
        :param log_time_ns: receive time in ns (rosbag2's ``recv_timestamp``; it drives
            ``ros2 bag play``).
        :param publish_time_ns: send time in ns; defaults to ``log_time_ns``.
        :raises OSError: if the commit this write triggered failed (the message is kept).
        """
        self._check_open()
        channel_id = topic_or_channel
        if channel_id not in self._sequences:
            channel_id = self._channels[topic_or_channel][0]
        if publish_time_ns is None:
            publish_time_ns = log_time_ns
        sequence = self._sequences[channel_id] + 1
        try:
            prefix = _MESSAGE_PREFIX.pack(
                Opcode.MESSAGE, _MESSAGE_FIELDS_SIZE + len(data), channel_id,
                sequence & _UINT32_MASK, log_time_ns, publish_time_ns)
        except struct.error as error:
            raise ValueError('log_time_ns and publish_time_ns must be integers in [0, 2**64) '
                             'ns, not %r and %r' % (log_time_ns, publish_time_ns)) from error
        self._sequences[channel_id] = sequence
        if log_time_ns < self._first_log_ns:
            self._first_log_ns = log_time_ns
        if log_time_ns > self._last_log_ns:
            self._last_log_ns = log_time_ns
        now_ns = time.monotonic_ns()
        commit = self._flush_due_log_ns is not None and (
            log_time_ns >= self._flush_due_log_ns or now_ns >= self._flush_due_wall_ns)
        if commit:
            self._seal_chunk()
        pairs = self._chunk_pairs.get(channel_id)
        if pairs is None:
            pairs = self._chunk_pairs[channel_id] = bytearray()
        chunk = self._chunk
        pairs += _MESSAGE_INDEX_ENTRY.pack(log_time_ns, len(chunk))
        chunk += prefix
        chunk += data
        if self._flush_due_log_ns is None:
            self._flush_due_log_ns = log_time_ns + self._chunk_ns
            self._flush_due_wall_ns = now_ns + self._chunk_ns
        if commit:
            self._commit()

    def add_metadata(self, name, data):
        """
        Write a metadata record ``name`` with string keys and values (str() applied).

        The record is committed at once, with a new summary; the open chunk stays open.
        """
        self._check_open()
        record = _serialized(Metadata(name=name, metadata={
            str(key): str(value) for key, value in data.items()}))
        self._pending.append(_MetadataRecord(name, record))
        self._commit()

    def flush(self):
        """
        Commit the open chunk, if it holds messages, with a new summary and footer.

        Afterwards the file on disk is complete up to the last message written.
        Does nothing once the bag is closed.
        """
        if self._closed:
            return
        self._seal_chunk()
        if self._pending:
            self._commit()

    def close(self):
        """Commit the last chunk and the final ``rosbag2`` record, and close the file.

        Both are written by one commit. If it fails the bag stays open with everything
        in memory, as after a failed :meth:`flush`: a new :meth:`close` writes it all,
        :meth:`abandon` gives up (the file stays the last commit's).

        :raises BagFileGoneError: if the file is no longer at its path (then
            :meth:`relocate` and a new :meth:`close` keep everything).
        :raises OSError: if the commit failed (``ENOSPC``...).
        """
        if self._closed:
            return
        self._seal_chunk()
        pending = len(self._pending)
        try:
            self.add_metadata('rosbag2', {'serialized_metadata': self._bag_information()})
        except OSError:
            del self._pending[pending:]  # made again, with the counts and name of then
            raise
        self._closed = True
        self._file.close()

    def abandon(self) -> None:
        """Close the file as it is, writing nothing more (after a failed :meth:`close`)."""
        if not self._closed:
            self._closed = True
            self._file.close()

    def file_gone(self) -> Optional[str]:
        """Return what happened to the file if it is no longer at its path, else None.

        'was replaced by another file' (the path names another inode), 'was deleted'
        (nothing at the path, no link left) or 'is no longer at its path (moved or
        deleted)' (nothing at the path, a link elsewhere).
        """
        try:
            opened = os.fstat(self._file.fileno())
        except OSError:
            return None  # the write itself will say what is wrong
        try:
            named = os.stat(self.path)
        except FileNotFoundError:
            if opened.st_nlink == 0:
                return 'was deleted'
            return 'is no longer at its path (moved or deleted)'
        except OSError:
            return None
        if (named.st_dev, named.st_ino) != (opened.st_dev, opened.st_ino):
            return 'was replaced by another file'
        return None

    def relocate(self, path) -> None:
        """
        Copy the file, still open, to the new file ``path`` and go on writing there.

        The copy is the last commit's complete file, byte for byte, so every offset the
        summary holds stays valid; records not committed yet are written there by the
        next commit. ``path`` must not exist (it is never overwritten).

        :raises BagOpenError: if ``path`` cannot be created or the copy fails (the bag
            goes on with its old file).
        """
        self._check_open()
        path = os.fspath(path)
        try:
            new = open(path, 'x+b', buffering=0)
        except OSError as error:
            raise BagOpenError(error.errno, 'cannot create MCAP bag %r: %s'
                               % (path, error.strerror), path) from error
        try:
            _copy_file(self._file.fileno(), new.fileno())
        except OSError as error:
            new.close()
            with contextlib.suppress(OSError):
                os.unlink(path)
            raise BagOpenError(error.errno, 'cannot copy MCAP bag %r to %r: %s'
                               % (self.path, path, error.strerror or error), path) from error
        old, self._file, self.path = self._file, new, path
        old.close()

    def _seal_chunk(self):
        self._flush_due_log_ns = None
        self._flush_due_wall_ns = None
        if not self._chunk_pairs:
            return  # schema and channel records alone stay for the next chunk
        self._pending.append(_seal_chunk(
            self._chunk, self._chunk_pairs, self._compression, self._compress))
        self._chunk = bytearray()
        self._chunk_pairs = {}

    def _commit(self):
        """Write the pending records and a new tail over the old one, in one pwritev.

        :raises BagFileGoneError: before writing, if the file is no longer at its path.
        """
        gone = self.file_gone()
        if gone is not None:
            raise BagFileGoneError(self.path, gone)
        summary = self._summary
        saved = summary.save()
        buffers = []
        for item in self._pending:
            buffers += summary.add(item)
        tail = summary.tail()
        try:
            end = _write_at(self._file.fileno(), buffers + tail, saved[0])
            if self._torn:
                os.ftruncate(self._file.fileno(), end)
        except OSError as error:
            summary.restore(saved)
            self._roll_back(error)
            raise
        self._tail = tail
        self._torn = False
        self._pending.clear()

    def _roll_back(self, error):
        """
        Make the file the previous commit's again after a commit's write ``error``.

        A short write may have overwritten part of the previous tail. The file is cut at
        the previous data end and that tail written again: it fits, as the cut freed the
        space it took. The summary must already be restored to the previous commit.

        :raises OSError: if that fails too; the file is then cut at the data end again, so
            it ends after its last whole record, without a footer until the next commit
            succeeds or :func:`finish_truncated_bag` repairs it.
        """
        fd, data_end = self._file.fileno(), self._summary.data_end
        try:
            os.ftruncate(fd, data_end)
            _write_at(fd, self._tail, data_end)
        except OSError as rollback_error:
            self._torn = True
            with contextlib.suppress(OSError):  # else the scanning readers stop in the tail
                os.ftruncate(fd, data_end)
            raise OSError(
                rollback_error.errno,
                'commit to MCAP bag %r failed (%s), and writing back the tail of the previous '
                'commit failed too (%s): the file has no footer (it ends after its last whole '
                'record, which scanning readers read) until a commit succeeds or '
                'finish_truncated_bag() repairs it' % (self.path, error, rollback_error)
            ) from error
        self._torn = False
