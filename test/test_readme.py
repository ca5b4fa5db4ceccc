"""Every shell example of the README runs as written, with what ``make`` installs.

Each ```sh block runs as one bash script (``set -euo pipefail``) in a fresh directory
holding the repository's ``config/``, in this test session's private ROS domain, with the
venv's console scripts first on PATH (what the README's ``export`` line sets). Lines
that call ``make`` are the suite's own set-up and are not run again here: ``make test``
has run ``make install`` before this test and runs this test itself, and ``make demo``
is ``eha_demo``, run end to end by test/cli/test_demo.py.
"""

import os
import re
import subprocess
import sys

import pytest
from ros_helpers import node_env, REPO

README = os.path.join(REPO, 'README.md')
BLOCK = re.compile(r'^```sh\n(.*?)^```', re.M | re.S)


def shell_blocks():
    """Return the README's shell blocks, each as its list of lines."""
    with open(README, encoding='utf-8') as stream:
        return [match.group(1).splitlines() for match in BLOCK.finditer(stream.read())]


def runnable(lines):
    """Return the block without its ``make`` lines (the suite's own set-up)."""
    return [line for line in lines if not re.match(r'\s*make\s', line)]


BLOCKS = [lines for lines in shell_blocks() if any(line.strip() for line in runnable(lines))]


def test_the_readme_has_its_examples_and_every_make_line_is_a_target_of_the_makefile():
    assert len(BLOCKS) >= 5
    with open(os.path.join(REPO, 'Makefile'), encoding='utf-8') as stream:
        targets = set(re.findall(r'^([\w.-]+):', stream.read(), re.M))
    for lines in shell_blocks():
        for line in lines:
            match = re.match(r'\s*make\s+([\w-]+)', line)
            if match:
                assert match.group(1) in targets, line


@pytest.mark.parametrize('lines', BLOCKS, ids=[b[0].split('#')[0].strip()[:40] for b in BLOCKS])
def test_the_example_runs(lines, tmp_path):
    os.symlink(os.path.join(REPO, 'config'), tmp_path / 'config')
    env = node_env()
    env.pop('PYTHONPATH')  # the installed package, as a user runs it
    venv = os.path.dirname(sys.executable)
    env['PATH'] = venv + os.pathsep + env['PATH']
    env['AMENT_PREFIX_PATH'] = os.path.dirname(venv)
    # A node left in the background by a failing line is stopped when the script exits.
    script = '\n'.join(['set -euo pipefail',
                        "trap 'kill $(jobs -p) 2>/dev/null || true; wait' EXIT",
                        *runnable(lines)])
    with open(tmp_path / 'output', 'w+') as output:
        status = subprocess.run(['bash', '-c', script], cwd=tmp_path, env=env,
                                stdout=output, stderr=subprocess.STDOUT,
                                timeout=100).returncode
        output.seek(0)
        assert status == 0, f'{script}\n--- output\n{output.read()}'
