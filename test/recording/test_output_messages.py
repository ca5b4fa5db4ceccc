"""FleetEncoder: the node's output payloads against the reference CDR encoders."""

import math

from eha_ros.model.actuators import Actuators
from eha_ros.model.faults import Faults
from eha_ros.model.fleet import ActuatorFleet, state_source, StateSource, write_state
from eha_ros.model.layout import new_arrays
from eha_ros.model.outputs import ACTUATOR_STATES, BOOL, FLOAT64, JOINT_STATE, OUTPUTS
from eha_ros.recording.cdr import encode_bool, encode_float64, encode_joint_state
from eha_ros.recording.output_messages import FleetEncoder, node_output_topics
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

_FIELDS = ('position', 'velocity', 'effort')


def reference_payloads(actuators, topics, fleet, stamp_ns):
    """Each topic's payload from the fleet's state arrays, by the from-scratch encoders."""
    sec, nanosec = divmod(stamp_ns, 10 ** 9)
    payloads = {}
    for topic in topics:
        if topic.role == ACTUATOR_STATES:
            names = [f'{name}/{row.name}' for name in actuators.names for row in topic.outputs]
            values = [float(getattr(fleet, row.attribute)[i])
                      for i in range(len(actuators)) for row in topic.outputs]
            payloads[topic.role] = encode_joint_state(sec, nanosec, '', names, values, (), ())
            continue
        joints = ([actuators.index[topic.actuator]] if topic.actuator
                  else range(len(actuators)))
        if topic.msg_type == JOINT_STATE:
            by_field = {row.field: row.attribute for row in topic.outputs}
            fields = [[float(getattr(fleet, by_field[f])[j]) for j in joints]
                      if f in by_field else [] for f in _FIELDS]
            payloads[topic.role] = encode_joint_state(
                sec, nanosec, '', [actuators.names[j] for j in joints], *fields)
            continue
        (row,) = topic.outputs
        (j,) = joints if topic.actuator else [0]
        value = getattr(fleet, row.attribute)[j]
        payloads[topic.role] = (encode_float64(float(value)) if topic.msg_type == FLOAT64
                                else encode_bool(bool(value)))
        assert topic.msg_type in (FLOAT64, BOOL)
    return payloads


@pytest.mark.parametrize('names, per_actuator', [
    (['eha'], True), (['eha'], False), (['left', 'right', 'rudder'], True)])
def test_payloads_are_the_reference_encoders_bytes_step_after_step(names, per_actuator):
    actuators = Actuators(names)
    topics = node_output_topics(actuators, per_actuator)
    encode = FleetEncoder(actuators, topics)
    n = len(names)
    fleet = ActuatorFleet('first_order', n=n)
    fleet.set_faults(n - 1, Faults(sensor_bias_rad=0.01))  # measured angle != theta
    commands = np.linspace(0.05, 0.2, n)
    seen = set()
    for step in range(1, 400):
        fleet.step(commands * math.sin(step * 0.02), 150.0 * math.cos(step * 0.01))
        stamp_ns = 1_700_000_000_123_456_789 + step * 1_000_000
        assert encode(fleet.state_arrays, stamp_ns) == reference_payloads(
            actuators, topics, fleet, stamp_ns)
        seen.update((bool(s), bool(a)) for s, a in zip(fleet.stuck, fleet.aiding))
    assert fleet.measured_angle[-1] != fleet.angle[-1]
    # every flag both ways, so that each went into the payloads as 0 and as 1
    assert {s for s, _ in seen} == {a for _, a in seen} == {False, True}


def test_a_payload_is_a_standard_joint_state_and_survives_the_next_call():
    actuators = Actuators(['a', 'b'])
    encode = FleetEncoder(actuators, node_output_topics(actuators, False))
    fleet = ActuatorFleet('first_order', n=2)
    fleet.step([0.1, -0.1], 0.0)
    first = encode(fleet.state_arrays, 5 * 10 ** 9 + 7)
    kept = dict(first)
    fleet.step([0.1, -0.1], 0.0)
    encode(fleet.state_arrays, 6 * 10 ** 9)
    assert first == kept  # bytes of their own, not views of the buffer
    message = deserialize_message(first['joint_states'], JointState)
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (5, 7)
    assert list(message.name) == ['a', 'b']


def test_stamps_outside_int32_seconds_are_refused():
    actuators = Actuators(['eha'])
    encode = FleetEncoder(actuators, node_output_topics(actuators, False))
    state = new_arrays(1)
    assert encode(state, -10 ** 9)['joint_states'] == encode_joint_state(
        -1, 0, '', ['eha'], [0.0], [0.0], [0.0])
    with pytest.raises(ValueError, match='int32'):
        encode(state, 2 ** 31 * 10 ** 9)


def test_write_state_reads_back_as_written():
    floats, flags = new_arrays(2)
    for k, row in enumerate(OUTPUTS):
        value = [True, False] if row.is_bool else [k + 0.5, -k - 0.25]
        write_state(floats, flags, row.attribute, value)
    for k, row in enumerate(OUTPUTS):
        source = state_source(row.attribute)
        if source.kind == StateSource.MEASURED:
            got = np.where(flags[source.faulted_row] != 0, floats[source.measured_row],
                           floats[source.row])
        elif source.kind == StateSource.FLOAT:
            got = floats[source.row]
        else:
            got = flags[source.row] != 0
        expected = [True, False] if row.is_bool else [k + 0.5, -k - 0.25]
        assert got.tolist() == expected, row.name
