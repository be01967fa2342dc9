"""
Check that ``hvi_ros.core`` imports neither rclpy nor rosbags.

Each check runs in a fresh interpreter, so modules imported by pytest or by
other tests cannot hide or fake an import.
"""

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
