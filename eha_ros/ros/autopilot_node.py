"""``eha_autopilot``'s node: the example flight-control law on the aircraft's ``Imu``.

Thin: the law is ``eha_ros.flight.law.FlightLaw``, the references the scenario's
(``flight.loop.references``). It subscribes to ``aircraft/imu`` (the only input the law
reads, as an aircraft's inertial unit gives it) and publishes ``joint_commands`` (a
``JointState``: each actuator's name and command [rad]) and ``autopilot/status`` (a
``Float64MultiArray``, ``STATUS_LABELS``: the stamp of the ``Imu`` it answered, then the
law's outputs, for records).

- Lock-step (``eha_fdm`` owns ``/clock``): it answers every ``Imu`` of a law step (the
  model step k = (stamp - first stamp)/dt a multiple of the law's divider): commands,
  then, once the commands are acknowledged by every subscriber (the node), the status,
  which is what ``eha_fdm`` waits for before it advances the clock. A state it has
  answered already (the FDM repeats the first one until this node is subscribed) gets
  the same status again, and the law does not run twice.
- Real time: a timer at ``law.rate_hz`` on the latest ``Imu``.
"""

import time
from typing import Optional

from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .private_node import PrivateNode
from ..flight.frames import aerospace_angles
from ..flight.law import FlightLaw, LAW_OUTPUTS
from ..flight.loop import references
from ..flight.scenario import FlightScenario

__all__ = ['AutopilotNode', 'STATUS_LABELS', 'stamp_ns']

STATUS_LABELS = ('imu_stamp_ns',) + LAW_OUTPUTS
# The heartbeat of the lock-step node's writers: its waits for acknowledgements are short
# (with a node whose readers answer a heartbeat at once, eha_flight's, under a millisecond).
_HEARTBEAT_NS = 500_000
_ACK_TIMEOUT = Duration(seconds=10)
_MATCH_S = 30.0
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# The history of a writer of the node's inputs (the commands, the FDM's loads): a
# reliable KEEP_LAST writer drops what its history cannot hold before the node has
# acknowledged it, which the node counts lost (docs/node.md, "Queues and
# acknowledgements"); 1000 is 10 s of commands at the law's 100 Hz, so a node starved of
# CPU for seconds still receives every one.
INPUT_WRITER_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def stamp_ns(header) -> int:
    """Return a header's stamp in integer nanoseconds."""
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


class AutopilotNode:
    """The law as a node on a context of its own; ``spin_once`` serves it."""

    def __init__(self, scenario: FlightScenario, lock_step: bool = True) -> None:
        """Create the node, its subscription, publishers and (real time) its timer."""
        self.scenario = scenario
        config = scenario.config
        self.lock_step = lock_step
        self.law = FlightLaw(config)
        self._divider = config.law_divider()
        self._step_ns = round(1e9 * config.dt)
        self._ros = PrivateNode('eha_autopilot', _HEARTBEAT_NS if lock_step else None)
        node = self.node = self._ros.node
        self._commands = node.create_publisher(JointState, 'joint_commands', INPUT_WRITER_QOS)
        # A deep history, as the commands': the node records the status too.
        self._status = node.create_publisher(Float64MultiArray, 'autopilot/status',
                                             INPUT_WRITER_QOS)
        node.create_subscription(Imu, 'aircraft/imu', self._on_imu, QOS)
        self._names = list(config.actuator_names)
        self._first_ns: Optional[int] = None
        self._trim_pitch = 0.0
        self._latest: Optional[Imu] = None
        self._answered: Optional[int] = None
        self._last_status: Optional[Float64MultiArray] = None
        self.updates = 0
        if not lock_step:
            node.create_timer(1.0 / config.law.rate_hz, self._on_timer)

    def _on_imu(self, message: Imu) -> None:
        if self._first_ns is None:
            self._first_ns = stamp_ns(message.header)
            o = message.orientation
            self._trim_pitch = aerospace_angles((o.x, o.y, o.z, o.w))[1]
        self._latest = message
        if self.lock_step:
            stamp = stamp_ns(message.header)
            if stamp == self._answered:
                # The FDM repeats a state whose answer it has not seen (it may have
                # published it before this node subscribed): answer again, same status.
                self._status.publish(self._last_status)
                return
            step = round((stamp - self._first_ns) / self._step_ns)
            if step % self._divider == 0:
                self._update(message, step * self.scenario.config.dt)

    def _on_timer(self) -> None:
        if self._latest is not None:
            self._update(self._latest, (stamp_ns(self._latest.header) - self._first_ns) * 1e-9)

    def _update(self, imu: Imu, t: float) -> None:
        """Run the law on ``imu`` at model time ``t``; publish the commands and the status."""
        bank_ref, pitch_ref = references(self.scenario, t, self._trim_pitch)
        o, w, a = imu.orientation, imu.angular_velocity, imu.linear_acceleration
        commands = self.law.update((o.x, o.y, o.z, o.w), (w.x, w.y, w.z), (a.x, a.y, a.z),
                                   bank_ref, pitch_ref)
        message = JointState()
        message.header.stamp = imu.header.stamp
        message.name = self._names
        message.position = [float(c) for c in commands]
        if self.lock_step:
            self._await_node()
        self._commands.publish(message)
        if self.lock_step and not self._commands.wait_for_all_acked(_ACK_TIMEOUT):
            raise TimeoutError('the node did not acknowledge the commands within 10 s')
        status = Float64MultiArray()
        status.layout.dim = [MultiArrayDimension(label=','.join(STATUS_LABELS),
                                                 size=len(STATUS_LABELS),
                                                 stride=len(STATUS_LABELS))]
        status.data = [float(stamp_ns(imu.header))] + [
            float(self.law.outputs[name]) for name in LAW_OUTPUTS]
        self._status.publish(status)
        self._answered, self._last_status = stamp_ns(imu.header), status
        self.updates += 1

    def _await_node(self) -> None:
        """Wait until the node subscribes to ``joint_commands`` (at most ``_MATCH_S``).

        A command published before the match is lost, and ``wait_for_all_acked`` would
        return at once (nobody to wait for): in lock-step the node must have every one.
        """
        deadline = time.monotonic() + _MATCH_S
        while self._commands.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise TimeoutError(f'no node subscribed to joint_commands within {_MATCH_S} s')
            time.sleep(0.001)

    def spin_once(self, timeout_s: float = 0.05) -> None:
        """Serve the subscription and the timer once."""
        self._ros.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        """Destroy the node and its context."""
        self._ros.close()
