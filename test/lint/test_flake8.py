"""Run ament_flake8 over the package, as ROS CI does."""

from ament_flake8.main import main_with_errors
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(lint_argv):
    """Every Python file of the package passes ament_flake8's configuration."""
    rc, errors = main_with_errors(argv=lint_argv)
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
