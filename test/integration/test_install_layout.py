"""
Build the package with colcon, as a ROS workspace does, and check what it installs.

The build goes into a temporary folder; nothing is written into the checkout.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys
from xml.etree import ElementTree

from hvi_ros.nodes.entry_points import NODE_EXECUTABLES
import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
PACKAGE = 'hvi_ros'

# One executable per node, named after it, plus the command-line tools.
TOOLS = ['hvi-identify', 'hvi-experiment', 'hvi-isolation']


def find_colcon():
    """
    Locate the colcon executable, preferring the one beside this interpreter.

    Returns
    -------
    str
        Path of the colcon executable.

    """
    beside = Path(sys.executable).with_name('colcon')
    colcon = str(beside) if beside.exists() else shutil.which('colcon')
    assert colcon, 'colcon is not installed (requirements-dev.txt lists it)'
    return colcon


def colcon(work, verb, *arguments):
    """
    Run a colcon verb on this package with the build, install and log folders in ``work``.

    Parameters
    ----------
    work : pathlib.Path
        Folder of the colcon folders.
    verb : str
        ``'build'`` or ``'test'``.
    *arguments : str
        Further arguments of the verb.

    Returns
    -------
    subprocess.CompletedProcess
        The finished run, its output captured as text.

    """
    env = dict(os.environ, COLCON_HOME=str(work / 'colcon_home'))
    # --paths names exactly this package, so nothing inside the checkout
    # (.venv, build folders) is crawled for further packages.
    command = [
        find_colcon(), '--log-base', str(work / 'log'), verb,
        '--paths', str(PACKAGE_ROOT),
        '--build-base', str(work / 'build'),
        '--install-base', str(work / 'install'),
        '--merge-install', *arguments,
    ]
    return subprocess.run(
        command, cwd=work, env=env, capture_output=True, text=True, check=False, timeout=240)


@pytest.fixture(scope='module')
def install_base(tmp_path_factory):
    """
    Build and install the package with ``colcon build --merge-install``.

    Parameters
    ----------
    tmp_path_factory : pytest.TempPathFactory
        Source of the temporary folder that receives build, install and log.

    Returns
    -------
    pathlib.Path
        The install base (the prefix a ROS user sources).

    """
    work = tmp_path_factory.mktemp('colcon')
    result = colcon(work, 'build')
    assert result.returncode == 0, result.stdout + result.stderr
    return work / 'install'


@pytest.mark.parametrize('executable', [*NODE_EXECUTABLES, *TOOLS])
def test_executable_is_installed_where_ros2_run_looks(install_base, executable):
    """``ros2 run hvi_ros <name>`` finds an executable in lib/hvi_ros."""
    path = install_base / 'lib' / PACKAGE / executable
    assert path.is_file()
    assert os.access(path, os.X_OK)


def test_package_is_registered_in_the_ament_index(install_base):
    """The ament resource index marks the package and its share folder."""
    assert (install_base / 'share/ament_index/resource_index/packages' / PACKAGE).is_file()
    installed = install_base / 'share' / PACKAGE / 'package.xml'
    assert installed.read_bytes() == (PACKAGE_ROOT / 'package.xml').read_bytes()


def test_colcon_treats_the_package_as_ament_python(install_base):
    """
    The install adds the package to AMENT_PREFIX_PATH when sourced.

    colcon writes this hook only for packages it identifies as ROS packages;
    an invalid package.xml makes it fall back to a plain Python package.
    """
    assert (install_base / 'share' / PACKAGE / 'hook' / 'ament_prefix_path.dsv').is_file()


@pytest.mark.parametrize('folder, pattern', [('config', '*.yaml'), ('launch', '*.launch.py')])
def test_data_files_are_installed_into_share(install_base, folder, pattern):
    """Every config and launch file of the checkout is installed into share/hvi_ros."""
    source = sorted(path.name for path in (PACKAGE_ROOT / folder).glob(pattern))
    installed = sorted(
        path.name for path in (install_base / 'share' / PACKAGE / folder).glob(pattern))
    assert installed == source
    if folder == 'config':
        assert source, 'the package ships at least one parameter file'


def test_every_subpackage_is_installed(install_base):
    """find_packages picks up every Python package below hvi_ros."""
    source = sorted(
        str(init.parent.relative_to(PACKAGE_ROOT))
        for init in (PACKAGE_ROOT / PACKAGE).rglob('__init__.py'))
    site_packages = next(install_base.glob('lib/python*/site-packages'))
    installed = sorted(
        str(init.parent.relative_to(site_packages))
        for init in (site_packages / PACKAGE).rglob('__init__.py'))
    assert installed == source


def test_colcon_test_runs_the_tests_with_pytest(install_base, tmp_path):
    """
    ``colcon test`` runs pytest, not unittest's empty run, with this setuptools.

    colcon picks pytest only when the package declares it as a test
    dependency; setuptools 72 and later drop ``tests_require``, and colcon
    then runs ``python -m unittest``, which finds nothing and succeeds.
    """
    work = install_base.parent
    result = colcon(work, 'test', '--test-result-base', str(tmp_path),
                    '--pytest-args', 'test/unit/core/test_pi.py')
    assert result.returncode == 0, result.stdout + result.stderr
    report = tmp_path / PACKAGE / 'pytest.xml'
    assert report.is_file(), result.stdout + result.stderr
    suite = ElementTree.parse(report).getroot()
    suite = suite if suite.tag == 'testsuite' else suite.find('testsuite')
    assert int(suite.get('tests')) > 0 and int(suite.get('failures')) == 0
