"""
Check the layers: what each subpackage of hvi_ros may import.

``hvi_ros.core`` imports neither rclpy nor rosbags: that check imports every
module in a fresh interpreter, so modules imported by pytest or by other
tests cannot hide or fake an import. The layers above it are checked on the
source: no module imports a layer above its own (the nodes never import the
command line or the experiment, for instance).
"""

import ast
import json
import os
from pathlib import Path
import subprocess
import sys
import textwrap

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[2]

FORBIDDEN = ('rclpy', 'rosbags')

# Imports every module of a package and prints which modules were imported
# and which of them belong to a forbidden top-level package.
_PROBE = textwrap.dedent("""
    import importlib, json, pkgutil, sys
    package_name, forbidden = sys.argv[1], sys.argv[2:]
    package = importlib.import_module(package_name)
    modules = [package_name] + [
        info.name for info in pkgutil.walk_packages(package.__path__, package_name + '.')]
    for name in modules:
        importlib.import_module(name)
    leaked = sorted(
        name for name in sys.modules if name.partition('.')[0] in forbidden)
    print(json.dumps({'modules': modules, 'leaked': leaked}))
""")


def imports_of_package(package_name, extra_path=()):
    """
    Import every module of a package in a subprocess and report forbidden imports.

    Parameters
    ----------
    package_name : str
        Dotted name of the package whose modules are all imported.
    extra_path : sequence of path-like
        Folders put in front of ``sys.path`` in the subprocess.

    Returns
    -------
    dict
        ``modules``: the modules imported; ``leaked``: the names in
        ``sys.modules`` afterwards that belong to rclpy or rosbags.

    """
    env = dict(os.environ)
    path = [*map(str, extra_path), str(PACKAGE_ROOT), env.get('PYTHONPATH', '')]
    env['PYTHONPATH'] = os.pathsep.join(filter(None, path))
    result = subprocess.run(
        [sys.executable, '-c', _PROBE, package_name, *FORBIDDEN],
        capture_output=True, text=True, env=env, check=False, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_core_imports_neither_rclpy_nor_rosbags():
    """No module of hvi_ros.core pulls rclpy or rosbags into the process."""
    report = imports_of_package('hvi_ros.core')
    assert 'hvi_ros.core.bouc_wen' in report['modules']
    assert report['leaked'] == []


@pytest.mark.parametrize('forbidden_import', ['rclpy', 'rosbags.rosbag2'])
def test_check_catches_a_forbidden_import(tmp_path, forbidden_import):
    """The check reports a core-like package one of whose modules imports ROS."""
    top_level, _, submodule = forbidden_import.partition('.')
    stub = tmp_path / top_level
    stub.mkdir()
    (stub / '__init__.py').write_text('')
    if submodule:
        (stub / f'{submodule}.py').write_text('')
    fake_core = tmp_path / 'fake_core'
    fake_core.mkdir()
    (fake_core / '__init__.py').write_text('')
    (fake_core / 'clean.py').write_text('import math\n')
    (fake_core / 'leaky.py').write_text(f'import {forbidden_import}\n')

    report = imports_of_package('fake_core', extra_path=[tmp_path])

    assert sorted(report['modules']) == ['fake_core', 'fake_core.clean', 'fake_core.leaky']
    assert forbidden_import in report['leaked']


LAYERS = {
    'core': {'core'},
    'bags': {'core', 'bags', 'files'},
    'cli': {'core', 'bags', 'files', 'cli'},
    'ros': {'core', 'bags', 'files', 'ros'},
    'nodes': {'core', 'bags', 'files', 'ros', 'nodes'},
    'experiment': {'core', 'bags', 'files', 'ros', 'experiment'},
}
"""For each subpackage of hvi_ros, the subpackages its modules may import."""


def hvi_ros_imports(path):
    """
    Return the hvi_ros subpackages a source file imports, at any depth of its code.

    Parameters
    ----------
    path : pathlib.Path
        A Python file.

    Returns
    -------
    set of str
        ``'core'``, ``'ros'``, ... for ``hvi_ros.core...``, ``hvi_ros.ros...``.

    """
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                 else [node.module or ''] if isinstance(node, ast.ImportFrom) else [])
        for name in names:
            parts = name.split('.')
            if parts[0] == 'hvi_ros' and len(parts) > 1:
                found.add(parts[1])
            elif name == 'hvi_ros' and isinstance(node, ast.ImportFrom):
                found.update(alias.name for alias in node.names)
    return found


@pytest.mark.parametrize('layer', sorted(LAYERS))
def test_no_module_imports_a_layer_above_its_own(layer):
    """Each subpackage imports only the layers at or below it."""
    folder = PACKAGE_ROOT / 'hvi_ros' / layer
    files = sorted(folder.rglob('*.py'))
    assert files, folder
    upward = {str(path.relative_to(PACKAGE_ROOT)): sorted(hvi_ros_imports(path) - LAYERS[layer])
              for path in files}
    assert {name: found for name, found in upward.items() if found} == {}


def test_every_subpackage_has_a_layer():
    """A new subpackage must be given its place in LAYERS."""
    subpackages = {path.parent.name for path in (PACKAGE_ROOT / 'hvi_ros').glob('*/__init__.py')}
    assert subpackages == set(LAYERS)


def test_layer_check_sees_imports_inside_functions(tmp_path):
    """A deferred import of the command line from a node is caught."""
    source = tmp_path / 'node.py'
    source.write_text('import math\n\n\ndef main():\n    from hvi_ros.cli.identify import x\n'
                      '    from hvi_ros import files\n')
    assert hvi_ros_imports(source) == {'cli', 'files'}
