"""The rules every program shares: bounded numbers, and one exit path for errors and Ctrl-C."""

import argparse
import re
import signal

from eha_ros.cli.arguments import (bounded_number, EXIT_ERROR, EXIT_NO, EXIT_OK, run_program,
                                   UsageError)
import pytest


def test_a_bounded_number_names_its_bound():
    parse = bounded_number('s', above=0.0, at_most=1.0)
    assert parse('0.5') == 0.5 and parse('1') == 1.0
    for text, message in (('0', "must be > 0 s (got '0')"), ('-1', 'must be > 0 s'),
                          ('1.5', "must be <= 1 s (got '1.5')"), ('nan', 'not finite'),
                          ('inf', 'not finite'), ('x', 'not a number')):
        with pytest.raises(argparse.ArgumentTypeError, match=re.escape(message)):
            parse(text)
    with pytest.raises(argparse.ArgumentTypeError, match='must be >= 2 Hz'):
        bounded_number('Hz', at_least=2.0)('1.9')
    assert bounded_number('Hz', at_least=2.0)('2') == 2.0


def test_run_program_maps_errors_and_ctrl_c_to_2_and_one_line(capsys):
    def fails(error):
        def run(argv):
            raise error
        return run
    assert run_program('prog', lambda argv: EXIT_NO, []) == EXIT_NO
    assert run_program('prog', lambda argv: EXIT_OK, []) == EXIT_OK
    assert capsys.readouterr().err == ''
    cases = ((UsageError('bad\n  option'), 'prog: error: bad option\n'),
             (KeyboardInterrupt(), 'prog: error: interrupted\n'),
             (OSError('disk full'), 'prog: error: disk full\n'))
    for error, line in cases:
        assert run_program('prog', fails(error), [], (OSError,)) == EXIT_ERROR
        assert capsys.readouterr().err == line
    with pytest.raises(ValueError):  # not one of the program's input errors: a bug
        run_program('prog', fails(ValueError('bug')), [], (OSError,))


def test_whatever_a_sigint_turns_into_is_the_interruption(capsys):
    before = signal.getsignal(signal.SIGINT)

    def run(argv):
        try:
            signal.raise_signal(signal.SIGINT)  # KeyboardInterrupt here, in a C call...
        except KeyboardInterrupt:
            # ... which the library turns into its own error (rclpy's bindings do).
            raise RuntimeError('Unable to convert call argument') from None
        return EXIT_OK
    assert run_program('prog', run, []) == EXIT_ERROR
    assert capsys.readouterr().err == 'prog: error: interrupted\n'
    assert signal.getsignal(signal.SIGINT) is before  # restored
    # Without a SIGINT the same error is a bug: it goes on up.

    def bug(argv):
        raise RuntimeError('bug')
    with pytest.raises(RuntimeError, match='bug'):
        run_program('prog', bug, [])
