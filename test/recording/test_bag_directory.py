"""eha_ros.recording.bag_directory: split bags as ``ros2 bag record`` writes them."""

import errno
import os
import random
import shutil

from eha_ros.recording import bag_directory, cdr, mcap_reader
from eha_ros.recording.bag_directory import (
    bag_parts, BagDirectoryError, BagDirectoryWriter, METADATA_FILE)
from eha_ros.recording.mcap_writer import BagFileGoneError, BagOpenError, BagWriter
from killed_writer import run_and_kill
from mcap.reader import make_reader
from mcap_readers import read_with_all_readers, read_with_foxglove, read_with_mcap
import pytest
import rosbag2_rules

T0_NS = 1_700_000_000_000_000_000
TICK_NS = 1_000_000
IDENTITY = {'eha_ros': {'format': '3', 'run': '{"node": "/eha"}'}}


def write_ticks(bag, channels, first, last):
    """Write ticks first..last-1: /x every tick (value = tick), /slow every 7th."""
    for tick in range(first, last):
        time_ns = T0_NS + tick * TICK_NS
        bag.write(channels['/x'], cdr.encode_float64(float(tick)), time_ns)
        if tick % 7 == 0:
            bag.write(channels['/slow'], cdr.encode_bool(tick % 2 == 0), time_ns)


def add_topics(bag):
    return {'/x': bag.add_topic('/x', 'std_msgs/msg/Float64'),
            '/slow': bag.add_topic('/slow', 'std_msgs/msg/Bool', 'transient_local')}


def x_values(path):
    """Return the /x values of one file in file order, read through its index."""
    with open(path, 'rb') as stream:
        return [cdr.decode_float64(message.data) for _, channel, message
                in make_reader(stream).iter_messages(log_time_order=False)
                if channel.topic == '/x']


def metadata_yaml(directory):
    """Decode ``metadata.yaml`` with rosbag2's reader rules (yaml.hpp, MetadataIo)."""
    text = (directory / METADATA_FILE).read_text()
    return rosbag2_rules.decode_bag_metadata(text, root_key='rosbag2_bagfile_information')


def assert_metadata_yaml_matches(directory, closed):
    """``metadata.yaml`` lists exactly the parts present, closed ones with their counts."""
    information = metadata_yaml(directory)
    present = sorted(p.name for p in directory.iterdir() if p.suffix == '.mcap')
    assert sorted(information['relative_file_paths']) == present
    assert [f['path'] for f in information['files']] == information['relative_file_paths']
    for entry in information['files'][:-1] if not closed else information['files']:
        statistics = rosbag2_rules.check_file(directory / entry['path'])['statistics']
        assert entry['message_count'] == statistics.message_count, entry['path']
        if statistics.message_count:
            assert entry['starting_time'] == statistics.message_start_time
            assert entry['duration'] == (statistics.message_end_time
                                         - statistics.message_start_time)
    assert information['message_count'] == sum(f['message_count'] for f in information['files'])
    return information


@pytest.fixture(scope='module')
def split_bag(tmp_path_factory):
    """Write 9000 ticks split at 1 s or 16 kB (the size comes first: 18 parts)."""
    directory = tmp_path_factory.mktemp('split') / 'run'
    yaml_after_split = []
    with BagDirectoryWriter(directory, max_duration_ns=10**9, max_size_bytes=16_000,
                            chunk_seconds=0.25, metadata=IDENTITY,
                            rosbag2_custom_data={'node': '/eha'}) as bag:
        channels = add_topics(bag)
        parts = 1
        for tick in range(9000):
            write_ticks(bag, channels, tick, tick + 1)
            if bag.part_path != str(directory / ('run_%d.mcap' % (parts - 1))):
                parts += 1
                yaml_after_split.append(assert_metadata_yaml_matches(directory, closed=False))
        bag.add_metadata('eha_ros_note', {'at': 'the end'})
    return directory, yaml_after_split


def test_the_parts_hold_every_message_once_in_order(split_bag):
    directory, yaml_after_split = split_bag
    parts = bag_parts(directory)
    assert len(parts) >= 8 and len(yaml_after_split) == len(parts) - 1
    # The open part, empty when metadata.yaml is written at the split, has no times.
    assert {information['starting_time'] for information in yaml_after_split} == {T0_NS}
    assert [os.path.basename(p) for p in parts] == ['run_%d.mcap' % i for i in range(len(parts))]
    values = [value for part in parts for value in x_values(part)]
    assert values == [float(tick) for tick in range(9000)]
    # Each independent reader reads each part on its own; together they hold every
    # message once: each part's /x starts one tick after the previous part's ends.
    next_tick = 0
    slow_total = 0
    for part in parts:
        results = read_with_all_readers(part)  # also runs rosbag2_rules.check_file
        results['mcap_linear'] = read_with_mcap(part, linear=True)
        results['foxglove_stream'] = read_with_foxglove(part, stream=True)
        counts = set()
        for name, result in results.items():
            assert result['errors'] == [], (part, name)
            assert result['complete'] is True, (part, name)
            x = result['topics']['/x']
            assert x['first_log_time'] == T0_NS + next_tick * TICK_NS, (part, name)
            assert x['last_log_time'] == T0_NS + (next_tick + x['count'] - 1) * TICK_NS
            counts.add((x['count'], result['topics'].get('/slow', {'count': 0})['count']))
        assert len(counts) == 1, (part, counts)
        (count, slow), = counts
        next_tick += count
        slow_total += slow
    assert next_tick == 9000
    assert slow_total == len(range(0, 9000, 7))


def test_each_part_is_a_whole_rosbag2_file(split_bag):
    directory, _ = split_bag
    parts = bag_parts(directory)
    for index, part in enumerate(parts):
        checked = rosbag2_rules.check_file(part)
        assert set(checked['qos']) == {'/x', '/slow'}
        assert checked['qos']['/slow'][0]['durability'] == 'transient_local'
        own = checked['metadata'][-1]  # the last rosbag2 record: written at the part's close
        assert own['relative_file_paths'] == [os.path.basename(part)]
        assert own['message_count'] == checked['statistics'].message_count
        assert own['custom_data'] == {'node': '/eha'}
        with open(part, 'rb') as stream:
            reader = make_reader(stream)
            metadata = {record.name: record.metadata for record in reader.iter_metadata()}
            channels = sorted((c.id, c.topic) for c in reader.get_summary().channels.values())
        assert channels == [(1, '/x'), (2, '/slow')]
        # The identity is in every part; a record added later in the parts from then on.
        assert metadata['eha_ros'] == IDENTITY['eha_ros']
        assert ('eha_ros_note' in metadata) == (index == len(parts) - 1)


def test_ros2_bag_opens_the_directory(split_bag, tmp_path):
    directory, _ = split_bag
    opened = rosbag2_rules.check_bag_directory(directory)
    assert list(opened['files']) == bag_parts(directory)
    copy = tmp_path / 'empty'
    with BagDirectoryWriter(copy):
        pass
    with pytest.raises(rosbag2_rules.Rosbag2RuleError, match='no topics_with_message_count'):
        rosbag2_rules.check_bag_directory(copy)


def test_splits_follow_rosbag2s_limits(split_bag):
    directory, _ = split_bag
    information = assert_metadata_yaml_matches(directory, closed=True)
    files = information['files']
    assert information['message_count'] == 9000 + len(range(0, 9000, 7))
    assert information['starting_time'] == T0_NS
    assert information['duration'] == 8999 * TICK_NS
    assert {t['topic_metadata']['name']: t['message_count']
            for t in information['topics_with_message_count']} == {
                '/x': 9000, '/slow': len(range(0, 9000, 7))}
    for closed, following in zip(files, files[1:]):
        size = os.path.getsize(directory / closed['path'])
        # A part ends when its file reached the size limit (at its last commit), or
        # before the first message more than max_duration after its first one.
        by_size = size >= 16_000
        by_duration = following['starting_time'] - closed['starting_time'] > 10**9
        assert by_size or by_duration, closed
        assert closed['duration'] <= 10**9
    assert any(os.path.getsize(directory / f['path']) >= 16_000 for f in files[:-1])


def test_a_split_by_duration_is_rosbag2s(tmp_path):
    # rosbag2 splits before a message more than max_bagfile_duration after the part's
    # first message: parts of 100 ms at 1 kHz hold 101 ticks, the next starts after.
    directory = tmp_path / 'run'
    with BagDirectoryWriter(directory, max_duration_ns=10**8) as bag:
        write_ticks(bag, add_topics(bag), 0, 1010)
    files = assert_metadata_yaml_matches(directory, closed=True)['files']
    assert files[0]['message_count'] == 101 + len(range(0, 101, 7))
    assert [f['duration'] for f in files] == [10**8] * 10
    assert [(f['starting_time'] - T0_NS) // TICK_NS for f in files] == list(range(0, 1010, 101))


def test_bag_parts_of_a_file_is_the_file(split_bag, tmp_path):
    directory, _ = split_bag
    part = str(directory / 'run_1.mcap')
    assert bag_parts(part) == [part]
    legacy = tmp_path / 'legacy.mcap'
    with BagWriter(legacy) as bag:
        bag.write(bag.add_topic('/x', 'std_msgs/msg/Float64'), cdr.encode_float64(1.0), 1)
    assert bag_parts(legacy) == [str(legacy)]
    with pytest.raises(FileNotFoundError):
        bag_parts(tmp_path / 'nothing')


def copy_of(directory, tmp_path):
    copy = tmp_path / 'run'
    shutil.copytree(directory, copy)
    return copy


def test_a_directory_that_is_not_a_bag(tmp_path):
    (tmp_path / 'notes.txt').write_text('not a bag')
    with pytest.raises(BagDirectoryError, match='is not a bag: it holds neither metadata.yaml'):
        bag_parts(tmp_path)
    (tmp_path / METADATA_FILE).write_text('just: text\n')
    with pytest.raises(BagDirectoryError, match='is not rosbag2 bag information'):
        bag_parts(tmp_path)


def test_a_missing_or_unlisted_part_is_named(split_bag, tmp_path):
    copy = copy_of(split_bag[0], tmp_path)
    os.unlink(copy / 'run_2.mcap')
    with pytest.raises(BagDirectoryError, match='lists parts that are missing: run_2.mcap'):
        bag_parts(copy)
    shutil.copyfile(copy / 'run_1.mcap', copy / 'run_2.mcap')
    shutil.copyfile(copy / 'run_1.mcap', copy / 'extra.mcap')
    with pytest.raises(BagDirectoryError, match='not listed in metadata.yaml: extra.mcap'):
        bag_parts(copy)
    os.unlink(copy / 'extra.mcap')
    # run_2 is now a copy of run_1: its count is not the one metadata.yaml gives.
    counts = {f['path']: f['message_count'] for f in metadata_yaml(copy)['files']}
    if counts['run_1.mcap'] != counts['run_2.mcap']:
        with pytest.raises(BagDirectoryError, match='part run_2.mcap holds %d messages, '
                           'metadata.yaml says %d' % (counts['run_1.mcap'], counts['run_2.mcap'])):
            bag_parts(copy)


def test_a_count_mismatch_is_named(split_bag, tmp_path):
    copy = copy_of(split_bag[0], tmp_path)
    text = (copy / METADATA_FILE).read_text()
    count = metadata_yaml(copy)['files'][0]['message_count']
    marker = '- path: run_0.mcap\n'
    head, tail = text.split(marker)
    tail = tail.replace('message_count: %d\n' % count, 'message_count: %d\n' % (count + 1), 1)
    (copy / METADATA_FILE).write_text(head + marker + tail)
    with pytest.raises(BagDirectoryError, match='part run_0.mcap holds %d messages, '
                       'metadata.yaml says %d' % (count, count + 1)):
        bag_parts(copy)


def test_a_part_cut_short(split_bag, tmp_path):
    copy = copy_of(split_bag[0], tmp_path)
    parts = bag_parts(copy)
    last, middle = parts[-1], parts[1]
    whole = x_values(last)
    os.truncate(last, os.path.getsize(last) - 100)  # into its summary
    # The last part cut short is returned, to be read by scanning or repaired first.
    assert bag_parts(copy) == parts
    assert mcap_reader.finish_truncated_bag(last) > 0
    assert x_values(last) == whole
    os.truncate(middle, os.path.getsize(middle) // 2)  # into its chunks
    with pytest.raises(BagDirectoryError, match='part run_1.mcap is cut short .* not the last'):
        bag_parts(copy)
    mcap_reader.finish_truncated_bag(middle)
    # Repaired, it holds its whole chunks only: fewer messages than metadata.yaml says.
    with pytest.raises(BagDirectoryError, match='part run_1.mcap holds'):
        bag_parts(copy)


def test_a_part_killed_while_being_created_is_left_out(split_bag, tmp_path):
    copy = copy_of(split_bag[0], tmp_path)
    parts = bag_parts(copy)
    (copy / ('run_%d.mcap' % len(parts))).write_bytes(b'\x89MCAP0\r\n\x01')  # no whole header
    assert bag_parts(copy) == parts
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'empty_0.mcap').write_bytes(b'')
    with pytest.raises(BagDirectoryError, match='no part holds a whole MCAP header'):
        bag_parts(empty)


def test_parts_without_metadata_yaml_are_ordered_by_number(tmp_path):
    directory = tmp_path / 'run'
    with BagDirectoryWriter(directory, max_duration_ns=10**8) as bag:
        write_ticks(bag, add_topics(bag), 0, 1200)
    os.unlink(directory / METADATA_FILE)
    parts = bag_parts(directory)
    assert [os.path.basename(p) for p in parts] == ['run_%d.mcap' % i for i in range(12)]
    assert [v for p in parts for v in x_values(p)] == [float(t) for t in range(1200)]


def test_a_killed_writer_leaves_a_bag_that_reads(tmp_path):
    directory = tmp_path / 'run'
    bag = BagDirectoryWriter(directory, max_duration_ns=10**9)
    write_ticks(bag, add_topics(bag), 0, 2500)
    bag.flush()
    bag.abandon()  # as a SIGKILL after the last commit: no final metadata.yaml
    information = assert_metadata_yaml_matches(directory, closed=False)
    assert information['files'][-1]['message_count'] == 0
    parts = bag_parts(directory)
    assert [v for p in parts for v in x_values(p)] == [float(t) for t in range(2500)]


def test_name_clashes_never_overwrite(tmp_path):
    directory = tmp_path / 'run'
    directory.mkdir()
    with pytest.raises(BagOpenError) as raised:
        BagDirectoryWriter(directory)
    assert raised.value.errno == errno.EEXIST
    directory.rmdir()
    with BagDirectoryWriter(directory, max_duration_ns=10**9) as bag:
        channels = add_topics(bag)
        write_ticks(bag, channels, 0, 100)
        (directory / 'run_1.mcap').write_bytes(b'a file of someone else')
        write_ticks(bag, channels, 100, 1500)
    assert (directory / 'run_1.mcap').read_bytes() == b'a file of someone else'
    assert metadata_yaml(directory)['relative_file_paths'] == ['run_0.mcap', 'run_2.mcap']
    with pytest.raises(BagDirectoryError, match='not listed in metadata.yaml: run_1.mcap'):
        bag_parts(directory)


def test_an_unwritable_place_is_named(tmp_path):
    (tmp_path / 'file').write_text('')
    with pytest.raises(BagOpenError, match='cannot create bag directory .*file/run'):
        BagDirectoryWriter(tmp_path / 'file' / 'run')
    with pytest.raises(ValueError, match='reserved'):
        BagDirectoryWriter(tmp_path / 'run', metadata={'rosbag2': {}})
    assert not (tmp_path / 'run').exists()


def write_until_gone(bag, channels, first):
    """Write ticks from ``first`` until a commit finds the part gone; return the next tick."""
    for tick in range(first, first + 10_000):
        try:
            write_ticks(bag, channels, tick, tick + 1)
        except BagFileGoneError:
            return tick + 1  # that tick was kept
    raise AssertionError('no commit noticed that the part had gone')


def test_a_part_that_leaves_its_path_is_copied_to_the_next_part(tmp_path):
    directory = tmp_path / 'run'
    with BagDirectoryWriter(directory, max_duration_ns=10**9, metadata=IDENTITY) as bag:
        channels = add_topics(bag)
        write_ticks(bag, channels, 0, 1500)
        os.unlink(bag.part_path)  # run_1.mcap, the open part
        assert bag.file_gone() == 'was deleted'
        tick = write_until_gone(bag, channels, 1500)
        assert bag.relocate() == str(directory / 'run_2.mcap')
        write_ticks(bag, channels, tick, 2600)  # and a split, to run_3
        shutil.rmtree(directory)  # the whole bag: the closed parts are lost
        tick = write_until_gone(bag, channels, 2600)
        assert bag.relocate() == str(directory / 'run_4.mcap')  # numbers are not reused
        write_ticks(bag, channels, tick, 4500)
    parts = bag_parts(directory)
    assert [os.path.basename(p) for p in parts] == ['run_4.mcap', 'run_5.mcap', 'run_6.mcap']
    # The copy of the open part holds it whole, from its first message (tick 2002).
    values = [v for p in parts for v in x_values(p)]
    assert values == [float(t) for t in range(2002, 4500)]
    assert_metadata_yaml_matches(directory, closed=True)
    with open(parts[0], 'rb') as stream:
        names = {record.name for record in make_reader(stream).iter_metadata()}
    assert 'eha_ros' in names


def test_a_full_disk_at_a_split_loses_nothing_and_the_bag_goes_on(small_filesystem):
    mount = small_filesystem('256k')
    ballast = mount / 'ballast'
    ballast.write_bytes(bytes(160 * 1024))
    directory = mount / 'run'
    # Chunks commit only at splits (chunk_seconds is long): the failures are the splits'.
    bag = BagDirectoryWriter(directory, max_duration_ns=10**9, chunk_seconds=3600)
    try:
        channels = add_topics(bag)
        tick, errors = 0, []
        while not errors:
            try:
                write_ticks(bag, channels, tick, tick + 1)
            except OSError as error:
                errors.append(error)
            tick += 1
            assert tick < 10**6, 'the filesystem never filled'
        assert errors[0].errno == errno.ENOSPC
        assert 'cannot split bag' in str(errors[0]) and 'every message' in str(errors[0])
        # Every part closed so far is complete and listed; the open one is readable.
        assert_metadata_yaml_matches(directory, closed=False)
        for part in bag_parts(directory):
            assert read_with_mcap(part)['complete'] is True
        # Still full: writing goes on in the open part; the split is retried and fails.
        with pytest.raises(OSError):
            for _ in range(3000):
                write_ticks(bag, channels, tick, tick + 1)
                tick += 1
        tick += 1  # the tick of the failed write was kept
        ballast.unlink()
        write_ticks(bag, channels, tick, tick + 1500)
        tick += 1500
    finally:
        bag.close()
    parts = bag_parts(directory)
    assert [v for p in parts for v in x_values(p)] == [float(t) for t in range(tick)]
    assert_metadata_yaml_matches(directory, closed=True)


def test_metadata_yaml_that_cannot_be_replaced_at_a_split_is_replaced_at_the_flush(
        tmp_path, monkeypatch):
    directory = tmp_path / 'run'
    with BagDirectoryWriter(directory, max_duration_ns=10**9) as bag:
        channels = add_topics(bag)
        write_ticks(bag, channels, 0, 1001)
        mkstemp = bag_directory.tempfile.mkstemp

        def full_disk(**kwargs):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(bag_directory.tempfile, 'mkstemp', full_disk)
        with pytest.raises(OSError, match='went on in part .*run_1.mcap, but its '
                           'metadata.yaml could not be replaced'):
            write_ticks(bag, channels, 1001, 1002)  # the split
        write_ticks(bag, channels, 1002, 1500)
        # As after a writer killed during a split: the next part is read, not yet listed.
        assert metadata_yaml(directory)['relative_file_paths'] == ['run_0.mcap']
        assert [os.path.basename(p) for p in bag_parts(directory)] == [
            'run_0.mcap', 'run_1.mcap']
        monkeypatch.setattr(bag_directory.tempfile, 'mkstemp', mkstemp)
        bag.flush()
        assert_metadata_yaml_matches(directory, closed=False)
    parts = bag_parts(directory)
    assert [v for p in parts for v in x_values(p)] == [float(t) for t in range(1500)]


def commit_sizes(monkeypatch, bag_factory, ticks):
    """Return the bytes of each pwritev call while writing ``ticks`` with flushes."""
    sizes = []
    pwritev = os.pwritev

    def counting_pwritev(fd, buffers, offset):
        written = pwritev(fd, buffers, offset)
        sizes.append(written)
        return written

    payload = cdr.encode_float64(0.5)  # every chunk alike: only the summary may grow
    with bag_factory() as bag:
        channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
        monkeypatch.setattr(os, 'pwritev', counting_pwritev)
        for tick in range(ticks):
            bag.write(channel, payload, T0_NS + tick * TICK_NS)
            if tick % 100 == 99:
                bag.flush()
        monkeypatch.setattr(os, 'pwritev', pwritev)
    return sizes


def test_the_bytes_written_per_commit_are_bounded_by_the_part(monkeypatch, tmp_path):
    # 40 s of 1 kHz, a commit every 0.1 s: 400 commits; parts of 2 s hold 20 commits.
    ticks = 40_000
    split = commit_sizes(monkeypatch, lambda: BagDirectoryWriter(
        tmp_path / 'split', max_duration_ns=2 * 10**9, chunk_seconds=3600), ticks)
    whole = commit_sizes(monkeypatch, lambda: BagWriter(
        tmp_path / 'whole.mcap', chunk_seconds=3600), ticks)
    per_part = 20
    # The chunks' compressed sizes differ by a few bytes (their log times).
    assert max(split[-5 * per_part:]) <= 1.02 * max(split[:2 * per_part])
    # What makes it bounded: without splitting, the summary a commit rewrites grows
    # by one chunk index per commit (this test would fail with splitting off).
    assert whole[-1] > 2 * max(split)


# Writes /x (value = tick) as fast as it can, log time T0 + tick ms, in parts of 200 ms
# and chunks of 50 ms, and publishes the last tick it wrote in an 8-byte shared file.
KILLED_WRITER = """
import mmap, struct, sys
from eha_ros.recording import cdr
from eha_ros.recording.bag_directory import BagDirectoryWriter
path, progress_path, t0 = sys.argv[1], sys.argv[2], int(sys.argv[3])
with open(progress_path, 'r+b') as f:
    progress = mmap.mmap(f.fileno(), 8)
bag = BagDirectoryWriter(path, max_duration_ns=200_000_000, chunk_seconds=0.05,
                         metadata={'eha_ros': {'format': '3'}})
channel = bag.add_topic('/x', 'std_msgs/msg/Float64')
tick = 0
while True:
    bag.write(channel, cdr.encode_float64(float(tick)), t0 + tick * 1_000_000)
    progress[:8] = struct.pack('<q', tick)
    tick += 1
"""


@pytest.mark.parametrize('seed', range(4))
def test_sigkill_at_any_moment_loses_at_most_the_open_chunk(tmp_path, seed):
    directory = tmp_path / 'run'
    kill_tick = random.Random(seed).randrange(2000, 6000)
    last_written, _ = run_and_kill(KILLED_WRITER, directory, tmp_path / 'progress', T0_NS,
                                   kill_tick)
    metadata_yaml(directory)  # valid at every moment
    parts = bag_parts(directory)
    for part in parts[-2:]:
        mcap_reader.finish_truncated_bag(part)  # the parts that may have been open
    values = [v for p in parts for v in x_values(p)]
    assert values == [float(tick) for tick in range(len(values))]
    assert len(values) >= last_written + 1 - 50  # the open chunk: less than 50 ms
    for part in parts:
        rosbag2_rules.check_file(part)


def test_a_split_never_costs_more_than_the_data_it_holds(tmp_path):
    """A 1-byte size limit: each part still holds more payload bytes than it repeats."""
    directory = tmp_path / 'run'
    big_identity = {'eha_ros': {'format': '4', 'run': 'x' * 20_000}}  # as a node's
    with BagDirectoryWriter(directory, max_size_bytes=1, metadata=big_identity) as bag:
        channels = add_topics(bag)
        write_ticks(bag, channels, 0, 20_000)
    # What every part repeats: a new part's file as its writer opens it (same name length).
    opened = BagWriter(tmp_path / 'empty.mcap', metadata=big_identity)
    repeated = os.path.getsize(tmp_path / 'empty.mcap')
    opened.abandon()
    parts = bag_parts(directory)
    assert 1 < len(parts) < 20  # not a part per message
    for part in parts[:-1]:
        with open(part, 'rb') as stream:
            payload = sum(len(message.data) for _, _, message
                          in make_reader(stream).iter_messages(log_time_order=False))
        assert payload >= repeated > 20_000, part
    assert [v for p in parts for v in x_values(p)] == [float(t) for t in range(20_000)]
    assert_metadata_yaml_matches(directory, closed=True)
