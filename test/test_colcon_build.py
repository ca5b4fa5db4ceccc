"""The package builds in a ROS 2 workspace with colcon, laid out as ``ros2 run`` expects."""

import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPTS = ('eha_sim', 'eha_node', 'eha_scenario', 'eha_demo', 'eha_replay', 'eha_characterize')


def test_colcon_build_installs_executables_config_and_ament_marker(tmp_path):
    source = tmp_path / 'src'
    source.mkdir()
    os.symlink(ROOT, source / 'eha_ros')
    env = dict(os.environ)
    bin_dir = os.path.dirname(sys.executable)
    env['PATH'] = bin_dir + os.pathsep + env.get('PATH', '')
    colcon = shutil.which('colcon', path=env['PATH'])
    assert colcon, 'colcon is missing: it is in requirements.txt, run make test'
    result = subprocess.run(
        [colcon, 'build', '--base-paths', str(source), '--build-base', str(tmp_path / 'build'),
         '--install-base', str(tmp_path / 'install'), '--event-handlers', 'console_direct-'],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    prefix = tmp_path / 'install' / 'eha_ros'
    for script in SCRIPTS:
        assert os.access(prefix / 'lib' / 'eha_ros' / script, os.X_OK), script
    share = prefix / 'share' / 'eha_ros'
    assert (share / 'package.xml').is_file()
    assert (share / 'config' / 'eha.yaml').is_file()
    assert (share / 'config' / 'scenarios' / 'paper_fig4.yaml').is_file()
    assert (share / 'config' / 'acceptance' / 'default.yaml').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'eha_ros').is_file()
