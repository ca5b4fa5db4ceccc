"""Run ``eha_sim`` as a user does: a separate process, on the eha_ros this test imported."""

import os
import subprocess
import sys

import eha_ros

# The same eha_ros the tests imported (installed or source tree).
PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(eha_ros.__file__)))


def eha_sim(*args, cwd, timeout_s=300):
    """Run ``eha_sim ARGS`` in ``cwd``; return the completed process (text output)."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [PACKAGE_ROOT, env.get('PYTHONPATH')]))
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.sim', *map(str, args)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout_s)
