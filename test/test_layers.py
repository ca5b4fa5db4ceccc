"""The package's layers: every import of a module points to its own layer or one below.

The layers, bottom up (docs/architecture.md): the physics (``model``), the file formats
(``recording``), the offline simulator (``sim``), the aircraft loop (``flight``), the
campaigns (``campaign``), the ROS layer (``ros``) and the programs (``cli``). The package
root holds ``__init__`` only, which may import the physics. Every import counts, a
function's own included; an import under ``if TYPE_CHECKING:`` is a type annotation's and
does not run.
"""

import ast
import os

import pytest

PACKAGE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'eha_ros')
LAYERS = ('model', 'recording', 'sim', 'flight', 'health', 'campaign', 'ros', 'cli')


def modules():
    """Yield ``(dotted name, path)`` of every module of the package."""
    for folder, _, files in os.walk(PACKAGE):
        for name in sorted(files):
            if name.endswith('.py'):
                path = os.path.join(folder, name)
                relative = os.path.relpath(path, os.path.dirname(PACKAGE))[:-3]
                yield relative.replace(os.sep, '.'), path


def imported(module, path):
    """Return the dotted names of the eha_ros modules ``module`` imports when it runs."""
    with open(path, encoding='utf-8') as stream:
        tree = ast.parse(stream.read())
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and 'TYPE_CHECKING' in ast.unparse(node.test):
            typing_only.update(id(child) for child in ast.walk(node))
    package = module.split('.')
    if not path.endswith('__init__.py'):
        package = package[:-1]
    names = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ''
            names.append(target)
            names.extend(f'{target}.{alias.name}' for alias in node.names)
        elif isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
    return [name for name in names if name == 'eha_ros' or name.startswith('eha_ros.')]


def layer_of(name):
    """Return the index of the layer of module ``name`` (-1: the package root)."""
    parts = name.split('.')
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else -1


MODULES = dict(modules())


def test_the_root_holds_only_the_package_init():
    roots = [name for name in MODULES if name.count('.') == 1]
    assert roots == ['eha_ros.__init__']


@pytest.mark.parametrize('module', sorted(MODULES))
def test_no_import_points_up(module):
    own = layer_of(module) if module != 'eha_ros.__init__' else 0
    upward = sorted({name for name in imported(module, MODULES[module])
                     if layer_of(name) > own})
    assert not upward, f'{module} ({LAYERS[own]}) imports {upward}'


def test_the_check_sees_an_upward_import(tmp_path):
    path = tmp_path / 'probe.py'
    path.write_text('def f():\n    from ..ros.node import EhaNode\n')
    assert layer_of(imported('eha_ros.recording.probe', str(path))[0]) == LAYERS.index('ros')
