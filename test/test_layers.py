"""The package's layers: every import of a module points to its own layer or one below.

The layers, bottom up (docs/architecture.md): the physics (``model``), the file formats
(``recording``), the offline simulator (``sim``), the aircraft loop (``flight``), the
campaigns (``campaign``), the ROS layer (``ros``) and the programs (``cli``). The package
root holds ``__init__`` only, which may import the physics. Every import counts, a
function's own included; an import under ``if TYPE_CHECKING:`` is a type annotation's and
does not run. Each tool's extra libraries (setup.py's extras) are imported by that
tool's modules only, and the node and the demo load none of them.
"""

import ast
import os
import subprocess
import sys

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


def imported_libraries(path):
    """Return the top-level names of every module ``path`` imports (any scope)."""
    with open(path, encoding='utf-8') as stream:
        tree = ast.parse(stream.read())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and not node.level:
            names.add(node.module.split('.')[0])
        elif isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
    return names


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


# Each extra's libraries (setup.py extras_require) and the modules that may import them.
EXTRAS = {
    'flight': (('jsbsim',), ('eha_ros.flight.aircraft',)),
    'campaign': (('dask', 'distributed', 'pyarrow'), ('eha_ros.campaign.',)),
    'health': (('scipy', 'cma', 'progpy'), ('eha_ros.health.',)),
    'live': (('foxglove',), ('eha_ros.recording.live_server',)),
}


@pytest.mark.parametrize('extra', sorted(EXTRAS))
def test_an_extras_libraries_are_imported_by_its_tool_only(extra):
    libraries, allowed = EXTRAS[extra]
    importers = {module: sorted(imported_libraries(path) & set(libraries))
                 for module, path in MODULES.items()}
    strays = {module: found for module, found in importers.items()
              if found and not module.startswith(allowed)}
    assert not strays, f'{extra} libraries imported outside its tool: {strays}'
    assert any(importers[module] for module in importers if module.startswith(allowed))


def test_the_node_and_the_demo_load_no_extra():
    # scipy aside: numba imports it whenever it is installed.
    libraries = sorted(name for names, _ in EXTRAS.values() for name in names
                       if name != 'scipy')
    code = ('import sys\n'
            'import eha_ros.cli.node, eha_ros.cli.demo, eha_ros.ros.node, eha_ros.cli.live\n'
            f'print(" ".join(m for m in {libraries!r} if m in sys.modules))\n')
    done = subprocess.run([sys.executable, '-c', code], cwd=os.path.dirname(PACKAGE),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == []
