"""
The experiment's real-time run, the five nodes in real time and a bag recorder.

One row at a low rate, in this module's ROS domain: the run comes back as a
scored row and a bag that holds the loop's topics. No test here says how
well or how fast it ran: that depends on the machine's load.
"""

import math
import re
import subprocess
import sys

from hvi_ros.bags import read_float64_topics
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.experiment.realtime import run_realtime
import pytest
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
RATE_HZ = 200.0


def test_a_real_time_row_is_recorded_and_scored(tmp_path):
    lines = []
    realtime = run_realtime(str(tmp_path), CALIBRATED_HYSTERESIS, lines.append, DOMAIN_ID,
                            RATE_HZ, cycles=2, rows=('feedforward_inverse',), runs=2)
    assert realtime['rate_hz'] == RATE_HZ
    assert realtime['frequency_hz'] == pytest.approx(1.2)
    (row,) = realtime['rows']
    assert row['control'] == 'feedforward_inverse'
    for output in ('true', 'measured'):
        assert all(math.isfinite(value) and value > 0.0 for value in row[output].values())
    assert row['plant_rate_hz'] > 0.0 and row['drive_rate_hz'] > 0.0
    # Two runs: the row is the worse of the middle two, which is the worst here too.
    assert row['runs'] == 2 and len(row['all_runs']) == 2
    assert max(run['true']['nonlinearity_pct'] for run in row['all_runs']) == (
        row['true']['nonlinearity_pct']) == row['worst']['true']['nonlinearity_pct']
    recorded = read_float64_topics(tmp_path / 'bags' / 'realtime_feedforward_inverse_2',
                                   ['displacement_setpoint', 'displacement', 'drive_voltage',
                                    'measured_displacement'])
    assert all(len(series) > 0 for series in recorded.values())
    assert any('every node at 200 Hz, drive at 1.2 Hz' in line for line in lines)
    # The delay run's steps: the chain of clocked nodes delays a drive by a few periods.
    assert 0.5 / RATE_HZ < realtime['loop_delay_s'] < 10.0 / RATE_HZ
    assert any(re.fullmatch(r'loop delay [0-9.]+ ms \(spread [0-9.]+ ms\) over [0-9]+ steps',
                            line.strip()) for line in lines)


def test_real_time_needs_the_graph():
    result = subprocess.run([sys.executable, '-m', 'hvi_ros.experiment.cli', '--realtime',
                             '--offline'], capture_output=True, text=True, timeout=scaled(60.0))
    assert result.returncode == 2
    assert '--realtime runs through the ROS graph' in result.stderr
