"""Every message of an MCAP file, read a few chunks at a time into one array set per topic.

The run-file reader's input (``run_file``). The records of a batch of chunks are found by
one compiled pass (numba) over their decompressed bytes, and each topic's messages are kept as
:class:`TopicMessages`: their payloads in one ``bytes`` with their offsets, and their
log times, in numpy arrays. So a topic of a million messages is three objects, not a
million, and a reader can decode a topic of same-layout messages with numpy at once
(``output_messages.decode_outputs``). The records are read in file order with the chunk
CRCs checked, so a file cut short gives every whole record before the cut.
"""

import os
import struct
from typing import Dict, Iterable, Iterator, List, Optional, Sequence, Tuple
import zlib

import numba
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
import numpy as np
import zstandard

from .mcap_writer import MCAP_MAGIC

__all__ = ['McapReadError', 'McapStream', 'read_messages', 'TopicMessages']

_CHANNEL, _MESSAGE = 0x04, 0x05
# A message record's body: channel id (u16), sequence (u32), log time and publish time
# (u64 each), then the payload.
_MESSAGE_HEADER = 22
_CHANNEL_ID = struct.Struct('<H')
_U32 = struct.Struct('<I')


class McapReadError(ValueError):
    """A file that is not MCAP, or a chunk that does not decompress or check."""


class TopicMessages:
    """One topic's messages: ``log_time``, ``publish_time`` (int64 [ns]), payloads, in order.

    ``messages[i]`` is ``(log_time, payload bytes)``, as a list of pairs would give it;
    message ``i``'s payload is ``payloads[offsets[i]:offsets[i + 1]]``: the payloads lie
    one after another in one ``bytes``, which may hold other bytes around them (the
    messages of a chunk's other topics), so that no selection copies them.
    """

    __slots__ = ('log_time', 'payloads', 'offsets', 'publish_time')

    def __init__(self, log_time: np.ndarray, payloads: bytes, offsets: np.ndarray,
                 publish_time: Optional[np.ndarray] = None) -> None:
        """Keep the arrays (``offsets`` has one element more than ``log_time``).

        ``publish_time`` defaults to ``log_time``.
        """
        self.log_time = log_time
        self.payloads = payloads
        self.offsets = offsets
        self.publish_time = log_time if publish_time is None else publish_time

    def __len__(self) -> int:
        """Return the number of messages."""
        return len(self.log_time)

    def __getitem__(self, i: int) -> Tuple[int, bytes]:
        """Return message ``i``'s ``(log_time, payload)``."""
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        return int(self.log_time[i]), self.payloads[self.offsets[i]:self.offsets[i + 1]]

    def __iter__(self):
        """Yield every message's ``(log_time, payload)``."""
        payloads, offsets = self.payloads, self.offsets.tolist()
        for log_time, start, end in zip(self.log_time.tolist(), offsets, offsets[1:]):
            yield log_time, payloads[start:end]

    @property
    def lengths(self) -> np.ndarray:
        """The payload lengths [bytes]."""
        return np.diff(self.offsets)

    def take(self, positions: Sequence[int]) -> 'TopicMessages':
        """Return the messages at ``positions`` (indices, in the order given)."""
        positions = np.asarray(positions, dtype=np.int64)
        if len(positions) == len(self) and (positions == np.arange(len(self))).all():
            return self
        starts, lengths = self.offsets[positions], self.lengths[positions]
        return TopicMessages(self.log_time[positions], _gather(self.payloads, starts, lengths),
                             _offsets(lengths), self.publish_time[positions])

    def before(self, end: int) -> 'TopicMessages':
        """Return the messages before position ``end`` (their payloads not copied)."""
        if end >= len(self):
            return self
        end = max(0, end)
        return TopicMessages(self.log_time[:end], self.payloads, self.offsets[:end + 1],
                             self.publish_time[:end])

    def since(self, first: int) -> 'TopicMessages':
        """Return the messages from position ``first`` on (their payloads not copied)."""
        if first <= 0:
            return self
        first = min(first, len(self))
        return TopicMessages(self.log_time[first:], self.payloads, self.offsets[first:],
                             self.publish_time[first:])

    @property
    def payload_view(self) -> memoryview:
        """The payloads alone, one after another (a view of ``payloads``, not a copy)."""
        return memoryview(self.payloads)[int(self.offsets[0]):int(self.offsets[-1])]

    @classmethod
    def join(cls, parts: Iterable['TopicMessages']) -> 'TopicMessages':
        """Return the messages of ``parts``, one after another."""
        parts = list(parts)
        if len(parts) == 1:
            return parts[0]
        if not parts:
            return cls(np.zeros(0, np.int64), b'', np.zeros(1, np.int64))
        return cls(np.concatenate([p.log_time for p in parts]),
                   b''.join([p.payload_view for p in parts]),
                   _offsets(np.concatenate([p.lengths for p in parts])),
                   np.concatenate([p.publish_time for p in parts]))


def _offsets(lengths):
    offsets = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return offsets


def _gather(data: bytes, starts: np.ndarray, lengths: np.ndarray) -> bytes:
    """Return the byte ranges ``[start, start + length)`` of ``data``, one after another."""
    if not len(lengths):
        return b''
    return _copy_ranges(np.frombuffer(data, np.uint8), starts, lengths,
                        int(lengths.sum())).tobytes()


@intrinsic
def _copy_bytes(typingctx, target, target_at, source, source_at, count):
    """Copy ``count`` bytes of ``source`` from ``source_at`` into ``target`` at ``target_at``.

    A ``memcpy`` (uint8 arrays, unchecked: the caller checks the ranges). numba's slice
    assignment costs about 0.1 us per call, ten times the copy of a message's payload.
    """
    signature = types.void(target, types.intp, source, types.intp, types.intp)

    def codegen(context, builder, signature, args):  # pragma: no cover (compile time)
        target, target_at, source, source_at, count = args
        target = context.make_array(signature.args[0])(context, builder, target)
        source = context.make_array(signature.args[2])(context, builder, source)
        cgutils.raw_memcpy(builder, builder.gep(target.data, [target_at]),
                           builder.gep(source.data, [source_at]), count, 1)
    return signature, codegen


@numba.njit(cache=True)
def _copy_ranges(data, starts, lengths, total):  # pragma: no cover (compiled)
    """Return ``data[start:start + length]`` of every range, one after another (uint8)."""
    out = np.empty(total, np.uint8)
    at = 0
    for k in range(len(starts)):
        if starts[k] < 0 or lengths[k] < 0 or starts[k] + lengths[k] > data.size or \
                at + lengths[k] > total:
            raise IndexError('a byte range outside the data')
        _copy_bytes(out, at, data, starts[k], lengths[k])
        at += lengths[k]
    return out


@numba.njit(cache=True)
def _by_channel(opcodes, starts, ends, channels, message, header):  # pragma: no cover
    """Return the positions of the message records long enough, by channel, stable."""
    count = np.zeros(channels.max() + 2 if channels.size else 1, np.int64)
    for k in range(opcodes.size):
        if opcodes[k] == message and ends[k] - starts[k] >= header:
            count[channels[k] + 1] += 1
    for c in range(1, count.size):  # count[c]: where channel c's messages begin
        count[c] += count[c - 1]
    positions = np.empty(count[-1], np.int64)
    for k in range(opcodes.size):
        if opcodes[k] == message and ends[k] - starts[k] >= header:
            positions[count[channels[k]]] = k
            count[channels[k]] += 1
    return positions


@numba.njit(cache=True)
def _scan(records, bounds):  # pragma: no cover (compiled; run with NUMBA_DISABLE_JIT=1 to trace)
    """Return ``(opcodes, body starts, body ends, channel ids, log times, publish times)``.

    Of the records of chunks.

    ``records`` is the chunks' decompressed bytes one after another (uint8), ``bounds``
    where each chunk's bytes end. A record is an opcode (u8), a body length (u64) and the
    body, and lies within its chunk. The last element of the result is -1 when a record
    runs past the end of its chunk (else the number of records).
    """
    size = records.size
    capacity = size // 9 + 1
    opcodes = np.empty(capacity, np.uint8)
    starts = np.empty(capacity, np.int64)
    ends = np.empty(capacity, np.int64)
    channels = np.zeros(capacity, np.int64)
    log_times = np.zeros(capacity, np.int64)
    publish_times = np.zeros(capacity, np.int64)
    count = 0
    position = 0
    chunk = 0
    while position < size:
        limit = bounds[chunk]
        if position == limit:
            chunk += 1
            continue
        if position + 9 > limit:
            return opcodes[:count], starts[:count], ends[:count], channels[:count], \
                log_times[:count], publish_times[:count], -1
        length = 0
        for b in range(8):
            length |= np.int64(records[position + 1 + b]) << (8 * b)
        start = position + 9
        end = start + length
        if length < 0 or end > limit:
            return opcodes[:count], starts[:count], ends[:count], channels[:count], \
                log_times[:count], publish_times[:count], -1
        opcode = records[position]
        opcodes[count] = opcode
        starts[count] = start
        ends[count] = end
        if opcode == 5 and length >= 22:
            channels[count] = np.int64(records[start]) | (np.int64(records[start + 1]) << 8)
            value = 0
            for b in range(8):
                value |= np.int64(records[start + 6 + b]) << (8 * b)
            log_times[count] = value
            value = 0
            for b in range(8):
                value |= np.int64(records[start + 14 + b]) << (8 * b)
            publish_times[count] = value
        count += 1
        position = end
    return opcodes[:count], starts[:count], ends[:count], channels[:count], \
        log_times[:count], publish_times[:count], count


def _decompress(compression: str, records: bytes, size: int, crc: int) -> bytes:
    """Return a chunk's records, decompressed and checked against its size and CRC."""
    if compression == 'zstd':
        try:
            data = zstandard.ZstdDecompressor().decompress(records, max_output_size=size)
        except zstandard.ZstdError as error:
            raise McapReadError(f'a chunk does not decompress: {error}') from None
    elif compression == '':
        data = records
    else:
        raise McapReadError(f'chunk compression {compression!r} is not read (zstd or none)')
    if len(data) != size:
        raise McapReadError(f'a chunk holds {len(data)} bytes, its record says {size}')
    if crc and zlib.crc32(data) != crc:
        raise McapReadError('a chunk fails its CRC check')
    return data


class _Batch:
    """The messages of chunks (or of one top-level message), per topic, in record order."""

    def __init__(self, topics: Dict[int, str]) -> None:
        self.topics = topics  # {channel id: topic}, shared with the stream: it grows
        self.messages: Dict[str, TopicMessages] = {}
        self.order: Dict[str, np.ndarray] = {}

    def chunks(self, records: List[bytes]) -> None:
        """Take the messages of consecutive chunks, given as their decompressed records."""
        data = records[0] if len(records) == 1 else b''.join(records)
        bounds = np.cumsum([len(chunk) for chunk in records], dtype=np.int64)
        buffer = np.frombuffer(data, np.uint8)
        opcodes, starts, ends, channels, log_times, publish_times, count = _scan(buffer,
                                                                                 bounds)
        if count < 0:
            raise McapReadError('a chunk record runs past the end of its chunk')
        for k in np.flatnonzero(opcodes == _CHANNEL).tolist():
            channel_id = _CHANNEL_ID.unpack_from(data, starts[k])[0]
            size = _U32.unpack_from(data, starts[k] + 4)[0]
            self.topics[channel_id] = data[starts[k] + 8:starts[k] + 8 + size].decode()
        # The messages grouped by channel (in file order within one), their payloads
        # gathered in that order into one bytes that each channel's messages share.
        messages = _by_channel(opcodes, starts, ends, channels, _MESSAGE, _MESSAGE_HEADER)
        counts = np.bincount(channels[messages]) if len(messages) else messages
        lengths = ends[messages] - starts[messages] - _MESSAGE_HEADER
        payloads = _gather(data, starts[messages] + _MESSAGE_HEADER, lengths)
        offsets, log_times = _offsets(lengths), log_times[messages]
        publish_times = publish_times[messages]
        at = 0
        for channel_id in np.flatnonzero(counts).tolist():
            if channel_id not in self.topics:
                raise McapReadError(f'a message on channel {channel_id}, never defined')
            end = at + int(counts[channel_id])
            self._add(self.topics[channel_id], messages[at:end], TopicMessages(
                log_times[at:end], payloads, offsets[at:end + 1], publish_times[at:end]))
            at = end

    def message(self, channel_id: int, log_time: int, publish_time: int, data: bytes) -> None:
        if channel_id not in self.topics:
            raise McapReadError(f'a message on channel {channel_id}, never defined')
        self._add(self.topics[channel_id], np.zeros(1, np.int64), TopicMessages(
            np.array([log_time], np.int64), data, np.array([0, len(data)], np.int64),
            np.array([publish_time], np.int64)))

    def _add(self, topic, order, messages):
        if topic in self.messages:  # two channels of one topic
            order = np.concatenate([self.order[topic], order])
            messages = TopicMessages.join([self.messages[topic], messages])
        self.messages[topic], self.order[topic] = messages, order


class _Body:
    """The fields of one record's body, read in order (MCAP: little-endian, no padding)."""

    def __init__(self, data: bytes) -> None:
        self.data, self.offset = data, 0

    def take(self, layout: struct.Struct) -> tuple:
        values = layout.unpack_from(self.data, self.offset)
        self.offset += layout.size
        return values

    def string(self) -> str:
        (size,) = self.take(_U32)
        self.offset += size
        if self.offset > len(self.data):
            raise McapReadError('a string runs past the end of its record')
        return self.data[self.offset - size:self.offset].decode()

    def string_map(self) -> Dict[str, str]:
        (size,) = self.take(_U32)
        end, pairs = self.offset + size, {}
        while self.offset < end:
            key = self.string()
            pairs[key] = self.string()
        return pairs


_OPCODE_LENGTH = struct.Struct('<BQ')
_CHUNK_HEADER = struct.Struct('<QQQI')
_CHANNEL_HEADER = struct.Struct('<HH')
_MESSAGE_FIELDS = struct.Struct('<HIQQ')
_U64 = struct.Struct('<Q')
_TOP_CHANNEL, _TOP_MESSAGE, _TOP_CHUNK, _TOP_METADATA, _TOP_FOOTER = 0x04, 0x05, 0x06, 0x0C, 0x02
# Chunks read into one batch: the Python work per batch is paid once for them (a node's
# chunk is 0.5 s of run: 4 s in a batch).
_CHUNKS_PER_BATCH = 8


class McapStream:
    """The messages of an MCAP stream, a few chunks at a time: iterate it for the batches.

    Each batch (up to ``_CHUNKS_PER_BATCH`` consecutive chunks, or a message outside
    chunks) is ``(messages, order)``:
    ``{topic: TopicMessages}`` and ``{topic: record positions}`` (the position of each
    message among the batch's records, so a reader can tell which messages of two topics
    came first). ``metadata`` (``{record name: {key: value}}``) holds every metadata
    record read so far, and once the iteration ends ``complete`` says whether the footer
    was reached (a file cut short gives every whole record before the cut). A topic's
    messages are in file order (one channel per topic, as rosbag2 writes them). The index
    records (message, chunk and metadata indexes, statistics) are skipped, unread: the
    chunks' CRCs check what is read. ``topics`` is ``{channel id: topic}`` of the
    channels read so far.

    :raises McapReadError: (iterating) not MCAP, or a corrupt chunk (its CRC, its
        compression, its records).
    """

    def __init__(self, stream) -> None:
        """Read ``stream`` (a binary file, at its start) when iterated."""
        self.stream = stream
        self.metadata: Dict[str, dict] = {}
        self.complete = False
        self.topics: Dict[int, str] = {}

    def __iter__(self) -> Iterator[Tuple[Dict[str, TopicMessages], Dict[str, np.ndarray]]]:
        """Yield each batch's ``(messages, order)``, in file order."""
        chunks = []  # the records of chunks read and not yet yielded
        try:
            for opcode, data in self._records():
                if opcode == _TOP_CHUNK:
                    chunks.append(self._chunk_records(data))
                    if len(chunks) < _CHUNKS_PER_BATCH:
                        continue
                yield from self._batches(chunks)
                chunks = []
                if opcode != _TOP_CHUNK:
                    yield from self._batches([], self._record(opcode, data))
        except McapReadError:  # every chunk before the corrupt one, each on its own
            for records in chunks:
                yield from self._batches([records])
            raise
        yield from self._batches(chunks)

    def _records(self):
        """Yield ``(opcode, body)`` of each record read; note ``complete`` at the footer."""
        stream = self.stream
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise McapReadError('no MCAP magic')
        position = stream.tell()
        end = stream.seek(0, os.SEEK_END)
        stream.seek(position)
        while True:
            head = stream.read(_OPCODE_LENGTH.size)
            position += len(head)
            if len(head) < _OPCODE_LENGTH.size:
                return
            opcode, length = _OPCODE_LENGTH.unpack(head)
            if opcode == _TOP_FOOTER:
                self.complete = True
                return
            if length > end - position:
                return  # cut short in this record
            position += length
            if opcode not in (_TOP_CHANNEL, _TOP_MESSAGE, _TOP_CHUNK, _TOP_METADATA):
                stream.seek(position)  # an index, statistics, ...: not needed
                continue
            yield opcode, stream.read(length)

    def _batches(self, chunks, batch=None):
        """Yield the batch of ``chunks`` (decompressed records), or ``batch``, if not empty."""
        if chunks:
            batch = _Batch(self.topics)
            batch.chunks(chunks)
        if batch is not None and batch.messages:
            yield batch.messages, batch.order

    @staticmethod
    def _chunk_records(data):
        """Return a chunk record's records, decompressed and checked."""
        body = _Body(data)
        try:
            _, _, size, crc = body.take(_CHUNK_HEADER)
            compression = body.string()
            (records_length,) = body.take(_U64)
        except (struct.error, UnicodeDecodeError) as error:
            raise McapReadError(f'a record does not parse: {error}') from None
        return _decompress(compression, data[body.offset:body.offset + records_length], size,
                           crc)

    def _record(self, opcode, data):
        """Read a record outside chunks: a metadata record, a channel or a message."""
        body = _Body(data)
        batch = _Batch(self.topics)
        try:
            if opcode == _TOP_METADATA:
                name = body.string()
                self.metadata[name] = body.string_map()
            elif opcode == _TOP_CHANNEL:
                channel_id, _ = body.take(_CHANNEL_HEADER)
                self.topics[channel_id] = body.string()
            else:
                channel_id, _, log_time, publish_time = body.take(_MESSAGE_FIELDS)
                batch.message(channel_id, log_time, publish_time, data[body.offset:])
        except (struct.error, UnicodeDecodeError) as error:
            raise McapReadError(f'a record does not parse: {error}') from None
        return batch


def read_messages(stream) -> Tuple[Dict[str, dict], Dict[str, TopicMessages], bool]:
    """Return ``(metadata, {topic: TopicMessages}, complete)`` of an MCAP stream.

    Every batch of :class:`McapStream` at once: a topic's messages in file order.

    :raises McapReadError: not MCAP, or a corrupt chunk (its CRC, its compression, its
        records).
    """
    reader = McapStream(stream)
    parts: Dict[str, List[TopicMessages]] = {}
    for messages, _ in reader:
        for topic, received in messages.items():
            parts.setdefault(topic, []).append(received)
    for topic in reader.topics.values():
        parts.setdefault(topic, [])  # a topic without messages
    return reader.metadata, {topic: TopicMessages.join(received)
                             for topic, received in parts.items()}, reader.complete
