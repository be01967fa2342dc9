"""Tests of the options that node executables take before ``--ros-args``."""

from hvi_ros.ros.arguments import take_option
import pytest


@pytest.mark.parametrize('args, value, rest', [
    (['prog'], None, ['prog']),
    (['prog', '--nodes', 'a,b'], 'a,b', ['prog']),
    (['prog', '--nodes=a', '--x', '1'], 'a', ['prog', '--x', '1']),
    (['prog', '--nodes', 'a', '--nodes', 'b'], 'a', ['prog', '--nodes', 'b']),
    (['prog', '--ros-args', '--nodes', 'a'], None, ['prog', '--ros-args', '--nodes', 'a']),
    # The program name is never an option.
    (['--nodes', 'x'], None, ['--nodes', 'x']),
])
def test_the_first_option_before_ros_args_is_taken(args, value, rest):
    given = list(args)
    assert take_option(args, '--nodes') == (value, rest)
    assert args == given  # the caller's list is left alone


@pytest.mark.parametrize('args', [['prog', '--nodes'], ['prog', '--nodes', '--ros-args']])
def test_an_option_without_its_value_is_refused(args):
    with pytest.raises(ValueError, match='--nodes needs a value'):
        take_option(args, '--nodes')
