"""The aircraft loop over ROS: eha_node, eha_autopilot and the FDM node in lock-step.

Real processes over real DDS (the node and the autopilot as their console scripts, the
FDM node in the test process): the trajectory is the offline loop's, two runs are
bit-identical, and the Imu carries the state in the documented frames.
"""

import math
import threading

from eha_ros.flight.aircraft import Aircraft, STATE_INDEX
from eha_ros.flight.loop import fly
from eha_ros.flight.scenario import load_flight_scenario
from eha_ros.ros.fdm_node import FdmNode
from flight_configs import scenario_file
import numpy as np
from ros_helpers import NodeProcess, RosProbe
from sensor_msgs.msg import Imu


def _short(directory, name):
    """Return the path of a short version of flight scenario ``name``: 0.45 s of flight.

    The jammed aileron jams at 0.2 s, the bank doublet's roll-in starts at 0.1 s.
    """
    def change(data):
        data['duration_s'] = 0.45
        data['bank'] = 'step:20deg@0.1'
        if 'faults' in data:
            data['faults'] = {'left_aileron': ['jam=true@0.2']}
    return scenario_file(directory, name, change, name=name + '.yaml')


def _fly_ros(path, imu=None):
    """Fly scenario ``path`` with eha_node and eha_autopilot processes; return the run."""
    scenario = load_flight_scenario(path)
    config = scenario.config
    with NodeProcess('--params-file', config.actuators_file, '-p', 'use_sim_time:=true') as node, \
            NodeProcess(module='eha_ros.cli.autopilot', args=['--scenario', path]) \
            as autopilot, Aircraft(config) as aircraft:
        fdm = FdmNode(scenario, aircraft)
        try:
            if imu is None:
                return fdm.fly_lock_step()
            return _with_probe(fdm, imu)
        except TimeoutError as error:
            raise AssertionError(f'{error}\n' + node.output() + autopilot.output()) from None
        finally:
            fdm.close()


def _with_probe(fdm, imu):
    """Fly in a thread while the probe collects ``aircraft/imu``; return the run."""
    with RosProbe() as probe:
        received = probe.collect(Imu, 'aircraft/imu')
        result = {}

        def flight():
            try:
                result['run'] = fdm.fly_lock_step()
            except BaseException as error:  # reported in the test's thread
                result['error'] = error
        thread = threading.Thread(target=flight)
        thread.start()
        while thread.is_alive():
            probe.spin(0.01)
        thread.join()
        for _ in range(50):
            probe.spin(0.01)
        if 'error' in result:
            raise result['error']
        imu.extend(received)
        return result['run']


def test_the_lock_step_flight_is_the_offline_one(tmp_path):
    path = _short(tmp_path, 'jammed_aileron')
    ros = _fly_ros(path)
    offline = fly(load_flight_scenario(path))
    for name in ('bank_rad', 'pitch_rad'):
        difference = np.abs(ros.law_output(name) - offline.law_output(name))
        assert math.degrees(difference.max()) < 0.01, name
    # The same inputs, the same steps: the same bits.
    for name in ('state', 'law', 'load', 'angle', 'velocity', 'motor_torque'):
        assert np.array_equal(getattr(ros, name), getattr(offline, name)), name
    left = ros.names.index('left_aileron')
    assert np.all(ros.angle[200:, left] == ros.angle[200, left])  # jammed from 0.2 s


def test_two_lock_step_flights_are_bit_identical_and_the_imu_is_in_flu(tmp_path):
    path = _short(tmp_path, 'bank_doublet')
    imu = []
    first = _fly_ros(path, imu)
    second = _fly_ros(path)
    for name in ('state', 'law', 'load', 'angle', 'velocity', 'motor_torque'):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name
    # One Imu per law step (repeated while the autopilot's answer is awaited), each the
    # state of its step; the roll-in to the right (a positive JSBSim roll rate) is a
    # positive angular_velocity.x.
    by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in imu}
    assert len(by_stamp) == len(first.state) - 1
    steps = sorted(by_stamp)
    assert [by_stamp[s].angular_velocity.x for s in steps] == list(first.field('p_flu')[:-1])
    assert [by_stamp[s].orientation.w for s in steps] == list(first.field('qw')[:-1])
    for m in imu:  # a repeat is the same state
        assert m.angular_velocity.x == by_stamp[(m.header.stamp.sec,
                                                 m.header.stamp.nanosec)].angular_velocity.x
    assert max(m.angular_velocity.x for m in imu) > 0.01
    assert all(m.header.frame_id == 'base_link' for m in imu)
    assert first.state[-1, STATE_INDEX['phi_rad']] > math.radians(1.0)
