"""Check that a run read and replayed in windows is the run read and replayed at once.

``eha_replay`` streams: it reads a run in windows of steps (``run_stream.iter_run``) and
replays them one after another (``replay.Replayer``). A window boundary must change
nothing: the windows, put end to end, hold exactly what ``read_run`` gives (every input
at its step, every parameter change, every failed step, every output of every step), and
a verification in windows reports exactly what a verification in one window does. And
(independently, by the mcap package's reader) a closed run's every output message is in
it: each output topic has one message per output step.
"""

from eha_ros.recording.run_file import read_run, run_parts
from eha_ros.recording.run_stream import iter_run
from eha_ros.sim.replay import verify_run
from mcap.reader import make_reader
import numpy as np

# A window per batch of chunks read (1: the smallest there is), an odd size, one larger than a
# chunk.
WINDOW_STEPS = (1, 97, 1500)


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == 'f':
        return a.shape == b.shape and bool(((a == b) | (np.isnan(a) & np.isnan(b))).all())
    return a.shape == b.shape and bool((a == b).all())


def _message_counts(path):
    counts = {}
    for part in run_parts(path):
        with open(part, 'rb') as stream:
            for _, channel, _ in make_reader(stream).iter_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def check_windows(path, window_steps=WINDOW_STEPS):
    """Assert that every window size of ``window_steps`` gives what one window gives."""
    whole = read_run(path)
    one, _ = verify_run(path)
    if whole.closed:
        counts = _message_counts(path)
        for topic in whole.info.output_topic_table():
            assert counts.get(whole.topics[topic.role], 0) == len(whole.output_steps), topic
    for size in window_steps:
        windows = list(iter_run(path, size))
        first = 0
        for window in windows:
            assert window.first_step == first, (size, window.first_step, first)
            first = window.steps
        last = windows[-1]
        assert (last.steps, last.complete, last.closed, last.node_steps, last.relocated) == (
            whole.steps, whole.complete, whole.closed, whole.node_steps, whole.relocated)
        assert _same(np.concatenate([w.output_steps for w in windows]), whole.output_steps)
        assert _same(np.concatenate([w.failed_steps for w in windows]), whole.failed_steps)
        for key, values in whole.outputs.items():
            assert _same(np.concatenate([w.outputs[key] for w in windows]), values), key
        changes = [change for w in windows for change in w.parameter_changes]
        assert changes == whole.parameter_changes
        for role, stream in whole.inputs.items():
            for field in ('receive_time_ns', 'steps_done', 'data', 'undecodable'):
                joined = [value for w in windows for value in getattr(w.inputs[role], field)]
                assert joined == getattr(stream, field), (size, role, field)
        streamed, _ = verify_run(path, window_steps=size)
        assert streamed.windows == len(windows)
        for name in ('report', 'inputs', 'rejected', 'undecodable', 'parameter_changes',
                     'disagreements'):
            assert getattr(streamed, name) == getattr(one, name), (size, name)
        for name in ('output_steps', 'failed_steps'):
            a, b = getattr(streamed, name), getattr(one, name)
            assert (a.count, a.runs, a.shown, a.last) == (b.count, b.runs, b.shown, b.last)
    return whole, one
