"""mcap_messages: a file's messages per topic, against the mcap project's own reader."""

import io

from eha_ros import make_model
from eha_ros.recording.mcap_messages import (_gather, _scan, McapReadError, McapStream,
                                             read_messages, TopicMessages)
from eha_ros.recording.run_recorder import record_simulation
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import simulate
from mcap.reader import make_reader
from mcap.writer import Writer
import numpy as np
import pytest


@pytest.fixture(scope='module')
def run_file(tmp_path_factory):
    """Return a real run file: eha_sim's paper_fig4 scenario (several chunks, 5 topics)."""
    case = load_scenario('paper_fig4')
    path = tmp_path_factory.mktemp('messages') / 'run.mcap'
    result = simulate(make_model(case.model, case.params(), case.dt_s), case.command,
                      case.load, case.duration_s)
    recorder = record_simulation(path, result, preset=case.preset, params=case.params())
    assert recorder.error is None
    return path


def reference(data):
    """Return ``{topic: [(log_time, payload)]}`` read by mcap's reader (file order)."""
    messages = {}
    reader = make_reader(io.BytesIO(data))
    for _, channel, message in reader.iter_messages(log_time_order=False):
        messages.setdefault(channel.topic, []).append((message.log_time, message.data))
    return messages, {record.name: dict(record.metadata) for record in reader.iter_metadata()}


def test_every_message_of_a_run_file_as_the_mcap_reader_reads_it(run_file):
    data = run_file.read_bytes()
    expected, expected_metadata = reference(data)
    metadata, messages, complete = read_messages(io.BytesIO(data))
    assert complete and metadata == expected_metadata
    channels = {channel.topic for channel in make_reader(io.BytesIO(data)).get_summary()
                .channels.values()}
    assert set(messages) == channels  # a channel without messages too, empty
    assert {topic for topic, received in messages.items() if len(received)} == set(expected)
    assert len(expected['/joint_states']) > 1000
    for topic, received in expected.items():
        received = messages[topic]
        assert list(received) == expected[topic], topic
        assert received.log_time.dtype == np.int64
        assert received[-1] == expected[topic][-1]


def test_a_cut_file_gives_the_messages_of_its_whole_chunks(run_file):
    data = run_file.read_bytes()
    whole, _ = reference(data)
    cut = data[:len(data) * 2 // 3]
    _, messages, complete = read_messages(io.BytesIO(cut))
    assert not complete
    steps = messages['/joint_states']
    assert 0 < len(steps) < len(whole['/joint_states'])
    assert list(steps) == whole['/joint_states'][:len(steps)]  # a prefix, nothing else


def test_a_corrupt_chunk_is_an_error_that_says_so(run_file):
    data = bytearray(run_file.read_bytes())
    chunk = make_reader(io.BytesIO(bytes(data))).get_summary().chunk_indexes[1]
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle:middle + 64] = bytes(64)  # inside its compressed records
    with pytest.raises(McapReadError, match='chunk'):
        read_messages(io.BytesIO(bytes(data)))
    with pytest.raises(McapReadError, match='magic'):
        read_messages(io.BytesIO(b'not an mcap file at all'))


def test_messages_outside_chunks_and_uncompressed_chunks_are_read():
    for chunked in (False, True):
        stream = io.BytesIO()
        writer = Writer(stream, use_chunking=chunked, compression='none' if chunked else 'zstd')
        writer.start('ros2', 'test')
        schema = writer.register_schema('s', 'ros2msg', b'')
        channels = [writer.register_channel(f'/t{i}', 'cdr', schema) for i in range(2)]
        sent = [(channels[k % 2], k * 10, bytes([k]) * (k % 5)) for k in range(40)]
        for channel, log_time, payload in sent:
            writer.add_message(channel, log_time, payload, log_time)
        writer.finish()
        _, messages, complete = read_messages(io.BytesIO(stream.getvalue()))
        assert complete
        for i in range(2):
            assert list(messages[f'/t{i}']) == [(t, p) for c, t, p in sent if c == channels[i]]


def test_take_and_join_keep_payloads_and_times():
    first = TopicMessages(np.array([1, 2, 3]), b'aabbbc', np.array([0, 2, 5, 6]))
    second = TopicMessages(np.array([4]), b'dd', np.array([0, 2]))
    joined = TopicMessages.join([first, second])
    assert list(joined) == [(1, b'aa'), (2, b'bbb'), (3, b'c'), (4, b'dd')]
    assert list(joined.take([3, 0])) == [(4, b'dd'), (1, b'aa')]
    assert joined.take(range(4)) is joined
    assert list(TopicMessages.join([])) == [] and joined.lengths.tolist() == [2, 3, 1, 2]
    with pytest.raises(IndexError):
        joined[4]


def test_gather_copies_the_byte_ranges_and_refuses_ranges_outside():
    rng = np.random.default_rng(3)
    data = rng.integers(0, 256, 5000, dtype=np.uint8).tobytes()
    lengths = rng.integers(0, 300, 400)
    lengths[:3] = 0, 5000, 1
    starts = np.array([rng.integers(0, len(data) - n + 1) for n in lengths])
    gathered = _gather(data, starts, lengths)
    assert gathered == b''.join(data[s:s + n] for s, n in zip(starts.tolist(), lengths.tolist()))
    assert _gather(data, starts[:0], lengths[:0]) == b''
    for start, length in [(4999, 2), (-1, 1), (0, 5001), (10, -1)]:
        with pytest.raises(IndexError):
            _gather(data, np.array([0, start]), np.array([3, length]))


def many_chunks():
    """Return an MCAP file of 40 small uncompressed chunks (two topics) and its messages."""
    stream = io.BytesIO()
    writer = Writer(stream, chunk_size=300, compression='none')
    writer.start('ros2', 'test')
    schema = writer.register_schema('s', 'ros2msg', b'')
    channels = [writer.register_channel(f'/t{i}', 'cdr', schema) for i in range(2)]
    for k in range(400):
        writer.add_message(channels[k % 3 // 2], k, bytes([k % 256]) * (k % 7), k)
    writer.finish()
    data = stream.getvalue()
    assert len(make_reader(io.BytesIO(data)).get_summary().chunk_indexes) > 30
    return data


def test_batches_of_several_chunks_keep_every_message_in_order():
    data = many_chunks()
    expected, _ = reference(data)
    batches = list(McapStream(io.BytesIO(data)))
    assert 1 < len(batches) < 10  # chunks read together
    for topic, sent in expected.items():
        assert [m for batch, _ in batches for m in batch.get(topic, [])] == sent, topic
    # The order of a batch's records says which message came first, across its chunks.
    for messages, order in batches:
        merged = sorted((position, log_time) for topic in messages
                        for position, (log_time, _) in zip(order[topic], messages[topic]))
        assert [log_time for _, log_time in merged] == sorted(t for _, t in merged)


def test_a_corrupt_chunk_gives_every_chunk_before_it_then_the_error():
    data = bytearray(many_chunks())
    expected, _ = reference(bytes(data))
    chunk = make_reader(io.BytesIO(bytes(data))).get_summary().chunk_indexes[12]
    data[chunk.chunk_start_offset + chunk.chunk_length - 5] ^= 0xFF  # its last record
    received = {}
    with pytest.raises(McapReadError, match='CRC'):
        for messages, _ in McapStream(io.BytesIO(bytes(data))):
            for topic, batch in messages.items():
                received.setdefault(topic, []).extend(batch)
    before = sum(len(messages) for messages in received.values())
    assert 0 < before < 400
    for topic, sent in received.items():  # a prefix of each topic, in order
        assert sent == expected[topic][:len(sent)]
    assert max(t for sent in received.values() for t, _ in sent) + 1 == before


def test_a_record_running_past_its_chunk_is_refused_even_if_the_next_chunk_follows():
    record = bytes([5]) + (30).to_bytes(8, 'little') + bytes(30)  # a 30-byte body
    records = np.frombuffer(record + record, np.uint8)
    assert _scan(records, np.array([len(records)]))[-1] == 2
    assert _scan(records, np.array([39, len(records)]))[-1] == 2  # ends where a chunk does
    assert _scan(records, np.array([20, len(records)]))[-1] == -1  # crosses a chunk's end
    assert _scan(records, np.array([5, len(records)]))[-1] == -1  # even its header


def test_publish_times_are_read_beside_log_times(tmp_path):
    """Written by the mcap package, in chunks and at top level: both times per message."""
    from mcap.writer import Writer
    path = tmp_path / 'times.mcap'
    for chunked in (True, False):
        with open(path, 'wb') as stream:
            writer = Writer(stream, use_chunking=chunked)
            writer.start(profile='ros2', library='test')
            schema = writer.register_schema('std_msgs/msg/Float64', 'ros2msg', b'float64 data')
            channel = writer.register_channel('/x', 'cdr', schema)
            for k in range(5):
                writer.add_message(channel, 1000 + k, b'%d' % k, 900 + 3 * k, k)
            writer.finish()
        with open(path, 'rb') as stream:
            messages = read_messages(stream)[1]['/x']
        assert messages.log_time.tolist() == [1000, 1001, 1002, 1003, 1004], chunked
        assert messages.publish_time.tolist() == [900, 903, 906, 909, 912], chunked
        taken = messages.take([3, 1])
        assert taken.publish_time.tolist() == [909, 903]
        assert messages.since(2).publish_time.tolist() == [906, 909, 912]
        assert messages.before(2).publish_time.tolist() == [900, 903]
        joined = TopicMessages.join([messages.before(1), messages.since(4)])
        assert joined.publish_time.tolist() == [900, 912]
