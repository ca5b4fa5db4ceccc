"""A flood of input messages neither breaks the clock lock nor loses the latest input.

The checks are the clock lock's invariants, not rates: every step executed (none skipped
or failed, every step's joint_states published in order with consecutive stamps) and the
model within one step of the clock after every tick (``worst_steps_behind`` 0). How fast
the machine keeps up is a benchmark figure (``bench/node_timing.py``), not a test.
"""

import contextlib
import math
import signal
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from ros_helpers import diagnostic_values, NodeProcess, RosProbe
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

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


def test_an_input_flood_keeps_the_model_on_the_clock_and_the_last_input_wins(probe):
    with NodeProcess('--params-file', 'config/eha.yaml') as node, \
            listening() as (states, diagnostics):
        probe.wait_for(lambda: len(states) >= 20, 20.0, 'the node publishing')
        command = probe.publisher(Float64, '/command')
        load = probe.publisher(Float64, '/load_torque')
        message = Float64()
        sent = 0
        flood_start_ns = time.time_ns()
        deadline = time.monotonic() + FLOOD_S
        while time.monotonic() < deadline:
            message.data = 0.05 if sent % 2 else -0.05
            command.publish(message)
            message.data = math.nan if sent % 7 == 0 else float(sent % 5)
            load.publish(message)
            sent += 1
            if sent % 200 == 0:
                probe.spin(0.0)
        flood_end_ns = time.time_ns()
        command.publish(Float64(data=0.15))
        load.publish(Float64(data=0.0))
        probe.wait_for(lambda: abs(states[-1].position[0] - 0.15) < 0.003, 10.0,
                       'the last command taking effect')
        probe.wait_for(lambda: stamp_ns(diagnostics[-1]) > flood_end_ns + 10 ** 9, 5.0,
                       'diagnostics after the flood')

        during = [d for d in diagnostics
                  if flood_start_ns + 10 ** 9 <= stamp_ns(d) <= flood_end_ns]
        assert len(during) >= 2, (len(during), sent)
        for report in during + diagnostics[-1:]:
            _, _, timing = diagnostic_values(report, 'timing')
            # No step skipped (a catch-up beyond the limit) or failed, and after every
            # tick the model was within one step of the clock.
            assert timing['skipped_steps'] == '0' and timing['failed_steps'] == '0', timing
            assert timing['worst_steps_behind'] == '0', timing
        # Every step executed and published, in order: consecutive stamps one step apart
        # from before the flood to after it (catch-up steps carry their own stamps).
        flood = [stamp_ns(s) for s in states
                 if flood_start_ns - 10 ** 8 <= stamp_ns(s) <= flood_end_ns + 10 ** 8]
        assert len(flood) > 1000
        assert {b - a for a, b in zip(flood, flood[1:])} == {STEP_NS}
        _, _, inputs = diagnostic_values(diagnostics[-1], 'inputs')
        assert int(inputs['commands']) > 1000  # the flood did reach the node
        assert int(inputs['loads_rejected']) > 0  # and its NaNs were refused
        assert all(math.isfinite(s.position[0]) for s in states)
        assert node.stop(signal.SIGINT) == 0
