"""Run ament_pep257 over the package, as ROS CI does."""

from ament_pep257.main import main
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(lint_argv):
    """Every docstring of the package follows ament_pep257's convention."""
    rc = main(argv=lint_argv)
    assert rc == 0, 'Found code style errors / warnings'
