"""Reading back the MCAP files :class:`~eha_ros.recording.mcap_writer.BagWriter` writes.

Whether a file is complete and its message count (from the summary alone), and the
repair of a file torn by a kill during a commit (:func:`finish_truncated_bag`), which
scans its data section and writes the summary :mod:`eha_ros.recording.mcap_writer`
would have written. See docs/recording.md.
"""

import io
import mmap
import os
import struct
from typing import Optional
import zlib

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Metadata
import zstandard

from .mcap_writer import (
    _Chunk, _CHUNK_FIELDS, _DATA_END, _FOOTER, _FOOTER_CRC_START, _MESSAGE_INDEX_ENTRY,
    _message_indexes, _MetadataRecord, _RECORD_PREFIX, _Summary, _UINT32, _UINT64,
    _write_at, MCAP_MAGIC)

__all__ = ['complete_message_count', 'finish_truncated_bag']


def _decompress(compression, data, uncompressed_size):
    if compression == 'zstd':
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=uncompressed_size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    if compression == '':
        return data
    raise ValueError('unknown chunk compression %r' % compression)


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
