"""Only the campaign layer imports Dask and pyarrow; it never imports rclpy."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ENGINE = ('dask', 'distributed', 'pyarrow')


def _loaded_after(modules):
    """Return which of rclpy and the engine's modules importing ``modules`` loads."""
    code = ('import importlib, sys\n'
            f'for name in {modules!r}:\n'
            '    importlib.import_module(name)\n'
            f'print(" ".join(m for m in ("rclpy",) + {ENGINE!r} if m in sys.modules))\n')
    done = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return set(done.stdout.split())


def test_the_campaign_layer_never_imports_rclpy():
    modules = sorted(f'eha_ros.campaign.{name[:-3]}' for name in
                     os.listdir(os.path.join(ROOT, 'eha_ros', 'campaign'))
                     if name.endswith('.py'))
    assert 'rclpy' not in _loaded_after(modules + ['eha_ros.cli.campaign'])


def test_the_node_and_the_demo_do_not_import_dask_or_pyarrow():
    loaded = _loaded_after(['eha_ros.cli.node', 'eha_ros.cli.demo', 'eha_ros.ros.node',
                            'eha_ros.cli.sim', 'eha_ros.cli.characterize'])
    assert not loaded & set(ENGINE)
