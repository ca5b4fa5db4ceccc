"""A flood of input messages neither breaks the clock lock nor loses the latest input.

The checks are the clock lock's invariants, not rates: every step executed (none skipped
or failed, every step's joint_states published in order with consecutive stamps, as the
node's own recording of what it published shows) and the model within one step of the
clock after every tick (``worst_steps_behind`` 0). The flood comes from a process of its
own (``input_flooder.py``). How fast
the machine keeps up is a benchmark figure (``bench/node_timing.py``), not a test.
"""

import contextlib
import math
import re
import signal
import threading

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.recording.run_file import read_run
import numpy as np
import pytest
from ros_helpers import diagnostic_values, INPUT_FLOODER, NodeProcess, RosProbe, run_bag_in
from sensor_msgs.msg import JointState

FLOOD_S = 3.5  # spans at least two of the node's 1 s diagnostics windows
STEP_NS = 1_000_000  # config/eha.yaml: 1 kHz


@pytest.fixture
def probe():
    with RosProbe() as ros:
        yield ros


def stamp_ns(msg):
    return msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec


@contextlib.contextmanager
def listening():
    """Spin a second probe in a thread: it takes every message while the test floods."""
    stop = threading.Event()
    with RosProbe('listener') as listener:
        states = listener.collect(JointState, '/joint_states', qos=1000)
        diagnostics = listener.collect(DiagnosticArray, '/diagnostics', qos=100)

        def spin():
            while not stop.is_set():
                listener.spin(0.05)
        thread = threading.Thread(target=spin)
        thread.start()
        try:
            yield states, diagnostics
        finally:
            stop.set()
            thread.join()


# Serial: it checks the clock lock's real-time invariants (no step skipped, never a step
# behind after a tick) under a flood; other tests busy on the cores would be measured along.
@pytest.mark.serial
def test_an_input_flood_keeps_the_model_on_the_clock_and_the_last_input_wins(probe, tmp_path):
    with NodeProcess('--params-file', 'config/eha.yaml',
                     '-p', f'record_dir:={tmp_path}') as node, \
            listening() as (states, diagnostics):
        probe.wait_for(lambda: len(states) >= 20, 20.0, 'the node publishing')
        with NodeProcess(script=INPUT_FLOODER, args=[str(FLOOD_S)]) as flooder:
            probe.wait_for(lambda: re.search(r'\bend \d+ \d+\n', flooder.output()),
                           FLOOD_S + 30.0, 'the flood sent')
            output = flooder.output()
            start, end = (re.search(pattern, output) for pattern in (
                r'\bstart (\d+)\n', r'\bend (\d+) (\d+)\n'))
            assert start and end, output
            flood_start_ns, (flood_end_ns, sent) = int(start[1]), map(int, end.groups())
            probe.wait_for(lambda: abs(states[-1].position[0] - 0.15) < 0.003, 10.0,
                           'the last command taking effect')
        probe.wait_for(lambda: stamp_ns(diagnostics[-1]) > flood_end_ns + 10 ** 9, 5.0,
                       'diagnostics after the flood')

        # The node kept reporting through the flood, and its report after it counts the
        # whole run: no step skipped (a catch-up beyond the limit) or failed, and after
        # every tick the model was within one step of the clock.
        assert any(flood_start_ns <= stamp_ns(d) <= flood_end_ns for d in diagnostics), sent
        _, _, timing = diagnostic_values(diagnostics[-1], 'timing')
        assert timing['skipped_steps'] == '0' and timing['failed_steps'] == '0', timing
        assert timing['worst_steps_behind'] == '0', timing
        _, _, inputs = diagnostic_values(diagnostics[-1], 'inputs')
        assert int(inputs['commands']) > 1000  # the flood did reach the node
        assert int(inputs['loads_rejected']) > 0  # and its NaNs were refused
        assert all(math.isfinite(s.position[0]) for s in states)
        # Every step executed and published, in order: the node's own record of what it
        # published (a listener on this busy machine may lose some in transport) has
        # every step, stamped one step apart (catch-up steps carry their own stamps).
        assert node.stop(signal.SIGINT) == 0
    run = read_run(run_bag_in(tmp_path))
    assert run.closed and not len(run.failed_steps) and run.steps == run.node_steps
    assert run.output_steps.tolist() == list(range(1, run.steps + 1))
    assert set(np.diff(run.outputs['stamp_ns']).tolist()) == {STEP_NS}
    flood = (run.outputs['output_time_ns'] >= flood_start_ns) & (
        run.outputs['output_time_ns'] <= flood_end_ns)
    assert np.count_nonzero(flood) > 1000
    assert len(run.inputs['command'].data) > 1000  # the flood, recorded as received
