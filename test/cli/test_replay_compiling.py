"""eha_replay says when its timing includes compiling the kernels (no numba cache yet)."""

import os
import subprocess
import sys

from ros_helpers import node_env, REPO

NOTICE = 'kernel(s) compiled first (numba had no cache of them)'


def run(*args, env):
    done = subprocess.run([sys.executable, '-m', *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_a_replay_that_compiles_says_so_and_one_from_the_cache_does_not(tmp_path):
    env = dict(node_env(), NUMBA_CACHE_DIR=str(tmp_path / 'cache'))
    path = str(tmp_path / 'run.mcap')
    run('eha_ros.cli.sim', '--duration', '0.2', '--mcap', path, env=env)
    first = run('eha_ros.cli.replay', path, env=env)
    assert NOTICE in first and 'the run is reproduced' in first
    second = run('eha_ros.cli.replay', path, env=env)
    assert NOTICE not in second and 'the run is reproduced' in second
    assert os.listdir(tmp_path / 'cache')
