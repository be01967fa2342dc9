"""
Scoring of a real-time run from its bag: setpoint and output of the same receive instant.

The bags are written here with stamps and values chosen so that the answer
is known: a sine setpoint on one grid, the output on another one (its
stamps offset and jittered), and the output equal to the setpoint at its
own instants plus a known error.
"""

from hvi_ros.bags import Float64BagWriter
from hvi_ros.core.metrics import tracking_metrics
from hvi_ros.core.presets import paper_test_frequency
from hvi_ros.experiment import realtime
from hvi_ros.experiment.realtime import (
    format_realtime_table, REALTIME_ROWS, REALTIME_RUNS, run_realtime, score_realtime_run,
)
import numpy as np
import pytest

RATE_HZ = 1000.0
FREQUENCY_HZ = paper_test_frequency(RATE_HZ)
CYCLES = 4
START_NS = 7_000_000_000


def _setpoint(t):
    return 10e-6 + 5e-6 * np.sin(2.0 * np.pi * FREQUENCY_HZ * t)


def _write(path, error):
    rng = np.random.default_rng(3)
    count = int(CYCLES / FREQUENCY_HZ * RATE_HZ) + 200
    grid = START_NS + np.arange(count) * 1_000_000
    # The output comes 0.37 ms after each setpoint, give or take 0.2 ms.
    output_ns = grid + 370_000 + rng.integers(-200_000, 200_000, count)
    output_t = (output_ns - START_NS) * 1e-9
    y_a = _setpoint(output_t) + error(output_t)
    with Float64BagWriter(path, ['displacement_setpoint', 'displacement',
                                 'measured_displacement', 'drive_voltage']) as writer:
        writer.write_many('displacement_setpoint', grid, _setpoint((grid - START_NS) * 1e-9))
        writer.write_many('displacement', output_ns, y_a)
        writer.write_many('measured_displacement', output_ns + 50_000, y_a + 1e-9)
        writer.write_many('drive_voltage', grid[::2] + 100_000, np.full(grid[::2].size, 60.0))
    return output_ns, y_a


def test_the_last_half_of_the_cycles_is_scored_at_the_outputs_instants(tmp_path):
    def error(t):
        return 0.2e-6 * np.cos(2.0 * np.pi * 3.0 * FREQUENCY_HZ * t)

    output_ns, y_a = _write(tmp_path / 'bag', error)
    row, series = score_realtime_run('hybrid', str(tmp_path / 'bag'), FREQUENCY_HZ, CYCLES)
    # The scored outputs: the last ones, over half the cycles, before the
    # last message of any topic (each needs a setpoint after it).
    first = int(np.flatnonzero(y_a == series['y_a'][0])[0])
    kept = slice(first, first + series['y_a'].size)
    np.testing.assert_array_equal(series['y_a'], y_a[kept])
    span = (output_ns[kept][-1] - output_ns[kept][0]) * 1e-9
    assert span == pytest.approx(0.5 * CYCLES / FREQUENCY_HZ, abs=2e-3)
    assert output_ns.size - kept.stop <= 3
    t = (output_ns[kept] - START_NS) * 1e-9
    # Linear interpolation of the sine between 1 kHz samples errs by at most
    # (2 pi f)^2 A dt^2 / 8 = 0.89 nm.
    bound = (2.0 * np.pi * FREQUENCY_HZ) ** 2 * 5e-6 * 1e-6 / 8.0
    np.testing.assert_allclose(series['y_d'], _setpoint(t), rtol=0.0, atol=1.01 * bound)
    expected = tracking_metrics(_setpoint(t), y_a[kept], y_a[kept] + 1e-9)
    assert row['true']['max_error_m'] == pytest.approx(expected['true']['max_error_m'],
                                                       abs=bound)
    assert row['true']['max_error_m'] == pytest.approx(0.2e-6, rel=1e-2)
    assert row['control'] == 'hybrid'
    assert series['t'][0] == 0.0
    assert row['plant_rate_hz'] == pytest.approx(RATE_HZ, rel=0.02)
    assert row['drive_rate_hz'] == pytest.approx(RATE_HZ / 2.0, rel=0.02)


def test_a_bag_shorter_than_the_scored_cycles_is_refused(tmp_path):
    _write(tmp_path / 'bag', lambda t: 0.0 * t)
    with pytest.raises(RuntimeError, match='less than 20 cycles recorded'):
        score_realtime_run('hybrid', str(tmp_path / 'bag'), FREQUENCY_HZ, 40)


def test_the_real_time_test_keeps_the_papers_samples_per_cycle():
    assert paper_test_frequency(1000.0) == pytest.approx(6.0)
    assert paper_test_frequency(10000.0) == pytest.approx(60.0)
    assert 'hybrid' in REALTIME_ROWS and 'hybrid_predicted' not in REALTIME_ROWS


def _run(nonlinearity, rate):
    true = {'max_error_m': nonlinearity * 1e-8, 'nonlinearity_pct': nonlinearity,
            'rms_error_m': 0.0}
    return ({'control': 'hybrid', 'true': true, 'measured': true, 'plant_rate_hz': rate,
             'drive_rate_hz': rate - 1.0}, {'t': nonlinearity})


def test_a_row_is_its_median_run_and_the_worst_beside_it():
    assert REALTIME_RUNS >= 3 and run_realtime.__defaults__[-1] == REALTIME_RUNS
    row, series = realtime._median_and_worst([_run(2.0, 990.0), _run(0.5, 1000.0),
                                              _run(1.0, 995.0)])
    assert row['true']['nonlinearity_pct'] == 1.0 and series == {'t': 1.0}
    assert row['worst']['true']['nonlinearity_pct'] == 2.0 and row['runs'] == 3
    table = format_realtime_table([row])
    assert '| hybrid, exact inverse + PI | 3 | 0.0100 | 0.0200 | 1.000 | 2.000 | 990, 989 |' in (
        table)
