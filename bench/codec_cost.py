"""The package's own CDR codec and MCAP writer beside the libraries that do the same.

Usage: ``python bench/codec_cost.py [--quick] [--json]``

- **encoding one step's outputs** of a one-actuator node (its 8 topics: ``joint_states``,
  ``actuator_states`` and the 6 one-value topics) with the node's encoder
  (``output_messages.FleetEncoder``), against filling the message objects and
  ``rclpy.serialization.serialize_message`` on each (what a node written on rclpy's
  messages pays per step); the same for 7 actuators on the 2 topics of every actuator;
- **decoding an input** ``JointState`` of one name (``cdr.decode_joint_state_fields``,
  what ``input_messages.apply_input`` reads), against ``deserialize_message``;
- **writing** ``MESSAGES`` recorded ``joint_states`` payloads to an MCAP file with the
  recorder's writer (``mcap_writer.BagWriter``: chunks committed as complete, indexed
  files), against the ``mcap`` package's ``Writer`` (summary written at ``finish`` only),
  both zstd.

Each figure is the best of ``ROUNDS`` rounds, in us per call or per message.
"""

import argparse
import os
import sys
import tempfile
import time

from figures import emit, figure  # bench/figures.py

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

ROUNDS = 5
MESSAGES = 50_000


def best_us(function, calls, rounds=ROUNDS):
    """Return the fastest round's time per call [us] of ``function()``."""
    best = float('inf')
    for _ in range(rounds):
        began = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - began) / calls)
    return best * 1e6


def encode_step(count, per_actuator, calls):
    """Return ``(ours, rclpy)`` us per step's outputs of ``count`` actuators."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64
    from eha_ros.model.actuators import Actuators
    from eha_ros.model.fleet import ActuatorFleet
    from eha_ros.model.parameters import preset
    from eha_ros.recording.output_messages import FleetEncoder, node_output_topics
    actuators = Actuators([f'a{i}' for i in range(count)] if count > 1 else ['eha'])
    fleet = ActuatorFleet('first_order', [preset('reversible')] * count, dt=1e-3)
    fleet.step([0.01] * count, [0.0] * count)
    topics = node_output_topics(actuators, per_actuator)
    encoder = FleetEncoder(actuators, topics)
    state = fleet.state_arrays
    ours = best_us(lambda: encoder(state, 123_456_789), calls)
    names = list(actuators.names)
    others = [f'{name}/{q}' for name in names for q in (
        'friction_torque', 'stuck', 'aiding', 'spool_position', 'pressure', 'current',
        'angle')]
    angle, velocity, torque = (fleet.measured_angle.tolist(), fleet.velocity.tolist(),
                               fleet.motor_torque.tolist())

    def with_rclpy():
        joint = JointState(name=names, position=angle, velocity=velocity, effort=torque)
        joint.header.stamp.sec, joint.header.stamp.nanosec = 0, 123_456_789
        other = JointState(name=others, position=[0.0] * len(others))
        other.header.stamp = joint.header.stamp
        out = [serialize_message(joint), serialize_message(other)]
        if per_actuator:
            out += [serialize_message(Float64(data=0.5)) for _ in range(5)]
            out.append(serialize_message(Bool(data=True)))
        return out
    return ours, best_us(with_rclpy, calls)


def decode_input(calls):
    """Return ``(ours, rclpy)`` us per input JointState decoded."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState
    from eha_ros.recording.cdr import decode_joint_state_fields
    data = serialize_message(JointState(name=['eha'], position=[0.1]))
    return (best_us(lambda: decode_joint_state_fields(data), calls),
            best_us(lambda: deserialize_message(data, JointState), calls))


def write_messages(messages):
    """Return ``(ours, mcap package)`` us per message written to an MCAP file."""
    from mcap.writer import Writer
    from eha_ros.recording.cdr import encode_joint_state
    from eha_ros.recording.mcap_writer import BagWriter
    payload = encode_joint_state(0, 0, '', ['eha'], [0.1], [0.2], [0.3])
    with tempfile.TemporaryDirectory() as tmp:
        def ours():
            with BagWriter(os.path.join(tmp, 'ours.mcap')) as bag:
                channel = bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
                for k in range(messages):
                    bag.write(channel, payload, 1_000_000 * (k + 1))

        def package():
            with open(os.path.join(tmp, 'theirs.mcap'), 'wb') as stream:
                writer = Writer(stream)
                writer.start(profile='ros2', library='bench')
                schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
                channel = writer.register_channel('/joint_states', 'cdr', schema)
                for k in range(messages):
                    writer.add_message(channel, 1_000_000 * (k + 1), payload,
                                       1_000_000 * (k + 1), k)
                writer.finish()
        return (best_us(ours, 1, 3) / messages, best_us(package, 1, 3) / messages)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='fewer calls')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    options = parser.parse_args()
    calls = 500 if options.quick else 5000
    one = encode_step(1, True, calls)
    seven = encode_step(7, False, calls)
    decode = decode_input(calls)
    write = write_messages(MESSAGES // 10 if options.quick else MESSAGES)
    rows = [
        ('encoding one step, 1 actuator (8 topics)', one, 'rclpy serialize_message'),
        ('encoding one step, 7 actuators (2 topics)', seven, 'rclpy serialize_message'),
        ('decoding an input JointState', decode, 'rclpy deserialize_message'),
        ('writing a message to MCAP (zstd)', write, 'mcap package Writer'),
    ]
    for name, (ours, theirs), baseline in rows:
        print(f'{name}: {ours:.2f} us, {baseline} {theirs:.2f} us ({ours / theirs:.2f}x)')
    if options.json:
        emit('codec_cost', [
            figure('recording', name, ours, 'us', baseline=baseline, baseline_value=theirs)
            for name, (ours, theirs), baseline in rows])


if __name__ == '__main__':
    main()
