"""Bag directories as ``ros2 bag record`` makes them: ``metadata.yaml`` and split parts.

A bag directory ``<dir>/<name>/`` holds ``metadata.yaml`` (rosbag2's bag information,
version 9, under the key ``rosbag2_bagfile_information``) and the parts
``<name>_0.mcap``, ``<name>_1.mcap``, ... :class:`BagDirectoryWriter` writes one with
:class:`~eha_ros.recording.mcap_writer.BagWriter` parts; :func:`bag_parts` tells a reader
which files make up the bag at a path, whether that is a directory, one part or a
single-file bag of earlier versions.

Splitting follows rosbag2 Jazzy (``SequentialWriter::should_split_bagfile``): before a
message is written, the open part is closed and the next one opened if the part's file
is ``max_size_bytes`` or more (here: as its last commit left it, so a part ends at most
one chunk later than rosbag2's would) or if the message's log time is more than
``max_duration_ns`` after the part's first message. A part always holds at least one
message. Each part is a complete MCAP file that every reader opens on its own: every
channel and schema, the metadata records (see :class:`BagDirectoryWriter`) and its own
``rosbag2`` record, as rosbag2 itself writes a new file at a split. Message sequence
numbers count per part, from 1.

``metadata.yaml`` is replaced atomically (a temporary file in the directory, fsync,
``os.replace``, fsync of the directory) when the bag opens, at each split, at a
relocation and at close, so it is valid at every moment; between splits it lists the
open part with the counts it had when it opened (none). A killed writer leaves every
closed part complete and listed with its counts, and the open part as
:class:`~eha_ros.recording.mcap_writer.BagWriter` leaves a file (its last commit); killed
during a split, it may also leave the next part made but not yet listed, or not even
holding a whole header: :func:`bag_parts` reads the bag in every one of these states
(a test kills a writer splitting every 200 ms at random moments).

Commit cost. A part's commit rewrites that part's summary, which grows by one chunk
index per chunk: splitting bounds it by the part's limits, whatever the run's length.
"""

import contextlib
import errno
import math
import os
import re
import tempfile
from typing import List, Optional

import yaml

from .mcap_reader import complete_message_count, finish_truncated_bag
from .mcap_writer import (BagFileGoneError, BagOpenError, BagWriter, ClosingContext,
                          MCAP_MAGIC)
from .rosbag2_metadata import bag_metadata_yaml, ROOT_KEY
from ..model.parameters import ParameterError

__all__ = ['BagDirectoryError', 'BagDirectoryWriter', 'METADATA_FILE', 'MIN_SPLIT_DURATION_S',
           'MIN_SPLIT_SIZE_MB', 'SPLIT_LIMITS', 'SPLIT_RETRY_NS', 'bag_parts',
           'check_split_limit', 'split_limit_rule']

METADATA_FILE = 'metadata.yaml'
_HEADER_PREFIX_SIZE = len(MCAP_MAGIC) + 1 + 8  # the magic, the opcode and the length
SPLIT_RETRY_NS = 10**9  # log time between two tries of a split that failed
_RESERVED_METADATA = 'rosbag2'  # each part's own, written by its BagWriter
# The smallest split limits a node takes (0: no limit). Every part repeats the run's
# identity, schemas and channels (tens of kB) and a split creates a file and replaces
# metadata.yaml with two fsyncs: parts of at least 10 s and 1 MB keep that a small share
# of the run's bytes and time (and a part is never split before its data is what it
# repeats, whatever the limits).
MIN_SPLIT_DURATION_S = 10.0
MIN_SPLIT_SIZE_MB = 1.0
SPLIT_LIMITS = {'record_max_duration_s': (MIN_SPLIT_DURATION_S, 's'),
                'record_max_size_mb': (MIN_SPLIT_SIZE_MB, 'MB')}


def split_limit_rule(name: str) -> str:
    """Return the rule a split limit (``record_max_duration_s``, ...) must follow."""
    minimum, unit = SPLIT_LIMITS[name]
    return f'0 (no limit) or a finite number >= {minimum:g} [{unit}]'


def check_split_limit(name: str, value: float) -> None:
    """Refuse a split limit below its minimum (``SPLIT_LIMITS``).

    :raises ParameterError: naming the limit, its rule and the value.
    """
    minimum, _ = SPLIT_LIMITS[name]
    if not (value == 0.0 or (math.isfinite(value) and value >= minimum)):
        raise ParameterError(name, split_limit_rule(name), value)


class BagDirectoryError(ValueError):
    """The path is not a readable bag, or its ``metadata.yaml`` does not match its parts."""


def _part_number(name, bag_name):
    match = re.fullmatch(re.escape(bag_name) + r'_([0-9]+)\.mcap', name)
    return int(match.group(1)) if match else None


class _Part:
    """What the bag knows of one part: its file name and what it holds."""

    __slots__ = ('name', 'first_ns', 'last_ns', 'count', 'data_bytes', 'base_size')

    def __init__(self, name, base_size=0):
        self.name = name
        self.first_ns = None
        self.last_ns = None
        self.count = 0
        self.data_bytes = 0  # the messages' payload bytes
        self.base_size = base_size  # the file's size when it opened: what every part repeats

    def add(self, log_time_ns, size):
        if self.first_ns is None or log_time_ns < self.first_ns:
            self.first_ns = log_time_ns
        if self.last_ns is None or log_time_ns > self.last_ns:
            self.last_ns = log_time_ns
        self.count += 1
        self.data_bytes += size

    def file_information(self):
        first = self.first_ns or 0
        return {'path': self.name, 'starting_time_ns': first,
                'duration_ns': (self.last_ns or first) - first, 'message_count': self.count}


class BagDirectoryWriter(ClosingContext):
    """
    Write a bag directory of split MCAP parts, with the interface of ``BagWriter``.

    ``add_topic``, ``write``, ``add_metadata``, ``flush``, ``close``, ``abandon`` and
    ``file_gone`` behave as :class:`~eha_ros.recording.mcap_writer.BagWriter`'s, on the open
    part; channel ids are the same in every part. ``path`` is the directory,
    ``part_path`` the open part's file. The metadata records (the constructor's
    ``metadata`` and every :meth:`add_metadata`, except the reserved ``rosbag2``) are
    written in the open part and again at the start of every later part, the last
    record of each name, so each part carries the bag's identity; a record added after
    a split is in the parts from the open one on.

    A split that fails (``ENOSPC`` creating the next part or committing the open one)
    leaves the open part open with everything, writes the message there, and raises
    ``OSError`` saying so; it is tried again at the first write ``SPLIT_RETRY_NS`` (1 s)
    of log time later, so the writer goes on when space returns.

    A split never costs more than the data it holds: a part is not split before its
    messages' payloads are at least as many bytes as the part had when it opened (its
    header, metadata records and summary, which every part repeats), whatever the limits.

    When the open part cannot be written at all (a commit failed on a full disk), the
    writer can :meth:`suspend` (give the part up as its last commit left it) and later
    :meth:`resume` in a new part. A closed part that leaves the directory is noticed at
    the next commit: ``lost_parts`` names it.
    """

    def __init__(self, path, *, max_duration_ns: int = 0, max_size_bytes: int = 0,
                 chunk_seconds: float = 0.5, compression: str = 'zstd', metadata=None,
                 rosbag2_custom_data=None) -> None:
        """
        Create the directory ``path``, its first part and its ``metadata.yaml``.

        :param path: the bag directory; it must not exist (its parent is created). Its
            name names the parts.
        :param max_duration_ns: split when a message's log time is more than this after
            the open part's first message (rosbag2's ``max_bagfile_duration``); 0: never.
        :param max_size_bytes: split when the open part's file is this size or more
            (rosbag2's ``max_bagfile_size``); 0: never.
        :param chunk_seconds: ``compression``, ``metadata``, ``rosbag2_custom_data``: as for
            :class:`~eha_ros.recording.mcap_writer.BagWriter`, for every part.
        :raises BagOpenError: if the directory exists (``errno.EEXIST``) or cannot be
            made, or the first part or ``metadata.yaml`` cannot be written (nothing is
            left behind).
        :raises ValueError: for a negative limit or the metadata name ``rosbag2``.
        """
        if max_duration_ns < 0 or max_size_bytes < 0:
            raise ValueError('split limits must be 0 (no split) or positive, not %r and %r'
                             % (max_duration_ns, max_size_bytes))
        metadata = dict(metadata or {})
        if _RESERVED_METADATA in metadata:
            raise ValueError('the metadata name %r is reserved' % _RESERVED_METADATA)
        self.path = os.fspath(path)
        self.name = os.path.basename(os.path.normpath(self.path))
        self._max_duration_ns = max_duration_ns
        self._max_size_bytes = max_size_bytes
        self._part_options = {'chunk_seconds': chunk_seconds, 'compression': compression,
                              'rosbag2_custom_data': rosbag2_custom_data}
        self._custom_data = dict(rosbag2_custom_data or {})
        self._metadata = metadata  # name -> the last record of that name
        self._topics = []  # (topic, msg_type, qos) in channel id order
        self._bag_topics = {}  # topic -> BagTopic with the bag's message count
        self._channel_topics = {}  # channel id -> topic
        self._topic_channels = {}  # topic -> channel id
        self._parts = []  # _Part per part file, in order; the last one is open
        self._split_retry_ns = None  # log time before which a failed split is not retried
        self._suspended = False  # no open part: given up after a write failed
        self._unrepaired = None  # the part given up, if it still needs finish_truncated_bag
        self.lost_parts = []  # closed parts found missing at a commit, in the order found
        self._yaml_stale = False  # metadata.yaml could not be replaced since the last change
        self._closed = False
        try:
            os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
            os.mkdir(self.path)
        except OSError as error:
            raise BagOpenError(error.errno, 'cannot create bag directory %r: %s'
                               % (self.path, error.strerror), self.path) from error
        try:
            self._part = self._open_part()
            self._write_metadata_yaml()
        except OSError as error:
            if self._parts:
                self._part.abandon()
            with contextlib.suppress(OSError):
                for entry in os.listdir(self.path):
                    os.unlink(os.path.join(self.path, entry))
                os.rmdir(self.path)
            if isinstance(error, BagOpenError):
                raise
            raise BagOpenError(error.errno, 'cannot write bag directory %r: %s'
                               % (self.path, error.strerror or error), self.path) from error

    @property
    def part_path(self) -> str:
        """Return the open part's file."""
        return os.path.join(self.path, self._parts[-1].name)

    def _next_part_name(self):
        """Return the name of the next part: one past the highest number used or present."""
        numbers = [_part_number(part.name, self.name) for part in self._parts]
        if os.path.isdir(self.path):
            numbers += [_part_number(entry, self.name) for entry in os.listdir(self.path)]
        number = max((n for n in numbers if n is not None), default=-1) + 1
        return '%s_%d.mcap' % (self.name, number)

    def _open_part(self):
        """Create the next part with every topic and metadata record; return its writer."""
        name = self._next_part_name()
        path = os.path.join(self.path, name)
        try:
            part = BagWriter(path, metadata=self._metadata, overwrite=False,
                             **self._part_options)
        except BagOpenError as error:
            if error.errno != errno.EEXIST and os.path.lexists(path):
                os.unlink(path)  # made here and left incomplete; an existing file is kept
            raise
        for topic, msg_type, qos in self._topics:
            part.add_topic(topic, msg_type, qos)
        self._parts.append(_Part(name, part.committed_size))
        return part

    def _write_metadata_yaml(self):
        """Replace ``metadata.yaml`` atomically with the bag as it is now."""
        self._yaml_stale = True
        text = bag_metadata_yaml(
            files=[part.file_information() for part in self._parts],
            topics=list(self._bag_topics.values()), custom_data=self._custom_data,
            root_key=ROOT_KEY)
        descriptor, temporary = tempfile.mkstemp(prefix='.' + METADATA_FILE + '.',
                                                 dir=self.path)
        try:
            os.fchmod(descriptor, 0o644)  # not mkstemp's 0o600: any reader of the bag reads it
            with os.fdopen(descriptor, 'w', encoding='utf-8') as stream:
                stream.write(text)
                stream.flush()
                os.fsync(stream.fileno())
            os.replace(temporary, os.path.join(self.path, METADATA_FILE))
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
            raise
        directory = os.open(self.path, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(directory)
        finally:
            os.close(directory)
        self._yaml_stale = False

    def _check_open(self):
        if self._closed:
            raise ValueError('the bag directory %r is closed' % self.path)
        if self._suspended:
            raise OSError(errno.EIO, 'the bag directory %r has no open part (suspended after '
                          'a failed write; resume() opens one)' % self.path)

    @property
    def suspended(self) -> bool:
        """Whether the bag has no open part (see :meth:`suspend`)."""
        return self._suspended

    def add_topic(self, topic, msg_type, qos='reliable'):
        """Register a topic in every part; return its channel id (see ``BagWriter``)."""
        self._check_open()
        channel = self._part.add_topic(topic, msg_type, qos)
        if channel not in self._channel_topics:
            self._channel_topics[channel] = topic
            self._topic_channels[topic] = channel
            self._topics.append((topic, msg_type, qos))
            self._bag_topics[topic] = self._part.topic(topic)
        return channel

    def _split_due(self, log_time_ns):
        part = self._parts[-1]
        if part.count == 0 or part.data_bytes < part.base_size:
            return False
        if self._split_retry_ns is not None and log_time_ns < self._split_retry_ns:
            return False
        return bool(
            (self._max_size_bytes and self._part.committed_size >= self._max_size_bytes)
            or (self._max_duration_ns
                and log_time_ns - part.first_ns > self._max_duration_ns))

    def _split(self):
        """
        Close the open part and go on in a new one; on failure, as if nothing was tried.

        The new part is made first, so that a failure leaves the open part open.
        """
        old = self._part
        old_path = self.part_path
        try:
            new = self._open_part()
        except OSError as error:
            raise OSError(error.errno, 'cannot split bag %r: %s; the open part %s is kept '
                          'with every message' % (self.path, error, old_path)) from error
        try:
            old.close()
        except OSError as error:
            new.abandon()
            os.unlink(os.path.join(self.path, self._parts.pop().name))
            if isinstance(error, BagFileGoneError):
                raise
            raise OSError(error.errno, 'cannot split bag %r: closing part %s failed (%s); '
                          'it stays open with every message' % (self.path, old_path, error)
                          ) from error
        self._part = new
        try:
            self._write_metadata_yaml()
        except OSError as error:
            raise OSError(error.errno, 'bag %r went on in part %s, but its metadata.yaml '
                          'could not be replaced (%s); it is tried again at each flush and '
                          'at close' % (self.path, self.part_path, error)) from error

    def write(self, topic_or_channel, data, log_time_ns, publish_time_ns=None):
        """
        Write one serialized message (see ``BagWriter.write``), in a new part if due.

        :raises BagFileGoneError: if the open part left its path (found by the split or
            by a commit); :meth:`relocate`, and the next write splits.
        :raises OSError: if the split or the commit this write triggered failed; the
            message is kept either way, in the part that stayed open.
        """
        self._check_open()
        channel = topic_or_channel
        if channel not in self._channel_topics:
            channel = self._topic_channels[topic_or_channel]
        split_error = None
        if self._split_due(log_time_ns):
            part = self._part
            try:
                self._split()
            except OSError as error:
                split_error = error
            if self._part is part and not isinstance(split_error, BagFileGoneError):
                self._split_retry_ns = log_time_ns + SPLIT_RETRY_NS
            else:
                self._split_retry_ns = None
        committed = self._part.committed_size
        try:
            self._part.write(channel, data, log_time_ns, publish_time_ns)
        except OSError:
            self._count(channel, log_time_ns, len(data))  # kept: the next commit writes it
            raise
        self._count(channel, log_time_ns, len(data))
        if self._part.committed_size != committed:
            self._check_closed_parts()
        if split_error is not None:
            raise split_error

    def _count(self, channel, log_time_ns, size):
        self._parts[-1].add(log_time_ns, size)
        self._bag_topics[self._channel_topics[channel]].message_count += 1

    def _check_closed_parts(self):
        """Note every closed part no longer in the directory (at a commit)."""
        for part in self._parts[:-1]:
            if part.name not in self.lost_parts and not os.path.isfile(
                    os.path.join(self.path, part.name)):
                self.lost_parts.append(part.name)

    def add_metadata(self, name, data):
        """Write a metadata record in the open part and every later one."""
        self._check_open()
        if name == _RESERVED_METADATA:
            raise ValueError('the metadata name %r is reserved' % _RESERVED_METADATA)
        self._metadata[name] = dict(data)
        self._part.add_metadata(name, data)

    def flush(self):
        """Commit the open part's open chunk (see ``BagWriter.flush``).

        Also replaces ``metadata.yaml`` if that failed at the last split.
        """
        if not self._closed and not self._suspended:
            self._part.flush()
            self._check_closed_parts()
            if self._yaml_stale:
                self._write_metadata_yaml()

    def close(self):
        """
        Close the open part and write the final ``metadata.yaml``.

        :raises BagFileGoneError: the open part left its path (see :meth:`relocate`).
        :raises OSError: if the part's last commit failed (the bag stays open) or
            ``metadata.yaml`` could not be replaced (the bag is closed, every part
            complete; ``metadata.yaml`` lists the last part without its counts).
        """
        if self._closed:
            return
        if not self._suspended:
            self._part.close()
        self._closed = True
        self._write_metadata_yaml()

    def abandon(self) -> None:
        """Close the open part as it is, writing nothing more (after a failed close)."""
        if not self._closed:
            self._closed = True
            if not self._suspended:
                self._part.abandon()

    def suspend(self) -> int:
        """
        Give the open part up as its last commit left it, after a write failed.

        Returns the messages it held and had not committed: they are lost (the bag's
        counts say so). The part
        is repaired with ``finish_truncated_bag`` if the failed commit tore it (now, or
        at :meth:`resume` if that fails too). The bag then has no open part until
        :meth:`resume`; :meth:`close` closes it as it is.
        """
        if self._closed or self._suspended:
            return 0
        part, information = self._part, self._parts[-1]
        lost = part.uncommitted_counts()
        for channel, count in lost.items():
            self._bag_topics[self._channel_topics[channel]].message_count -= count
            information.count -= count
        part.abandon()
        self._suspended = True
        self._unrepaired = self.part_path
        self._repair()
        return sum(lost.values())

    def _repair(self):
        if self._unrepaired is not None:
            finish_truncated_bag(self._unrepaired)
            self._unrepaired = None

    def resume(self, metadata=None) -> str:
        """
        Open the next part after :meth:`suspend`, adding the metadata records ``metadata``.

        ``metadata`` (``{name: record}``) is written in the new part and every later one.
        Returns the new part's file.

        :raises OSError: if the given-up part cannot be repaired or the new part cannot
            be made (still a full disk): the bag stays suspended.
        """
        if self._closed:
            raise ValueError('the bag directory %r is closed' % self.path)
        if not self._suspended:
            raise ValueError('the bag directory %r is not suspended' % self.path)
        os.makedirs(self.path, exist_ok=True)
        self._repair()
        previous = dict(self._metadata)
        self._metadata.update(metadata or {})
        try:
            self._part = self._open_part()
        except OSError:
            self._metadata = previous
            raise
        self._suspended = False
        with contextlib.suppress(OSError):  # stale: replaced at the next flush
            self._write_metadata_yaml()
        return self.part_path

    def file_gone(self) -> Optional[str]:
        """Return what happened to the open part if it left its path, else None."""
        return self._part.file_gone()

    def relocate(self) -> str:
        """
        Copy the open part, which left its path, to a new part; return the new file.

        The copy (the last commit's complete file, see ``BagWriter.relocate``) takes the
        next part number in the directory, which is made again if it was removed;
        ``metadata.yaml`` then lists the parts still present, the copy in place of the
        part it replaces.

        :raises BagOpenError: if the new part cannot be made (the bag goes on as it was).
        """
        self._check_open()
        try:
            os.makedirs(self.path, exist_ok=True)
        except OSError as error:
            raise BagOpenError(error.errno, 'cannot make bag directory %r again: %s'
                               % (self.path, error.strerror), self.path) from error
        name = self._next_part_name()
        self._part.relocate(os.path.join(self.path, name))
        self._parts[-1].name = name
        self._parts[:-1] = [part for part in self._parts[:-1]
                            if os.path.isfile(os.path.join(self.path, part.name))]
        self._write_metadata_yaml()
        return self.part_path


# libyaml's safe loader where PyYAML has it (its wheels do): a bag of hours lists its
# parts and topics in a document that PyYAML's Python loader takes 0.1-0.2 s to read.
_SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def _read_metadata_yaml(path):
    """Return (relative paths, per-file message counts) that ``metadata.yaml`` lists."""
    where = os.path.join(path, METADATA_FILE)
    try:
        with open(where, encoding='utf-8') as stream:
            document = yaml.load(stream, Loader=_SAFE_LOADER)
        information = document[ROOT_KEY]
        paths = [str(name) for name in information['relative_file_paths']]
        counts = {str(entry['path']): int(entry['message_count'])
                  for entry in information.get('files') or ()}
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as error:
        raise BagDirectoryError('%s is not rosbag2 bag information: %s: %s'
                                % (where, type(error).__name__, error)) from None
    return paths, counts


def _has_header(path):
    """Whether the file holds the MCAP magic and a whole header record."""
    with open(path, 'rb') as stream:
        start = stream.read(_HEADER_PREFIX_SIZE)
        if len(start) < _HEADER_PREFIX_SIZE or not start.startswith(MCAP_MAGIC):
            return False
        length = int.from_bytes(start[len(MCAP_MAGIC) + 1:], 'little')
        return os.fstat(stream.fileno()).st_size >= _HEADER_PREFIX_SIZE + length


def bag_parts(path) -> List[str]:
    """
    Return the files of the bag at ``path``, in order.

    - A file (a legacy single-file run, or one part of a bag directory): ``[path]``.
    - A directory with ``metadata.yaml``: its ``relative_file_paths`` (joined to the
      directory), and after them the part numbered next after the last one listed if it
      is present and not listed (a writer killed during a split, after it made that part
      and before ``metadata.yaml`` named it). The last listed part and that one are the
      parts that may have been open when the writer stopped; they may hold more messages
      than ``metadata.yaml`` gives them, and may be cut short (a kill during a commit, a
      full disk, an interrupted copy): they are returned, to be read as a single file
      cut short is read, by scanning to its last whole record, or repaired in place with
      ``mcap_reader.finish_truncated_bag`` (which keeps every whole chunk); one without
      even a whole MCAP header (killed while it was being created) holds no message
      and is left out. Every other
      part must be complete (footer and summary intact) and hold exactly the messages
      ``metadata.yaml`` gives it; every listed part must exist and every other ``.mcap``
      file in the directory is refused. Each breach is a :class:`BagDirectoryError`
      naming the part.
    - A directory without ``metadata.yaml`` (rosbag2 can reindex such a bag): its
      ``.mcap`` files, ``<name>_<N>.mcap`` in the order of N, then the others by name;
      every one but the last must be complete.

    Only footers and summaries are read, not messages.

    :raises FileNotFoundError: if nothing is at ``path``.
    :raises BagDirectoryError: for a directory that is not a bag (neither
        ``metadata.yaml`` nor ``.mcap`` files) or whose parts do not match, as above.
    """
    path = os.fspath(path)
    if not os.path.isdir(path):
        if not os.path.exists(path):
            raise FileNotFoundError(errno.ENOENT, 'no bag at %r' % path, path)
        return [path]
    bag_name = os.path.basename(os.path.normpath(path))
    present = sorted(entry for entry in os.listdir(path) if entry.endswith('.mcap'))
    listed_counts = {}
    if os.path.isfile(os.path.join(path, METADATA_FILE)):
        names, listed_counts = _read_metadata_yaml(path)
        if not names:
            raise BagDirectoryError('%s: metadata.yaml lists no parts' % path)
        missing = [name for name in names if not os.path.isfile(os.path.join(path, name))]
        if missing:
            raise BagDirectoryError('%s: metadata.yaml lists parts that are missing: %s'
                                    % (path, ', '.join(missing)))
        unlisted = sorted(set(present) - set(names))
        last_number = _part_number(names[-1], bag_name)
        if last_number is not None and '%s_%d.mcap' % (bag_name, last_number + 1) in unlisted:
            names.append('%s_%d.mcap' % (bag_name, last_number + 1))
            unlisted.remove(names[-1])
            open_parts = 2
        else:
            open_parts = 1
        if unlisted:
            raise BagDirectoryError('%s: parts not listed in metadata.yaml: %s'
                                    % (path, ', '.join(unlisted)))
    elif present:
        names = sorted(present, key=lambda name: (
            _part_number(name, bag_name) is None, _part_number(name, bag_name) or 0, name))
        open_parts = 1
    else:
        raise BagDirectoryError('%s is not a bag: it holds neither %s nor .mcap files'
                                % (path, METADATA_FILE))
    kept = []
    for index, name in enumerate(names):
        was_open = index >= len(names) - open_parts
        count = complete_message_count(os.path.join(path, name))
        if count is None:
            if was_open:
                if _has_header(os.path.join(path, name)):
                    kept.append(name)
                continue
            raise BagDirectoryError(
                '%s: part %s is cut short (no intact footer and summary) but is not the '
                'last part; finish_truncated_bag() repairs it, keeping its whole chunks'
                % (path, name))
        listed = listed_counts.get(name)
        if listed is not None and (count < listed or (count != listed and not was_open)):
            raise BagDirectoryError('%s: part %s holds %d messages, metadata.yaml says %d'
                                    % (path, name, count, listed))
        kept.append(name)
    if not kept:
        raise BagDirectoryError('%s: no part holds a whole MCAP header (the writer stopped '
                                'while creating the first one)' % path)
    return [os.path.join(path, name) for name in kept]
