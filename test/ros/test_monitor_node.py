"""``eha_monitor`` beside a real ``eha_node`` over DDS, a fault set at runtime by parameter.

The node runs as a process, the monitor as another (``eha_ros.cli.monitor``); the probe
drives the node with a triangle command from a thread of its own, collects the node's
``joint_states``, ``/parameter_events`` and the monitor's ``/diagnostics``, and sets
``fault.jam``, ``fault.runaway`` or an OFC at the sensor (5 Hz, 10 mrad) through the
node's parameters. The monitor follows the inputs the node reports each step was given
(``applied_command``, ``applied_load`` on ``actuator_states``). The truth of the onset is
the node's own output, read from its run file (every step): a jammed actuator's
angle is held exactly from the step the jam took effect (``docs/faults.md``), a
runaway's leaves the command at its full slew; the OFC's onset is the first step after
the node accepted its amplitude, which its parameter event stamps (so the latency is
measured from no later than the onset). The bounds: the jam is reported
``jam_window_s`` after the surface stopped (the triangle's 0.4 rad/s moves the twin by
``jam_motion_rad`` in 25 ms, inside that window); the runaway within 40 ms of its onset;
the OFC within three periods (docs/prognostics.md, "Monitoring a live actuator").
"""

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from eha_ros.health.monitor import MonitorThresholds
from eha_ros.recording.run_file import read_run
from eha_ros.recording.status_levels import ERROR
import numpy as np
import pytest
from rcl_interfaces.msg import ParameterEvent
from ros_helpers import diagnostic_values, NodeProcess, RosProbe
from sensor_msgs.msg import JointState

AMPLITUDE, PERIOD = 0.2, 2.0  # the triangle: 0.4 rad/s between its reversals
STATUS = ': health eha'
THRESHOLDS = MonitorThresholds()
OFC_HZ = 5.0
# Each fault's parameters, set in this order (the OFC's frequency before its amplitude).
FAULTS = {'jam': {'fault.jam': True}, 'runaway': {'fault.runaway': 1},
          'oscillation': {'fault.oscillation_at': 'sensor', 'fault.oscillation_hz': OFC_HZ,
                          'fault.oscillation_amplitude': 0.01}}


def triangle(t):
    """Return the triangle command at ``t`` [s]: 0 at t = 0, rising first."""
    phase = (t / PERIOD + 0.25) % 1.0
    return AMPLITUDE * (4.0 * phase - 1.0 if phase < 0.5 else 3.0 - 4.0 * phase)


class Sender:
    """Publish the triangle on ``joint_commands`` at 200 Hz from a thread and probe of its own.

    Each command is stamped with the time it is sent, as a ros2_control driver stamps
    them: the monitor places it by that stamp.
    """

    def __init__(self):
        """Create the probe and the publisher; match the node."""
        self.probe = RosProbe('sender')
        self.publisher = self.probe.node.create_publisher(JointState, 'joint_commands', 10)
        self.probe.wait_for(lambda: self.publisher.get_subscription_count() >= 1, 30.0,
                            'the node on joint_commands')
        self.start = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run)
        self._thread.start()

    def phase(self):
        """Return where the triangle is within its period, in [0, 1)."""
        return ((time.monotonic() - self.start) / PERIOD) % 1.0

    def _run(self):
        while not self._stop.is_set():
            message = JointState(name=['eha'],
                                 position=[triangle(time.monotonic() - self.start)])
            message.header.stamp = self.probe.node.get_clock().now().to_msg()
            self.publisher.publish(message)
            self._stop.wait(0.005)  # the publishing rate, not a wait for anything

    def close(self):
        """Stop the thread and close the probe."""
        self._stop.set()
        self._thread.join(10.0)
        self.probe.close()


def _stamp(message):
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec


def _monitor_statuses(arrays):
    statuses = []
    for array in list(arrays):
        try:
            statuses.append(diagnostic_values(array, STATUS))
        except KeyError:
            continue
    return statuses


def _monitored(probe, sender, states, arrays, fault, node, monitor):
    """Two healthy seconds with the monitor, then the fault; return when it was set [s].

    The probe may lag the node (it takes its joint_states one callback at a time): what
    it holds is selected by the states' stamps, never by how many it has.
    """
    try:
        probe.wait_for(lambda: len(_monitor_statuses(arrays)) >= 5, 30.0,
                       'statuses of the monitor')
        sender.probe.wait_for(lambda: sender.publisher.get_subscription_count() >= 2, 30.0,
                              'the monitor on joint_commands')
        # Two seconds of healthy motion: no failure reported. The monitor's twin follows
        # the inputs the node says each step was given (actuator_states), so late ticks
        # of the node on a loaded machine leave no residual. (The level may be WARN
        # there from an estimate: the twin starts with the loop's integrator at rest
        # beside a node in motion, a transient the bank takes for friction at first.)
        healthy_until = time.monotonic() + 2.0
        probe.wait_for(lambda: time.monotonic() > healthy_until, 5.0, 'healthy motion')
        before = _monitor_statuses(arrays)
        assert before and not any(values['failure'] for _, _, values in before), [
            s for s in before if s[2]['failure']][:1]
        # Set the fault mid-ramp (away from the triangle's reversals).
        probe.wait_for(lambda: 0.05 < sender.phase() % 0.5 < 0.15, 5.0, 'mid-ramp')
        set_at = probe.node.get_clock().now().nanoseconds * 1e-9
        results = probe.set_parameters('/eha', FAULTS[fault])
        assert all(r.successful for r in results), results
        probe.wait_for(lambda: (_monitor_statuses(arrays)[-1][2]['failure'] != ''), 10.0,
                       f'the monitor reporting the {fault}')
        probe.wait_for(lambda: _stamp(states[-1]) > set_at + 0.5, 20.0,
                       'joint_states half a second past the fault')
        return set_at
    except AssertionError as error:
        raise AssertionError(f'{error}\n{node.output()}\n{monitor.output()}') from None


@pytest.mark.parametrize('fault', sorted(FAULTS))
def test_the_monitor_names_a_fault_set_at_runtime_within_its_bound(fault, tmp_path):
    # The node follows the triangle before the monitor starts beside it (as a monitor
    # joins a running actuator): a command the node's reader missed while it matched
    # the sender would be a surface that did not move, which is what a jam is. The
    # truth of the onset is the node's run file: every step's output (the probe may
    # miss some on a loaded machine).
    with NodeProcess('-p', 'record:=true', '-p', f'record_dir:={tmp_path}') as node, \
            RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states', qos=1000)
        arrays = probe.collect(DiagnosticArray, '/diagnostics', qos=100)
        events = probe.collect(ParameterEvent, '/parameter_events', qos=100)
        sender = Sender()
        try:
            probe.wait_for(lambda: states and abs(states[-1].position[0]) > 0.05, 30.0,
                           'the node following the command')
            with NodeProcess(module='eha_ros.cli.monitor', args=['--node', '/eha']) as monitor:
                set_at = _monitored(probe, sender, states, arrays, fault, node, monitor)
        finally:
            sender.close()
        assert node.stop() == 0, node.output()
    level, message, values = _monitor_statuses(arrays)[-1]
    assert level == ERROR and values['failure'] == fault, message
    assert message.startswith(f'{fault} detected'), message
    detected = float(values['failure_time_s'])
    (path,) = tmp_path.iterdir()
    run = read_run(str(path))
    stamps = run.outputs['stamp_ns'] * 1e-9
    assert (np.diff(run.output_steps) == 1).all()  # every step, in order
    keep = stamps > set_at - 0.1
    after, positions = stamps[keep], run.outputs['measured_angle'][keep].tolist()
    if fault == 'jam':
        # The onset: the first step of the angle held to the end (the jam's step: its
        # angle is the one before).
        first = len(positions) - 1
        while first > 0 and positions[first - 1] == positions[-1]:
            first -= 1
        assert 0 < first < len(positions) - 100, positions[:50]
        onset = after[first]
        bound = THRESHOLDS.jam_window_s + 0.002
    elif fault == 'oscillation':
        # The onset is not in the outputs: it is the first step after the node accepted
        # the amplitude, which its /parameter_events stamps (no later than the onset).
        event = next(e for e in events if e.node == '/eha' and any(
            p.name == 'fault.oscillation_amplitude' and p.value.double_value > 0.0
            for p in e.changed_parameters))
        onset, bound = event.stamp.sec + 1e-9 * event.stamp.nanosec, 3.0 / OFC_HZ
        assert abs(float(values['oscillation_hz']) - OFC_HZ) < 0.15 * OFC_HZ, values
    else:
        # The onset: the first step moving up faster than the triangle ever does.
        first = next((i for i in range(1, len(after))
                      if positions[i] - positions[i - 1] > 1.0 * (after[i] - after[i - 1])),
                     None)
        assert first is not None, positions[:50]
        onset = after[first - 1]
        bound = 0.04
    assert onset <= detected <= onset + bound, (onset, detected, message)
