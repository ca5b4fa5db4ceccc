"""``eha_live``: watch a running node in the Foxglove app, live, over its WebSocket protocol.

Usage::

    eha_live [--node /NAMESPACE/NAME] [--port 8765] [--host 127.0.0.1] [--domain-id N]
             [--max-rate HZ] [--timeout S]

It starts a Foxglove WebSocket server (foxglove-sdk, the ``live`` extra), asks the node
for its actuators, advertises the node's output topics, ``/diagnostics`` and its input
topics (``eha_ros.recording.live_topics``), prints the ``ws://`` address to open in
Foxglove, and passes each watched topic's messages on as raw CDR
(``eha_ros.ros.live_view_node``) until Ctrl-C or SIGTERM, which exit 0. A port in use,
foxglove-sdk missing, bad arguments or a node that does not answer within ``--timeout``
print one line ``eha_live: error: ...`` and exit 2. docs/live_view.md.
"""

import os
import sys
from typing import Optional, Sequence

from .arguments import (ArgumentParser, bounded_number, domain_id_argument, EXIT_OK,
                        MAX_DOMAIN_ID, run_program, UsageError)
from .stop_signals import StopRequest

__all__ = ['build_parser', 'main']

PROG = 'eha_live'
# What a Foxglove plot of a 1 kHz node gets per topic by default [Hz].
DEFAULT_MAX_RATE_HZ = 100.0


def _port(text: str) -> int:
    """Parse a TCP port in [0, 65535] (0: any free port) for argparse."""
    import argparse
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f'must be in [0, 65535] (got {text!r})')
    return value


def build_parser() -> ArgumentParser:
    """Return the argument parser of ``eha_live``."""
    parser = ArgumentParser(
        prog=PROG, description=__doc__.split('\n')[0],
        epilog='Exit status: 0 stopped by Ctrl-C or SIGTERM; 2 bad usage, the port not '
               'available, foxglove-sdk not installed, or no such node within --timeout.')
    parser.add_argument('--node', default='/eha', metavar='/NAMESPACE/NAME',
                        help='the emulator node, fully qualified (default /eha); its topics '
                             "are resolved in the node's namespace")
    parser.add_argument('--port', type=_port, default=8765,
                        help="the WebSocket port (default 8765, Foxglove's; 0: any free "
                             'port, printed)')
    parser.add_argument('--host', default='127.0.0.1',
                        help='the address to listen on (default 127.0.0.1: this machine '
                             'only; 0.0.0.0: every interface)')
    parser.add_argument('--domain-id', type=domain_id_argument, default=None,
                        help='the ROS domain of the node, in [0, %d] (default: '
                             'ROS_DOMAIN_ID)' % MAX_DOMAIN_ID)
    parser.add_argument('--max-rate', type=bounded_number('Hz', at_least=0.0),
                        default=DEFAULT_MAX_RATE_HZ, metavar='HZ',
                        help='at most this many messages a second per topic go to the app '
                             f'(default {DEFAULT_MAX_RATE_HZ:g}; 0: every message)')
    parser.add_argument('--timeout', type=bounded_number('s', above=0.0), default=30.0,
                        metavar='S',
                        help='seconds to wait for the node to answer (default 30)')
    return parser


def _main(args: Optional[Sequence[str]]) -> int:
    options = build_parser().parse_args(args)
    if options.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(options.domain_id)
    from ..recording.live_server import LiveServer, LiveServerError
    try:
        server = LiveServer(options.host, options.port, name=f'{PROG} {options.node}')
    except LiveServerError as error:
        raise UsageError(str(error)) from None
    try:
        return _serve(options, server)
    finally:
        server.close()


def _serve(options, server) -> int:
    from ..recording.ros_types import MessageDefinitionNotFoundError
    from ..ros.live_view_node import LiveViewNode, node_topics
    from ..ros.node_client import NodeNotFound
    try:
        topics = node_topics(options.node, options.timeout)
    except (NodeNotFound, MessageDefinitionNotFoundError) as error:
        raise UsageError(str(error)) from None
    stop = StopRequest()
    live = LiveViewNode(server, topics, options.max_rate)
    try:
        print(f'{PROG}: serving {len(topics)} topics of {options.node} on {server.url}',
              flush=True)
        print(f'{PROG}: in Foxglove: Open connection, Foxglove WebSocket, {server.url}; '
              'layout config/foxglove/eha_live.json', flush=True)
        live.serve(stop)
        server.close()
        print(f'{PROG}: passed {sum(live.sent)} of {sum(live.received)} messages received',
              flush=True)
    finally:
        live.close()
    return EXIT_OK


def main(args: Optional[Sequence[str]] = None) -> int:
    """Serve until Ctrl-C or SIGTERM: 0; a start-up error: 2 after one line on stderr."""
    return run_program(PROG, _main, args)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
