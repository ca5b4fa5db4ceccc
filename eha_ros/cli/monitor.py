"""``eha_monitor``: live health monitoring of a running actuator, until SIGINT or SIGTERM.

Usage::

    eha_monitor [--node /NAMESPACE/NAME] [--actuator NAME ...] [--params FILE]
                [--rate HZ] [-p THRESHOLD=VALUE ...] [--no-estimate] [--status-rate HZ]

It follows the node's ``joint_commands``, ``joint_loads`` and ``joint_states`` (an
``eha_node``'s, or a real actuator's with the same messages), runs the first-order model
beside each actuator as its digital twin, and publishes on ``/diagnostics`` and
``eha_monitor/health`` the residual, the estimates of friction, leakage and valve bias,
and the jam, runaway or oscillatory failure it detects (``eha_ros.ros.monitor_node``;
docs/prognostics.md, "Monitoring a live actuator"). The twins' parameters are
``--params`` (the node's ROS params file, the same per-actuator rule as ``eha_node``) or
the reversible preset; the actuators monitored are ``--actuator`` (default: the params
file's ``actuators``, else ``joint_name``, else ``eha``). Bad arguments, an unknown
threshold or actuator, or a params file that does not parse print one line
``eha_monitor: error: ...`` and exit with status 2.
"""

import sys
from typing import Dict, Optional, Sequence, Tuple

from .arguments import bounded_number, print_error, UsageError
from .stop_signals import StopRequest

__all__ = ['build_parser', 'main', 'monitor_setup']

PROG = 'eha_monitor'


def _threshold(text: str) -> Tuple[str, str]:
    """Split ``NAME=VALUE`` (checked against the thresholds later)."""
    import argparse
    name, sep, value = text.partition('=')
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f'{text!r}: expected THRESHOLD=VALUE')
    return name.strip(), value.strip()


def build_parser():
    """Return the argument parser of ``eha_monitor``."""
    from .arguments import ArgumentParser
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    parser.add_argument('--node', default='/eha', metavar='/NAMESPACE/NAME',
                        help='the monitored node: its namespace holds the topics followed '
                             '(default /eha)')
    parser.add_argument('--actuator', action='append', default=[], metavar='NAME',
                        help='a joint to monitor, by its name in joint_states (repeat for '
                             "several; default: the params file's actuators, or eha)")
    parser.add_argument('--params', metavar='FILE',
                        help="the node's ROS params file: the twins' parameters, the "
                             'actuators and the rate (default: the reversible preset)')
    parser.add_argument('--rate', type=bounded_number('Hz', above=0.0), metavar='HZ',
                        help="the actuators' model rate (default: the params file's "
                             'rate, or 1000)')
    parser.add_argument('-p', dest='thresholds', action='append', default=[],
                        type=_threshold, metavar='THRESHOLD=VALUE',
                        help='a threshold of the detectors or the levels (SI units; '
                             'docs/prognostics.md lists them)')
    parser.add_argument('--no-estimate', action='store_true',
                        help='no estimates of the degradations (one twin per actuator, '
                             'a fraction of the cost)')
    parser.add_argument('--status-rate', type=bounded_number('Hz', above=0.0), default=10.0,
                        metavar='HZ', help='how often the status is published (default 10)')
    return parser


def monitor_setup(options) -> dict:
    """Return the ``MonitorNode`` keyword arguments ``options`` ask for.

    :raises UsageError: an unknown threshold or actuator, a bad value, a params file that
        is not found or does not parse.
    """
    from ..health.monitor import MonitorThresholds, ThresholdError
    from ..model.actuators import Actuators
    from ..model.parameters import ParameterError
    from ..sim.scenario import read_params_file, ScenarioError
    values: Dict[str, object] = {}
    if options.params:
        try:
            _, values = read_params_file(options.params)
        except ScenarioError as error:
            raise UsageError(f'--params: {error}') from None
    listed = values.get('actuators') or [values.get('joint_name', 'eha')]
    try:
        actuators = Actuators([str(name) for name in listed])
        sets = actuators.parameter_sets(actuators.parameter_values(values))
    except (ParameterError, ValueError, TypeError) as error:
        raise UsageError(f'--params: {error}') from None
    chosen = list(dict.fromkeys(options.actuator)) or list(actuators.names)
    params = {}
    for name in chosen:
        if name in actuators.index:
            params[name] = sets[actuators.index[name]]
        elif not options.params:
            params[name] = sets[0]
        else:
            raise UsageError(f'--actuator {name}: not an actuator of {options.params} '
                             f'({", ".join(actuators.names)})')
    changes = {}
    for name, text in options.thresholds:
        try:
            changes[name] = float(text)
        except ValueError:
            raise UsageError(f'-p {name}: {text!r} is not a number') from None
    try:
        thresholds = MonitorThresholds().replace(**changes)
    except ThresholdError as error:
        raise UsageError(f'-p {error}') from None
    rate = options.rate if options.rate is not None else values.get('rate', 1000.0)
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        raise UsageError(f'--params: rate {rate!r} is not a number') from None
    return {'node': options.node, 'params': params, 'rate_hz': rate,
            'thresholds': thresholds, 'estimate': not options.no_estimate,
            'status_rate_hz': options.status_rate}


def main(args: Optional[Sequence[str]] = None) -> int:
    """Monitor until SIGINT or SIGTERM; return 0, or 2 for a bad start-up."""
    from .arguments import run_program
    return run_program(PROG, _main, args)


def _main(args):
    from ..model.parameters import ParameterError
    try:
        options = build_parser().parse_args(args)
        setup = monitor_setup(options)
        from ..ros.monitor_node import MonitorNode
        node = MonitorNode(**setup)
    except (UsageError, ParameterError, ValueError) as error:
        print_error(PROG, error)
        return 2
    stop = StopRequest()
    print(f'{PROG}: monitoring {", ".join(node.names)} of {options.node}', flush=True)
    try:
        while not stop.requested:
            node.spin_once(0.05)
    finally:
        node.close()
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
