"""What the command-line programs share: one usage-error type and argument parsers."""

import argparse
import math
import sys
from typing import NoReturn, Tuple, Union

from ..model.parameters import PARAMETER_INFO

__all__ = ['actuator_parameter_argument', 'ArgumentParser', 'number_argument',
           'parameter_argument', 'print_error', 'UsageError']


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


def print_error(prog: str, error: Union[str, BaseException]) -> None:
    """Print ``error`` as one line ``PROG: error: ...`` on stderr."""
    print(f'{prog}: error: ' + ' '.join(str(error).split()), file=sys.stderr)
