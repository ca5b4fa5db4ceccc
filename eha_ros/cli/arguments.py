"""What the command-line programs share: the exit codes, one usage error, argument parsers.

Every program but ``eha_replay`` and ``eha_node`` runs its work through ``run_program``:
a ``UsageError`` (bad option, bad input file, start-up failure) prints one line and
exits ``EXIT_ERROR``, and so does Ctrl-C (``interrupted``), never with a traceback. The
table of what each program's codes mean is docs/cli.md, "Exit codes".
"""

import argparse
import math
import os
import signal
import sys
import threading
from typing import Callable, NoReturn, Optional, Sequence, Tuple, Type, Union

from ..model.parameters import PARAMETER_INFO

__all__ = ['actuator_parameter_argument', 'ArgumentParser', 'bounded_number',
           'default_domain_id', 'domain_id_argument', 'EXIT_ERROR', 'EXIT_NO', 'EXIT_OK',
           'interrupted', 'MAX_DOMAIN_ID', 'number_argument', 'parameter_argument',
           'print_error', 'run_program', 'UsageError', 'wants_help']

# The exit codes: success; the program ran and its answer is no (a spec failed, a run
# not reproduced, a node refused); a usage error, bad input file, start-up error or
# interruption.
EXIT_OK, EXIT_NO, EXIT_ERROR = 0, 1, 2


class UsageError(Exception):
    """A bad command line or input file; the message says what is wrong."""


class ArgumentParser(argparse.ArgumentParser):
    """An argument parser that raises ``UsageError`` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        """Raise ``UsageError`` with ``message`` instead of printing usage and exiting."""
        raise UsageError(message)


def number_argument(text: str) -> float:
    """Parse a finite float for argparse."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not finite')
    return value


def bounded_number(unit: str = '', above: Optional[float] = None,
                   at_least: Optional[float] = None,
                   at_most: Optional[float] = None) -> Callable[[str], float]:
    """Return an argparse type: a finite float ``> above``, ``>= at_least``, ``<= at_most``.

    The message of a value out of range names the bound (``must be > 0 s (got '0')``).
    """
    unit = f' {unit}' if unit else ''

    def parse(text: str) -> float:
        value = number_argument(text)
        for bound, holds, relation in ((above, lambda b: value > b, '>'),
                                       (at_least, lambda b: value >= b, '>='),
                                       (at_most, lambda b: value <= b, '<=')):
            if bound is not None and not holds(bound):
                raise argparse.ArgumentTypeError(
                    f'must be {relation} {bound:g}{unit} (got {text!r})')
        return value
    return parse


def parameter_argument(text: str) -> Tuple[str, float]:
    """Parse ``NAME=VALUE`` (VALUE SI, or with ``deg`` for an angle) to ``(name, value)``."""
    name, sep, value_text = text.partition('=')
    name, value_text = name.strip(), value_text.strip()
    if not sep or not name:
        raise argparse.ArgumentTypeError(f'{text!r}: expected NAME=VALUE')
    if name not in PARAMETER_INFO:
        raise argparse.ArgumentTypeError(
            f'{name!r} is not a parameter; parameters are {", ".join(PARAMETER_INFO)}')
    scale = 1.0
    if value_text.endswith('deg'):
        if PARAMETER_INFO[name][1] != 'rad':
            raise argparse.ArgumentTypeError(f'{name}: only an angle [rad] may carry deg')
        value_text, scale = value_text[:-3], math.pi / 180.0
    return name, number_argument(value_text) * scale


def actuator_parameter_argument(text: str) -> Tuple[str, float]:
    """Parse ``NAME=VALUE`` as ``parameter_argument``, ``NAME`` maybe ``<actuator>.<name>``.

    For a run of several actuators; whether the actuator exists is the run's to say.
    """
    name, sep, value_text = text.partition('=')
    actuator, dot, physical = name.strip().rpartition('.')
    if not dot:
        return parameter_argument(text)
    if not actuator:
        raise argparse.ArgumentTypeError(f'{text!r}: expected [ACTUATOR.]NAME=VALUE')
    physical, value = parameter_argument(physical + sep + value_text)
    return f'{actuator}.{physical}', value


# The ROS domain ids a DDS participant can take (its UDP ports stay below 65536).
MAX_DOMAIN_ID = 232


def domain_id_argument(text: str) -> int:
    """Parse a ROS domain id in [0, ``MAX_DOMAIN_ID``] for argparse."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise argparse.ArgumentTypeError(f'must be in [0, {MAX_DOMAIN_ID}] (got {text!r})')
    return value


def default_domain_id() -> int:
    """Return the private ROS domain a program takes by default: 101 to 200, by its pid."""
    return os.getpid() % 100 + 101


def wants_help(args: Sequence[str]) -> bool:
    """Return whether ``-h`` or ``--help`` stands in ``args[1:]`` before any ``--ros-args``.

    A ROS program answers it before loading rclpy.
    """
    for word in args[1:]:
        if word == '--ros-args':
            return False
        if word in ('-h', '--help'):
            return True
    return False


def print_error(prog: str, error: Union[str, BaseException]) -> None:
    """Print ``error`` as one line ``PROG: error: ...`` on stderr."""
    print(f'{prog}: error: ' + ' '.join(str(error).split()), file=sys.stderr)


def interrupted(prog: str) -> int:
    """Print ``PROG: error: interrupted`` on stderr; return ``EXIT_ERROR``."""
    print_error(prog, 'interrupted')
    return EXIT_ERROR


def run_program(prog: str, run: Callable[[Optional[Sequence[str]]], int],
                argv: Optional[Sequence[str]] = None,
                errors: Tuple[Type[BaseException], ...] = ()) -> int:
    """Return ``run(argv)``, or ``EXIT_ERROR`` after one line on stderr if it fails.

    ``UsageError`` and the program's own input errors ``errors`` print their message;
    Ctrl-C (``KeyboardInterrupt``) prints ``interrupted``. A SIGINT raises the
    ``KeyboardInterrupt`` wherever the program is, inside a library's C call too, which
    may turn it into an error of its own (rclpy's bindings raise ``RuntimeError``
    converting a message): whatever ends ``run`` once SIGINT arrived is the interruption.
    The ``with`` blocks and ``finally`` clauses of ``run`` have closed its files by then.
    """
    received = []

    def on_sigint(signum, frame):
        received.append(signum)
        raise KeyboardInterrupt
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if main_thread else None
    try:
        return run(argv)
    except KeyboardInterrupt:
        return interrupted(prog)
    except (UsageError, *errors) as error:
        if received:
            return interrupted(prog)
        print_error(prog, error)
        return EXIT_ERROR
    except Exception:
        if received:
            return interrupted(prog)
        raise
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)
