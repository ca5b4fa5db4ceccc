"""Read an MCAP file with three independent readers, for tests of recorded bags.

Each ``read_with_*`` function returns the same shape::

    {'reader': str, 'complete': bool, 'profile': str, 'library': str,
     'topics': {topic: {'count': int, 'schema': str, 'metadata': {str: str},
                        'first': dict, 'first_log_time': int, 'last_log_time': int}},
     'errors': [str]}

where ``first`` is the first message decoded on that topic, as plain dicts, lists,
numbers and strings (byte and uint8 values as ints), so the readers can be compared
with each other and with what was written. ``complete`` is False when the file had no
valid footer and was read by scanning (a writer killed mid-run).

- :func:`read_with_mcap`: the ``mcap`` package, ``make_reader`` with
  ``mcap_ros2.decoder.DecoderFactory``, messages in file order; ``NonSeekingReader``
  (which stops with ``EndOfFile`` after the last whole record) when there is no footer
  or ``linear=True``.
- :func:`read_with_rosbags`: ``rosbags.highlevel.AnyReader`` on the bare file, types
  from the schemas in the file, strict CDR size checks; it needs a footer.
- :func:`read_with_foxglove`: ``test/js/read_mcap.mjs`` under Node (``@mcap/core``
  indexed reader, or ``McapStreamReader`` without a footer or with ``stream=True``, and
  ``@foxglove/rosmsg2-serialization``); a file with a footer that the indexed reader
  refuses is an error (e.g. chunk indexes without message indexes). One Node process
  per test process reads every file (``read_mcap.mjs --serve``). Needs
  ``npm ci --prefix test/js``.
"""

import array
import atexit
import dataclasses
import json
import os
from pathlib import Path
import select
import shutil
import subprocess
import tempfile
import threading
import time

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader, NonSeekingReader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import rosbag2_rules
from rosbags.highlevel import AnyReader
from rosbags.serde import SerdeError

__all__ = [
    'JS_DIR',
    'plain',
    'read_with_all_readers',
    'read_with_foxglove',
    'read_with_mcap',
    'read_with_rosbags',
]

JS_DIR = Path(__file__).resolve().parent / 'js'
_JS_READER = JS_DIR / 'read_mcap.mjs'


def plain(value):
    """Turn a decoded message (any of the readers' classes) into dicts, lists and scalars."""
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, (bytes, bytearray)):
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple, array.array)):
        return [plain(item) for item in value]
    if dataclasses.is_dataclass(value):
        # rosbags' message classes: ROS 2 field names are lower case, constants upper case.
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name.islower() and not f.name.startswith('__')}
    slots = getattr(type(value), '__slots__', None)
    if slots is not None:
        return {name: plain(getattr(value, name)) for name in slots}
    raise TypeError('cannot convert %r' % (value,))


def _topic_entry(schema, metadata):
    return {'count': 0, 'schema': schema, 'metadata': dict(metadata), 'first': None,
            'first_log_time': None, 'last_log_time': None}


def _count(entry, log_time, decoded):
    entry['count'] += 1
    if entry['first'] is None:
        entry['first'] = plain(decoded)
        entry['first_log_time'] = log_time
    entry['last_log_time'] = log_time


def read_with_mcap(path, linear=False):
    """
    Read every message with the ``mcap`` + ``mcap-ros2-support`` Python packages.

    :param linear: read with ``NonSeekingReader`` (the data section in file order, then
        the summary and the footer) instead of ``make_reader``'s choice.
    """
    result = {'reader': 'seeking', 'complete': True, 'topics': {}, 'errors': []}
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        result.update(profile=header.profile, library=header.library)
        try:
            reader.get_summary()
        except (McapError, ValueError) as error:
            result.update(reader='non_seeking', complete=False, summary_error=str(error))
        if linear or not result['complete']:
            result['reader'] = 'non_seeking'
            stream.seek(0)
            reader = NonSeekingReader(stream, decoder_factories=[DecoderFactory()])
        try:
            # File order: sorting by log time would read to the end before yielding, and a
            # file without footer ends in EndOfFile.
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                entry = result['topics'].get(channel.topic)
                if entry is None:
                    entry = result['topics'][channel.topic] = _topic_entry(
                        schema.name, channel.metadata)
                _count(entry, message.log_time, decoded)
        except EndOfFile:
            if result['complete']:
                raise
    return result


def read_with_rosbags(path):
    """Read every message with ``rosbags`` (strict CDR); the file needs a footer."""
    result = {'reader': 'rosbags', 'complete': True, 'topics': {}, 'errors': []}
    with AnyReader([Path(path)]) as reader:
        for connection in reader.connections:
            result['topics'][connection.topic] = _topic_entry(connection.msgtype, {})
            result['topics'][connection.topic]['qos'] = [
                str(qos) for qos in connection.ext.offered_qos_profiles]
        for connection, log_time, raw in reader.messages():
            try:
                decoded = reader.deserialize(raw, connection.msgtype)
            except SerdeError as error:
                result['errors'].append('%s: %s' % (connection.topic, error))
                continue
            _count(result['topics'][connection.topic], log_time, decoded)
    return result


def _exact_bigint(obj):
    # read_mcap.mjs prints 64-bit integers beyond 2**53 as {"bigint": "digits"}.
    if len(obj) == 1 and isinstance(obj.get('bigint'), str):
        return int(obj['bigint'])
    return obj


class _FoxgloveServer:
    """One ``node read_mcap.mjs --serve`` process: a request line in, an answer line out.

    Node's start-up and the readers' imports cost more than reading a test's file, so the
    process is started at the first read and kept until this process exits (or until a
    read fails, when the next read starts a new one). Reads from several threads take
    turns.
    """

    TIMEOUT_S = 120.0

    def __init__(self):
        """Start nothing yet."""
        self._lock = threading.Lock()
        self._process = None
        self._stderr = None
        atexit.register(self.close)

    def read(self, path, stream):
        """Return the reader's answer for ``path`` as parsed JSON."""
        with self._lock:
            if self._process is None or self._process.poll() is not None:
                self._start()
            request = json.dumps({'path': os.fspath(path), 'stream': stream}) + '\n'
            try:
                self._process.stdin.write(request.encode())
                self._process.stdin.flush()
                line = self._answer()
            except (OSError, RuntimeError) as error:
                message = '%s: %s; stderr: %s' % (_JS_READER.name, error, self._errors())
                self.close()
                raise RuntimeError(message) from error
        output = json.loads(line, object_hook=_exact_bigint)
        if 'fatal' in output:
            raise RuntimeError('%s failed: %s' % (_JS_READER.name, output['fatal']))
        return output

    def close(self):
        """End the process: end of input, then a kill if it does not exit."""
        process, self._process = self._process, None
        if process is not None:
            try:
                process.stdin.close()
                process.wait(5.0)
            except (OSError, subprocess.TimeoutExpired):
                process.kill()
                process.wait()
            process.stdout.close()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def _start(self):
        self.close()
        node = shutil.which('node')
        if node is None:
            raise RuntimeError('node (Node.js 20) is not on PATH; the Foxglove reader needs it')
        self._stderr = tempfile.TemporaryFile()
        self._process = subprocess.Popen([node, str(_JS_READER), '--serve'],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=self._stderr)

    def _answer(self):
        """Return one line of the process's output, waiting at most TIMEOUT_S for it."""
        fd = self._process.stdout.fileno()
        line = bytearray()
        deadline = time.monotonic() + self.TIMEOUT_S
        while not line.endswith(b'\n'):
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
                raise RuntimeError('no answer within %g s' % self.TIMEOUT_S)
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                raise RuntimeError('exited (%s)' % self._process.wait())
            line += chunk
        return line.decode()

    def _errors(self):
        self._stderr.seek(0)
        return self._stderr.read().decode(errors='replace').strip()


_FOXGLOVE = _FoxgloveServer()


def read_with_foxglove(path, stream=False):
    """
    Read every message with Foxglove's TypeScript readers under Node.

    :param stream: read with ``McapStreamReader`` (the whole file in order) even if the
        file has a valid footer, instead of ``McapIndexedReader``.
    """
    if not (JS_DIR / 'node_modules' / '@mcap' / 'core').is_dir():
        raise RuntimeError(
            'the Node MCAP readers are not installed in %s: run `npm ci --prefix test/js` '
            '(the Makefile test target does)' % JS_DIR)
    output = _FOXGLOVE.read(path, stream)
    if not stream and output.get('indexedError') and output.get('complete'):
        # The file has a footer, so the indexed reader had to read it: falling back to
        # the stream reader would hide a file Foxglove's app cannot seek in.
        output['errors'].append('indexed reader: ' + output['indexedError'])
    result = {
        'reader': 'foxglove_' + output.get('reader', 'none'),
        'complete': output.get('complete', False),
        'profile': output.get('profile'),
        'library': output.get('library'),
        'topics': {},
        'errors': output['errors'],
    }
    for topic, info in output['topics'].items():
        result['topics'][topic] = {
            'count': info['count'], 'schema': info['schema'], 'metadata': info['metadata'],
            'first': info['first'], 'first_log_time': info['firstLogTime'],
            'last_log_time': info['lastLogTime']}
    return result


def read_with_all_readers(path):
    """Return ``{'mcap': ..., 'rosbags': ..., 'foxglove': ...}`` for one file.

    A file with a summary must also pass rosbag2's reader rules (``rosbag2_rules``), the
    strictest reader of all, which cannot run here: a breach raises ``Rosbag2RuleError``.
    """
    results = {
        'mcap': read_with_mcap(path),
        'rosbags': read_with_rosbags(path),
        'foxglove': read_with_foxglove(path),
    }
    if results['mcap']['complete']:
        rosbag2_rules.check_file(path)
    return results
