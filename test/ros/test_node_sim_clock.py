"""The sim-time node takes /clock on its stepping thread: what docs/node.md says of it.

Real rclpy nodes in-process, each on a context of its own, a second node publishing
``/clock`` over real DDS: the first reading anchors the lock, a repeated reading is no
tick, a reading back in time is counted and the model goes on from it, an inactive node
does not step while its clock follows ``/clock``, a service is served while ``/clock`` is
silent, and the stepping thread stops within its bound while ``/clock`` is silent.
"""

import time

from eha_ros.recording.cdr import decode_clock
from eha_ros.ros.node import BETWEEN_STEPS_TIMEOUT_S, EhaNode
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from ros_helpers import wait_until
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

T0_NS = 7 * 10 ** 9 + 250_000  # not on a whole second: sec and nanosec both decoded
STEP_NS = 1_000_000
STOP_BOUND_S = 2.0  # docs/node.md: the stop, within 2 s


def clock_message(time_ns):
    message = Clock()
    message.clock.sec, message.clock.nanosec = divmod(time_ns, 10 ** 9)
    return message


class Rig:
    """A sim-time ``EhaNode`` and a ``/clock`` source spun by one executor."""

    def __init__(self, context, managed=False):
        self.node = EhaNode(context=context, managed=managed,
                            parameter_overrides=[Parameter('use_sim_time', value=True)])
        self.source = rclpy.create_node('clock_source', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.source)
        self.clock = self.source.create_publisher(Clock, '/clock', 10)

    def spin(self):
        self.executor.spin_once(timeout_sec=0.01)

    def matched(self):
        wait_until(lambda: self.clock.get_subscription_count() > 0, 10.0, self.spin,
                   'matching /clock')

    def clock_until(self, time_ns, condition, what):
        """Publish /clock at ``time_ns`` until ``condition()`` holds (best effort: repeat)."""
        message = clock_message(time_ns)

        def published():
            self.clock.publish(message)
            self.spin()
            return condition()
        wait_until(published, 10.0, self.spin, what)

    def close(self):
        self.executor.shutdown()
        self.source.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def rig(context):
    made = Rig(context)
    yield made
    made.close()


@pytest.fixture
def managed_rig(context):
    made = Rig(context, managed=True)
    yield made
    made.close()


def test_a_clock_message_decodes_to_its_nanoseconds_in_either_byte_order():
    data = serialize_message(clock_message(T0_NS))
    assert decode_clock(data) == T0_NS
    big = b'\x00\x00\x00\x00' + (7).to_bytes(4, 'big') + (250_000).to_bytes(4, 'big')
    assert decode_clock(big) == T0_NS
    with pytest.raises(ValueError, match='6 bytes'):
        decode_clock(data[:6])


def test_the_first_clock_anchors_a_repeat_is_no_tick_and_the_steps_follow(rig):
    node = rig.node
    rig.matched()
    assert not node.stepper.started and node.get_clock().now().nanoseconds == 0
    rig.clock_until(T0_NS, lambda: node.stepper.started, 'the clock lock')
    # Anchored at the first reading: step 0 at T0, nothing stepped, the ROS clock there.
    assert node.stepper.step_time_ns(0) == T0_NS and node.fleet.steps == 0
    assert node.get_clock().now().nanoseconds == T0_NS
    ticks = node.stepper.counters.ticks
    for _ in range(20):  # the same reading again and again: no change, so no tick
        rig.clock.publish(clock_message(T0_NS))
        rig.spin()
    rig.clock_until(T0_NS + 3 * STEP_NS, lambda: node.fleet.steps == 3, '3 steps')
    assert node.stepper.counters.ticks == ticks + 1  # one tick: the one change
    assert node.get_clock().now().nanoseconds == T0_NS + 3 * STEP_NS
    # The outputs' stamps are the steps' due times on that clock.
    assert [node.stepper.step_time_ns(k) for k in (1, 3)] == [
        T0_NS + STEP_NS, T0_NS + 3 * STEP_NS]


def test_a_clock_back_in_time_is_counted_and_the_model_goes_on_from_it(rig):
    node = rig.node
    rig.matched()
    rig.clock_until(T0_NS, lambda: node.stepper.started, 'the clock lock')
    rig.clock_until(T0_NS + 10 * STEP_NS, lambda: node.fleet.steps == 10, '10 steps')
    back = T0_NS - 500 * STEP_NS
    rig.clock_until(back, lambda: node.stepper.counters.clock_jumps_back == 1, 'the jump')
    assert node.fleet.steps == 10  # no step for the jump, the state kept
    assert node.get_clock().now().nanoseconds == back
    rig.clock_until(back + 4 * STEP_NS, lambda: node.fleet.steps == 14,
                    '4 steps from the new time')
    assert node.stepper.counters.clock_jumps_back == 1
    assert node.stepper.counters.skipped_steps == 0


def test_inactive_the_node_does_not_step_while_its_clock_follows_the_clock(managed_rig):
    rig, node = managed_rig, managed_rig.node
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    rig.matched()
    later = T0_NS + 40 * STEP_NS
    # Configured, not active: the clock follows, nothing steps, the lock is not anchored.
    rig.clock_until(later, lambda: node.get_clock().now().nanoseconds == later,
                    'the clock while inactive')
    assert node.fleet.steps == 0 and not node.stepper.started
    assert node._thread is None
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    rig.clock_until(later + STEP_NS, lambda: node.stepper.started, 'anchored when active')
    rig.clock_until(later + 6 * STEP_NS, lambda: node.fleet.steps == 5, '5 steps')
    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    end = later + 60 * STEP_NS
    rig.clock_until(end, lambda: node.get_clock().now().nanoseconds == end,
                    'the clock on, inactive')
    assert node.fleet.steps == 5
    assert node.trigger_shutdown() == TransitionCallbackReturn.SUCCESS


def test_a_service_is_served_between_steps_while_the_clock_is_silent(rig, context):
    node = rig.node
    rig.matched()
    rig.clock_until(T0_NS, lambda: node.stepper.started, 'the clock lock')
    rig.clock_until(T0_NS + 5 * STEP_NS, lambda: node.fleet.steps == 5, '5 steps')
    client = rig.source.create_client(Trigger, '/eha/reset')
    wait_until(client.service_is_ready, 10.0, rig.spin, 'the reset service')
    began = time.monotonic()
    future = client.call_async(Trigger.Request())
    # /clock silent from here: the stepping thread serves the request without a tick.
    wait_until(future.done, BETWEEN_STEPS_TIMEOUT_S + 5.0, rig.spin, 'the reset answer')
    assert future.result().success, future.result().message
    assert 'from step 6' in future.result().message
    assert time.monotonic() - began < BETWEEN_STEPS_TIMEOUT_S
    assert node.fleet.steps == 5


def test_the_stepping_thread_stops_within_its_bound_while_the_clock_is_silent(rig):
    node = rig.node
    rig.matched()
    rig.clock_until(T0_NS, lambda: node.stepper.started, 'the clock lock')
    thread = node._thread
    assert thread is not None and thread.is_alive()
    time.sleep(0.3)  # /clock silent: the thread is in its wait for /clock
    began = time.monotonic()
    node.stop()
    assert time.monotonic() - began < STOP_BOUND_S
    assert not thread.is_alive() and node._thread is None
