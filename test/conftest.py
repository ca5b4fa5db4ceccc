"""Make the source tree and the shared test helpers importable; shared fixtures.

The tests mirror the package's layers (test/model, test/sim, test/recording, test/ros,
test/cli); the helpers they share (ros_helpers, mcap_readers, ...) stay in test/.
"""

import os
import subprocess
import sys
import tempfile

import pytest

TEST_DIR = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(TEST_DIR))
sys.path.insert(0, TEST_DIR)

# The tests start a few hundred Python processes (nodes, console scripts) that import the
# checkout's modules from source. They compile each module once into a bytecode cache
# outside the checkout (PYTHONDONTWRITEBYTECODE keeps .pyc files out of it) instead of at
# every start; Python recompiles an entry whose source changed.
os.environ.pop('PYTHONDONTWRITEBYTECODE', None)
os.environ.setdefault('PYTHONPYCACHEPREFIX',
                      os.path.join(tempfile.gettempdir(), 'eha_ros_test_pycache'))


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config):
    """Distribute a parallel session's tests by work stealing unless ``--dist`` says how.

    The tests' durations range from milliseconds to tens of seconds; with xdist's default
    (``load``, tests dealt out in batches) a worker can be left with a queue of long ones
    while the others are idle at the end. ``worksteal`` starts each worker on a contiguous
    share of the tests (a module's tests stay together, so its module-scoped fixtures are
    set up once) and moves queued tests to a worker that runs out.
    """
    if (getattr(config.option, 'numprocesses', None)
            and getattr(config.option, 'dist', None) == 'no'
            and not getattr(config.option, 'distload', False)):
        config.option.dist = 'worksteal'


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Compile the checkout's numba kernels into their cache before any test runs.

    Runs once per session, in the process that starts the xdist workers (or in the only
    one), before it starts them. Every node and console script a test starts loads the
    kernels from numba's cache; after an edit of a kernel's module the cache misses, and
    without this each of those processes, several at once, would compile the kernels for
    tens of seconds of CPU within a test's start-up timeout. A warm cache makes this a
    short run. A failure is reported and left to the tests that need the kernels.
    """
    if hasattr(session.config, 'workerinput'):  # an xdist worker: its controller did it
        return
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (os.path.dirname(TEST_DIR), os.environ.get('PYTHONPATH')) if p))
    warmed = subprocess.run([sys.executable, '-m', 'eha_ros.cli.warm'],
                            cwd=os.path.dirname(TEST_DIR), env=env, capture_output=True,
                            text=True, check=False)
    if warmed.returncode != 0:
        sys.stderr.write('eha_ros.cli.warm failed (%d): %s%s\n' % (
            warmed.returncode, warmed.stdout, warmed.stderr))


@pytest.fixture
def small_filesystem(tmp_path):
    """Return ``mount(size)``: a real tmpfs of ``size`` (e.g. '64k') that a test can fill.

    Needs root (CI and the developers' machines run as root); unmounted after the test.
    """
    points = []

    def mount(size='256k'):
        if os.geteuid() != 0:
            pytest.skip('mounting a tmpfs needs root')
        point = tmp_path / f'small_fs_{len(points)}'
        point.mkdir()
        mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs',
                                  str(point)], capture_output=True, text=True, check=False)
        if mounted.returncode != 0:
            pytest.skip('cannot mount a tmpfs here: ' + mounted.stderr.strip())
        points.append(point)
        return point

    yield mount
    for point in points:
        subprocess.run(['umount', '-l', str(point)], check=False)
