"""What a one-actuator node's tick costs, part by part, warm, in a tight loop.

Usage: ``python bench/tick_parts.py [--ticks 20000 | --quick] [--domain-id 78] [--json]``

A real ``EhaNode`` (first-order model, default parameters, no recorder, not started, no
publisher on its inputs and no subscriber on its outputs) in this process, in ROS domain
``--domain-id`` with discovery on localhost only. Each figure is the thread CPU time of
``--ticks`` calls over their count, in µs, three rounds: the whole tick (one step due
each), then its parts alone (the six takes from empty input topics, the fleet step, the
saturation counts, the encoding, the publishes), then what one ``commands`` message
costs beyond its take (``apply_input``, the watchdog). Warm caches: between the 1 kHz
node's sleeps a tick costs two to three times as much (``bench/node_timing.py``'s
``_tick CPU``). No target is set: each part's figure is its fastest round, beside the
whole tick's fastest round. ``--quick`` makes ``QUICK_TICKS`` calls per figure; ``--json``
also prints the figures as one JSON object on the last line (``bench/figures.py``).
"""

import argparse
import os
import time

from figures import emit, figure  # bench/figures.py

QUICK_TICKS = 2000


def _per_call_us(function, calls):
    start = time.thread_time_ns()
    for _ in range(calls):
        function()
    return (time.thread_time_ns() - start) / calls / 1e3


def main():
    """Print the tick's and its parts' thread CPU per call, three rounds."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--ticks', type=int, default=20000, help='calls per figure')
    parser.add_argument('--quick', action='store_true', help=f'{QUICK_TICKS} calls per figure')
    parser.add_argument('--domain-id', type=int, default=78, help='ROS_DOMAIN_ID')
    parser.add_argument('--json', action='store_true',
                        help='also print the figures as JSON on the last line')
    options = parser.parse_args()
    ticks = QUICK_TICKS if options.quick else options.ticks
    os.environ['ROS_DOMAIN_ID'] = str(options.domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy

    from eha_ros.recording.cdr import encode_float64_multi_array
    from eha_ros.recording.input_messages import apply_input
    from eha_ros.ros.node import EhaNode

    rclpy.init()
    node = EhaNode(autostart=False)
    fleet, stepper = node.fleet, node.stepper
    stepper.start(time.monotonic_ns(), fleet.steps)
    commands_topic = next(topic for topic, _ in node._takers if topic.topic == 'commands')
    message = bytes(encode_float64_multi_array([0.1]))
    payloads = node._encode(fleet.state_arrays, 0)
    flags, flag_steps = fleet.saturation_flags, node._flag_steps

    def tick():
        node._tick(stepper.step_time_ns(fleet.steps + 1))

    def count_flags():
        flag_steps.__iadd__(flags != 0)

    def publish():
        for send, data in zip(node._publish, payloads.values()):
            send(data)

    def command():
        result = apply_input(commands_topic, message, node.actuators.index, node._commands)
        node.watchdog.commanded(result.actuators, fleet.steps, fleet)

    parts = (('tick', tick), ('6 empty takes', node._take_inputs),
             ('fleet step', lambda: fleet.step(node._commands, node._loads)),
             ('saturation counts', count_flags),
             ('encoding', lambda: node._encode(fleet.state_arrays, 0)),
             (f'{len(payloads)} publishes', publish),
             ('a command message beyond its take', command))
    try:
        print('thread CPU per call [us], warm, rounds 1-3')
        figures = [[_per_call_us(function, ticks) for _, function in parts]
                   for _ in range(3)]
        for (name, _), row in zip(parts, zip(*figures)):
            print(f'{name:36}' + ''.join(f'{value:8.1f}' for value in row))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if options.json:
        fastest = [min(row) for row in zip(*figures)]
        tick_us = fastest[0]
        emit('tick_parts', [figure(
            'node timing', f'one-actuator tick, warm: {name}, thread CPU per call', us, 'us',
            baseline=None if name == 'tick' else 'the whole tick, warm',
            baseline_value=None if name == 'tick' else tick_us)
            for (name, _), us in zip(parts, fastest)],
            [('node timing', f'The warm tick and its parts: the fastest of 3 rounds of {ticks} '
              "calls each in a tight loop; between the 1 kHz node's sleeps a tick costs "
              'more (cold caches).')])
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
