"""The node's one step count, and a recorder that fails under it: real rclpy nodes in-process.

The ``eha`` node runs in this process (so the test can reach its model) on its own rclpy
context, with a second node publishing ``/clock`` over real DDS; its recorder is the real
``RunRecorder`` writing a real file, read back by the three independent readers.
"""

import math
import time

from eha_ros.model.layout import KP
from eha_ros.recording.run_file import read_run
from eha_ros.recording.run_recorder import RunRecorder
from eha_ros.ros.diagnostics import ERROR
from eha_ros.ros.node import EhaNode
from mcap_readers import read_with_all_readers
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_helpers import wait_until
from rosgraph_msgs.msg import Clock

T0_NS = 5 * 10 ** 9
STEP_NS = 1_000_000


def clock_message(time_ns):
    message = Clock()
    message.clock.sec, message.clock.nanosec = divmod(time_ns, 10 ** 9)
    return message


def test_a_failed_step_is_one_step_for_the_clock_lock_the_model_and_the_record(
        context, tmp_path):
    """A step whose state is refused: one count of steps, stamps still on the clock."""
    node = EhaNode(context=context,
                   parameter_overrides=[Parameter('use_sim_time', value=True)])
    node.attach_recorder(RunRecorder(tmp_path / 'run.mcap', threaded=False))
    source = rclpy.create_node('clock_source', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(source)
    clock = source.create_publisher(Clock, '/clock', 10)
    good = node.fleet._params[0, KP]
    # No parameter set the library accepts makes a step non-finite, so the test breaks
    # the kernel's parameter row itself (a NaN Kp, column KP of layout.parameter_row): the
    # real model then refuses its step's non-finite state (FloatingPointError).
    assert good == node.fleet.params[0].kp_a_per_rad

    def spin():
        executor.spin_once(timeout_sec=0.01)

    def tick(time_ns):
        """Publish /clock at ``time_ns`` until the node stepped to that reading.

        (The stepping thread runs the tick: the model's step count, which the step adds
        to after its kernel ran, says the step is over.)
        """
        steps = (time_ns - T0_NS) // STEP_NS
        deadline = time.monotonic() + 10.0
        while not (node.stepper.started and node.fleet.steps >= steps
                   and node.get_clock().now().nanoseconds >= time_ns):
            assert time.monotonic() < deadline, f'no tick at /clock {time_ns}'
            clock.publish(clock_message(time_ns))
            for _ in range(5):
                spin()

    try:
        wait_until(lambda: clock.get_subscription_count() > 0, 10.0, spin, 'matching /clock')
        wait_until(lambda: node.stepper.started, 10.0,
                   lambda: (clock.publish(clock_message(T0_NS)), spin()), 'the clock lock')
        for k in range(1, 31):
            if k == 11:
                node.fleet._params[0, KP] = math.nan
            tick(T0_NS + k * STEP_NS)
            if k == 11:
                node.fleet._params[0, KP] = good
        assert node.failed_steps == 1
        # One count: the clock lock, the model and the diagnostics agree on 30 steps.
        assert node.fleet.steps == 30
        assert node.stepper.counters.steps == 30
        assert node.fleet.steps * node.fleet.dt == pytest.approx(30 * STEP_NS * 1e-9)
        node.close_recorder()
    finally:
        executor.shutdown()
        source.destroy_node()
        node.destroy_node()
    run = read_run(tmp_path / 'run.mcap')
    steps = run.output_steps.tolist()
    assert steps[-1] == 30 and set(range(1, 31)) - set(steps) <= {11}
    # Every output carries the model time of its step: no step number shifted by the failure.
    assert run.outputs['stamp_ns'].tolist() == [T0_NS + k * STEP_NS for k in steps]


def test_a_recorder_overflow_stops_the_recording_not_the_node(context, tmp_path):
    """The writer falls behind: the node keeps stepping, the file stays readable."""
    path = tmp_path / 'run.mcap'
    recorder = RunRecorder(path, max_queued=100)  # 14 steps of outputs at 1 kHz
    node = EhaNode(context=context, autostart=False)
    node.attach_recorder(recorder)
    node.start()
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        wait_until(lambda: recorder.error is not None, 10.0,
                   lambda: executor.spin_once(timeout_sec=0.01), 'the overflow')
        failed_at = node.fleet.steps
        wait_until(lambda: node.fleet.steps > failed_at + 500, 10.0,
                   lambda: executor.spin_once(timeout_sec=0.01), '500 steps after it')
        status = recorder.diagnostic_status()
        assert status['level'] == ERROR and 'fell 100 messages behind' in status['message']
        assert node.stepper.counters.skipped_steps == 0
        node.close_recorder()
    finally:
        executor.shutdown()
        node.destroy_node()
    assert recorder.dropped > 0
    for name, result in read_with_all_readers(path).items():
        assert result['errors'] == [] and result['complete'], name
    read_run(path)  # a run file still (its steps: what was written before the overflow)
