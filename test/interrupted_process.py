"""Press Ctrl-C on a program at work: start it, wait until it is working, send SIGINT."""

import os
import signal
import subprocess
import sys
import tempfile
import time

import eha_ros

# The eha_ros the tests imported (the source tree under test).
PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(eha_ros.__file__)))


def interrupt_when_working(module, args, working, env=None, cwd=None, timeout_s=120.0):
    """Run ``python -m MODULE ARGS``; SIGINT it once ``working(stdout, stderr)`` is true.

    ``working`` is called on the output so far until it holds (the test fails after
    ``timeout_s``, or if the program ends first). Return ``(status, stdout, stderr)``
    after the program exited.
    """
    env = dict(os.environ if env is None else env)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [PACKAGE_ROOT, env.get('PYTHONPATH')]))
    env['PYTHONUNBUFFERED'] = '1'
    with tempfile.TemporaryFile('w+') as out, tempfile.TemporaryFile('w+') as err:
        process = subprocess.Popen([sys.executable, '-m', module, *map(str, args)],
                                   stdout=out, stderr=err, env=env, cwd=cwd)

        def output():
            texts = []
            for stream in (out, err):
                stream.seek(0)
                texts.append(stream.read())
            return texts
        try:
            deadline = time.monotonic() + timeout_s
            while not working(*output()):
                assert process.poll() is None, f'ended before working: {output()}'
                assert time.monotonic() < deadline, f'not working after {timeout_s} s'
                time.sleep(0.02)
            process.send_signal(signal.SIGINT)
            status = process.wait(60.0)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        return (status, *output())


def assert_interrupted(status, stderr, prog):
    """Check the rule of every program: exit 2, one line ``PROG: error: interrupted``."""
    assert status == 2, stderr
    assert 'Traceback' not in stderr, stderr
    assert f'{prog}: error: interrupted' in stderr.splitlines(), stderr
