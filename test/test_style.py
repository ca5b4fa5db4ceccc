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


def test_physics_modules_never_import_rclpy():
    ros_layers = ('node', 'ros_', 'record', 'replay', 'scenario_node', 'demo', 'diagnostics')
    for name in sorted(os.listdir(os.path.join(ROOT, 'eha_ros'))):
        if not name.endswith('.py') or name.startswith(ros_layers):
            continue
        with open(os.path.join(ROOT, 'eha_ros', name), encoding='utf-8') as source:
            text = source.read()
        assert 'import rclpy' not in text and 'from rclpy' not in text, name
