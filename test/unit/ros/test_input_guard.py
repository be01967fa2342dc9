"""Tests of the input checks, without ROS."""

import math

from hvi_ros.ros.input_guard import InputGuard
import pytest


class Log:
    """Collects log lines by level."""

    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(('warning', text))

    def info(self, text):
        self.lines.append(('info', text))


def test_bursts_are_logged_once_and_the_last_good_value_held():
    """Each burst of bad samples gives one warning and one info line, with its count."""
    log = Log()
    guard = InputGuard('x', log, initial=0.5)
    samples = [1.0, math.nan, math.inf, -math.inf, 2.0, 3.0, math.nan, 4.0]
    used = [guard.check(value) for value in samples]
    assert used == [1.0, 1.0, 1.0, 1.0, 2.0, 3.0, 3.0, 4.0]
    assert [level for level, _ in log.lines] == ['warning', 'info', 'warning', 'info']
    assert 'after 3 rejected' in log.lines[1][1]
    assert 'after 1 rejected' in log.lines[3][1]
    assert guard.rejected == 4
    assert guard.items() == {'x rejected': 4, 'x out of range': 0}


def test_nothing_good_yet_gives_the_initial_value():
    guard = InputGuard('x', Log())
    assert math.isnan(guard.check(math.nan))
    assert guard.in_burst


@pytest.mark.parametrize('action, used, rejected', [
    ('reject', [0.0, 0.0, 0.0, 0.5], 2),
    ('clamp', [0.0, 1.0, -1.0, 0.5], 0),
    ('pass', [0.0, 7.0, -9.0, 0.5], 0),
])
def test_out_of_range_is_counted_and_handled_per_input(action, used, rejected):
    """Out-of-range samples count whatever the action; only 'reject' rejects."""
    guard = InputGuard('x', Log(), low=-1.0, high=1.0, out_of_range=action)
    assert [guard.check(value) for value in (0.0, 7.0, -9.0, 0.5)] == used
    assert guard.out_of_range == 2
    assert guard.rejected == rejected


def test_range_follows_a_parameter_change():
    guard = InputGuard('x', Log(), low=0.0, high=10.0, out_of_range='clamp')
    guard.set_range(0.0, 5.0)
    assert guard.check(8.0) == 5.0


def test_unknown_action_is_refused():
    with pytest.raises(ValueError, match='out_of_range'):
        InputGuard('x', Log(), out_of_range='ignore')
