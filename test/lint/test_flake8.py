"""Run ament_flake8 over the package, as ROS CI does."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[2]

# Output folders of colcon, make demo and make bench, when made in the checkout.
GENERATED = ['build', 'install', 'log', 'results']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    """Every Python file of the package passes ament_flake8's configuration."""
    # With no paths ament_flake8 checks the working directory, skipping
    # folders whose names start with '.' or '_' (such as .venv).
    monkeypatch.chdir(PACKAGE_ROOT)
    rc, errors = main_with_errors(argv=['--exclude', *GENERATED])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
