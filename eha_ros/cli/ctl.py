"""``eha_ctl``: set a parameter or a fault, send a command or a load, watch a topic.

What a rig engineer does by hand on a running ``eha_node``, through its standard
parameter services and topics (``eha_ros.ros.node_client``), without the ``ros2`` command
line. Usage and examples: docs/node.md ("Controlling a running node") and docs/cli.md.
"""

import difflib
import sys
from typing import List, Optional, Sequence

from .arguments import (ArgumentParser, bounded_number, EXIT_NO, EXIT_OK, interrupted,
                        run_program, UsageError as _Usage)

__all__ = ['build_parser', 'main']

PROG = 'eha_ctl'
_DIAGNOSTIC_LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}


def build_parser() -> ArgumentParser:
    """Return the argument parser of ``eha_ctl``."""
    parser = ArgumentParser(
        prog=PROG, description=__doc__.split('\n')[0],
        epilog='Exit status: 0 done; 1 the node refused a parameter or fault (the reason is '
               'printed), or get named no parameter of it; 2 bad usage, no such node or '
               'subscriber within --timeout, or Ctrl-C.')
    parser.add_argument('--node', default='/eha', metavar='/NAMESPACE/NAME',
                        help='the node, fully qualified (default /eha); its topics are '
                             "resolved in the node's namespace")
    parser.add_argument('--timeout', type=bounded_number('s', above=0.0), default=30.0,
                        metavar='S',
                        help='seconds to wait for the node to answer, its start-up included '
                             '(default 30)')
    commands = parser.add_subparsers(dest='what', required=True, metavar='COMMAND')
    sub = commands.add_parser('set', help='set parameters, in the order given',
                              description='Set parameters of the node, in the order given '
                              '(e.g. static_friction_nm=2.0, rudder.kp_a_per_rad=0.06).')
    sub.add_argument('values', nargs='+', metavar='NAME=VALUE',
                     help='VALUE is read as YAML: 2.0, true, hold, [a, b]')
    sub = commands.add_parser('get', help='print parameters')
    sub.add_argument('names', nargs='+', metavar='NAME')
    sub = commands.add_parser(
        'fault', help='inject or clear faults of one actuator',
        description='Set fault fields (docs/faults.md) of one actuator, in the order given: '
                    'fault.FIELD on a node of one actuator, ACTUATOR.fault.FIELD on a node '
                    'of several. Set ramp_s before a magnitude to ramp it.')
    sub.add_argument('fields', nargs='+', metavar='[ACTUATOR] FIELD=VALUE',
                     help='e.g. left_aileron jam=true; friction_factor=3.0')
    for name, field, unit in (('command', 'position', 'rad, or with a deg suffix'),
                              ('load', 'effort', 'N*m, positive resists positive rotation')):
        sub = commands.add_parser(
            name, help=f'send one {name} (joint_{name}s) to actuators',
            description=f'Publish one sensor_msgs/JointState on joint_{name}s with the '
                        f'{field} of each actuator named. A node of one actuator takes a '
                        'bare VALUE.')
        sub.add_argument('values', nargs='+', metavar='[ACTUATOR=]VALUE', help=unit)
    sub = commands.add_parser('watch', help='print the messages of an output topic',
                              description='Print each message of a topic of the node, one '
                              'line per message (joint_states, actuator_states, '
                              '/diagnostics, or any topic the graph knows).')
    sub.add_argument('topic', metavar='TOPIC')
    sub.add_argument('--count', type=int, default=0, metavar='N',
                     help='stop after N >= 0 messages (default 0: until Ctrl-C, which '
                          'exits 2)')
    return parser


def _split(text: str):
    name, sep, value = text.partition('=')
    if not sep or not name:
        raise _Usage(f'{text!r}: expected NAME=VALUE')
    return name, value


def _yaml_value(name: str, text: str):
    import yaml
    try:
        return yaml.safe_load(text) if text else ''
    except yaml.YAMLError:
        raise _Usage(f'{name}: cannot read {text!r} as a value') from None


def _number(text: str, what: str, degrees: bool) -> float:
    from ..sim.profiles import parse_number, ProfileError
    try:
        return parse_number(text, what, degrees)
    except ProfileError as error:
        raise _Usage(str(error)) from None


def _actuator(name: str, actuators: List[str], node: str) -> str:
    if name in actuators:
        return name
    close = difflib.get_close_matches(name, actuators, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ''
    raise _Usage(f'{name!r} is not an actuator of {node}{hint}; its actuators: '
                 + ', '.join(actuators))


def _fault_parameters(fields: Sequence[str], actuators: List[str], node: str):
    """Return ``[(parameter name, value)]`` of ``fault [ACTUATOR] FIELD=VALUE ...``."""
    actuator = None
    if '=' not in fields[0]:
        actuator, fields = _actuator(fields[0], actuators, node), fields[1:]
    if not fields:
        raise _Usage('fault: give at least one FIELD=VALUE')
    if actuator is None and len(actuators) > 1:
        raise _Usage(f'fault: {node} has several actuators; name one first (one of '
                     + ', '.join(actuators) + ')')
    prefix = f'{actuator}.fault.' if len(actuators) > 1 else 'fault.'
    return [(prefix + name, _yaml_value(name, value)) for name, value in map(_split, fields)]


def _joint_state(values: Sequence[str], actuators: List[str], node: str, field: str):
    from sensor_msgs.msg import JointState
    message = JointState()
    numbers = []
    for text in values:
        name, sep, value = text.rpartition('=')
        if not sep:
            if len(actuators) > 1:
                raise _Usage(f'{text!r}: {node} has several actuators; give ACTUATOR=VALUE')
            name = actuators[0]
        message.name.append(_actuator(name, actuators, node))
        numbers.append(_number(value, name, field == 'position'))
    setattr(message, field, numbers)
    return message


def _print_message(message) -> None:
    if hasattr(message, 'status'):  # a DiagnosticArray
        for status in message.status:
            level = _DIAGNOSTIC_LEVELS.get(status.level[0] if isinstance(status.level, bytes)
                                           else status.level, '?')
            print(f'{level:5} {status.name}: {status.message}')
        return
    if hasattr(message, 'name') and hasattr(message, 'position'):  # a JointState
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        fields = [(n, message.position[i] if i < len(message.position) else None,
                   message.velocity[i] if i < len(message.velocity) else None,
                   message.effort[i] if i < len(message.effort) else None)
                  for i, n in enumerate(message.name)]
        parts = []
        for name, position, velocity, effort in fields:
            values = [f'{v:.6g}' for v in (position, velocity, effort) if v is not None]
            parts.append(f'{name}={"/".join(values)}')
        print(f't={stamp:.3f} ' + ' '.join(parts))
        return
    print(message)


def _run(options) -> int:
    from ..ros.node_client import NodeClient
    client = NodeClient(options.node, options.timeout)
    try:
        if options.what == 'get':
            values = client.get_parameters(options.names)
            for name, value in values.items():
                print(f'{name}: ' + (f'not a parameter of {options.node}' if value is None
                                     else repr(value)))
            return EXIT_OK if all(value is not None for value in values.values()) else EXIT_NO
        if options.what in ('set', 'fault'):
            if options.what == 'set':
                values = [(name, _yaml_value(name, text))
                          for name, text in map(_split, options.values)]
            else:
                values = _fault_parameters(options.fields, client.actuators(), options.node)
            status = EXIT_OK
            for name, successful, reason in client.set_parameters(values):
                print(f'{name}: ' + ('set' if successful else f'REFUSED: {reason}'))
                status = status or (EXIT_OK if successful else EXIT_NO)
            return status
        if options.what in ('command', 'load'):
            field = 'position' if options.what == 'command' else 'effort'
            message = _joint_state(options.values, client.actuators(), options.node, field)
            client.send(f'joint_{options.what}s', message)
            print(f'sent joint_{options.what}s: ' + ', '.join(
                f'{n}={v:.6g}' for n, v in zip(message.name, getattr(message, field))))
            return EXIT_OK
        left = [options.count]

        def handle(message):
            _print_message(message)
            sys.stdout.flush()
            left[0] -= 1
            return left[0] != 0
        client.watch(options.topic, handle)
        return EXIT_OK
    finally:
        client.close()


def _main(args: Optional[Sequence[str]]) -> int:
    options = build_parser().parse_args(args)
    if options.what == 'watch' and options.count < 0:
        raise _Usage(f'--count must be >= 0 (got {options.count})')
    from rclpy.executors import ExternalShutdownException
    from ..ros.node_client import NodeNotFound
    try:
        return _run(options)
    except NodeNotFound as error:
        raise _Usage(str(error)) from None
    except ExternalShutdownException:  # rclpy's SIGINT/SIGTERM handlers shut it down
        return interrupted(PROG)


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run ``eha_ctl``; return its exit status (0 done, 1 refused, 2 usage, no node, Ctrl-C)."""
    return run_program(PROG, _main, args)


if __name__ == '__main__':
    sys.exit(main())
