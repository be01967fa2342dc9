"""Run ament_pep257 over the package, as ROS CI does."""

from pathlib import Path

from ament_pep257.main import main
import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[2]

# Output folders of colcon, make demo and make bench, when made in the checkout.
GENERATED = ['build', 'install', 'log', 'results']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    """Every docstring of the package follows ament_pep257's convention."""
    # With no paths ament_pep257 checks the working directory, skipping
    # folders whose names start with '.' or '_' (such as .venv).
    monkeypatch.chdir(PACKAGE_ROOT)
    rc = main(argv=['--exclude', *GENERATED])
    assert rc == 0, 'Found code style errors / warnings'
