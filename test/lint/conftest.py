"""What the linters of ROS CI check here: every Python file of the checkout."""

from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[2]

# Output folders of colcon, make demo and make bench, when made in the checkout.
GENERATED = ['build', 'install', 'log', 'results']


@pytest.fixture
def lint_argv(monkeypatch):
    """
    Return the linter arguments, with the package root as working directory.

    With no paths ament's linters check the working directory, skipping
    folders whose names start with '.' or '_' (such as .venv).
    """
    monkeypatch.chdir(PACKAGE_ROOT)
    return ['--exclude', *GENERATED]
