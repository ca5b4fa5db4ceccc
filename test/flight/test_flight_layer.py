"""The flight layer runs without ROS: no module of it loads rclpy, nor jsbsim on import."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_the_flight_layer_never_imports_rclpy_and_imports_jsbsim_only_to_fly():
    # Every module in a fresh interpreter: rclpy must not be loaded, directly or through
    # what they import; jsbsim only once an aircraft is made.
    folder = os.path.join(ROOT, 'eha_ros', 'flight')
    modules = sorted(f'eha_ros.flight.{name[:-3]}' for name in os.listdir(folder)
                     if name.endswith('.py'))
    code = ('import importlib, sys\n'
            f'for name in {modules!r}:\n'
            '    importlib.import_module(name)\n'
            '    assert "rclpy" not in sys.modules, name\n'
            '    assert "jsbsim" not in sys.modules, name\n')
    result = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout + result.stderr
