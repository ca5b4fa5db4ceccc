"""The MCAP container writer: chunks, message indexes, summary and crash-safe commits.

:class:`BagWriter` writes a file the way rosbag2's MCAP storage plugin (ROS 2 Jazzy)
writes it; the ROS side of its schemas and channels comes from
:mod:`eha_ros.recording.ros_types`. Reading back, scanning and repairing a file are
:mod:`eha_ros.recording.mcap_reader`'s. See docs/recording.md.
"""

import contextlib
import os
import struct
import time
from typing import NamedTuple, Optional
import zlib

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel, ChunkIndex, Header, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
import zstandard

from .ros_types import (message_definition, offered_qos_profiles_yaml, split_type_name,
                        type_description_hash)
from .rosbag2_metadata import bag_metadata_yaml, BagTopic

__all__ = [
    'BagFileGoneError',
    'BagOpenError',
    'BagWriter',
    'ClosingContext',
    'LIBRARY',
    'MCAP_MAGIC',
    'ZSTD_LEVEL',
]

LIBRARY = 'eha_ros mcap_bag'  # the Header record's library field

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

    The file has profile ``ros2``: one schema per message type (``pkg/msg/Type``,
    encoding ``ros2msg``, the full ``.msg`` text), one channel per topic (message
    encoding ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``), the
    messages in compressed chunks each followed by its message indexes, and a summary
    (chunk indexes, schemas, channels, statistics, metadata indexes), summary offsets
    and a footer with the summary CRC.

    The file is a complete, indexed MCAP file from the moment the constructor returns.
    Messages collect in an open chunk in memory; the chunk is committed before a message
    whose log time is ``chunk_seconds`` or more after the chunk's first message, or when
    its first message was written ``chunk_seconds`` or more of wall time ago, and by
    :meth:`flush` and :meth:`close` (:meth:`add_metadata` commits its record at once). A
    commit is one ``pwritev`` at the offset where the previous data end record began: the
    chunk, its message indexes, a new data end record, summary, summary offsets, footer
    and magic. The file only grows, so a SIGKILL loses only the open chunk; a kill during
    the write call itself may tear the file, which
    :func:`eha_ros.recording.mcap_reader.finish_truncated_bag` repairs. The summary is
    rewritten whole at each commit (it grows by 77 bytes + 10 per topic per chunk: at
    1 kHz on 8 topics, 1.1 MB after 1 h, measured 0.14 ms per commit).

    A file that leaves its path (deleted, moved away or replaced: ``st_nlink`` 0 or
    another inode at the path) is noticed at the next commit, which raises
    :class:`BagFileGoneError` before writing; :meth:`relocate` copies the open file to a
    new path and the bag goes on there.

    A commit that fails (``OSError``, e.g. a full disk) raises and keeps what it had to
    write in memory; the next commit writes it again from the same offset. Before it
    raises, the file is cut back to the end of the previous commit and the previous tail,
    which a short write may have overwritten, is written again, so the file stays the
    previous commit's complete file; if that fails too, the file is cut after its last
    whole record and the ``OSError`` says so.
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

    def uncommitted_counts(self) -> dict:
        """Return ``{channel id: messages written and not yet committed}`` (none: empty)."""
        committed = self._summary.message_counts
        return {channel: count - committed.get(channel, 0)
                for channel, count in self._sequences.items()
                if count > committed.get(channel, 0)}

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
        package, name = split_type_name(msg_type)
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
