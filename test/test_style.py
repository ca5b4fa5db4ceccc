"""The ROS 2 Python linters' rules (ament_flake8 configuration, with pep257 docstrings)."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_flake8_with_the_ament_configuration():
    # setup.cfg holds ament_flake8's settings: max line 99, single quotes, google import
    # order, pep257 docstrings through flake8-docstrings.
    result = subprocess.run(
        [sys.executable, '-m', 'flake8', 'eha_ros', 'test', 'bench', 'setup.py'],
        cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_model_sim_recording_and_health_layers_never_import_rclpy():
    # Import every module of those layers in a fresh interpreter: rclpy must not be loaded,
    # directly or through anything they import.
    modules = sorted(
        f'eha_ros.{layer}.{name[:-3]}' for layer in ('model', 'sim', 'recording', 'health')
        for name in os.listdir(os.path.join(ROOT, 'eha_ros', layer)) if name.endswith('.py'))
    code = ('import importlib, sys\n'
            f'for name in {modules!r}:\n'
            '    importlib.import_module(name)\n'
            '    assert "rclpy" not in sys.modules, name\n')
    result = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout + result.stderr
