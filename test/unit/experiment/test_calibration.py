"""The calibrated plant reproduces Table 1's first row with a stack-like loop."""

from hvi_ros.core.bouc_wen import monotonicity
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, PAPER_PRINTED_HYSTERESIS
from hvi_ros.experiment.calibration import calibrate_hysteresis, open_loop_table_row
from hvi_ros.experiment.design import PAPER_TABLE1
import pytest

TABLE1_OPEN_LOOP = PAPER_TABLE1['open_loop']


def test_calibrated_plant_gives_table1_first_row_within_5_percent():
    row = open_loop_table_row(CALIBRATED_PLANT)
    assert row['max_error_m'] == pytest.approx(TABLE1_OPEN_LOOP['max_error_m'], rel=0.05)
    assert row['nonlinearity_pct'] == pytest.approx(TABLE1_OPEN_LOOP['nonlinearity_pct'],
                                                    rel=0.05)


def test_calibrated_loop_is_stack_like():
    report = monotonicity(CALIBRATED_HYSTERESIS, CALIBRATED_PLANT.v_min, CALIBRATED_PLANT.v_max)
    assert report.is_monotone
    # Counter-clockwise loop of a stack: A < 0 with |A| well below k_v.
    assert CALIBRATED_HYSTERESIS.A < 0 < CALIBRATED_HYSTERESIS.k_v + 3 * CALIBRATED_HYSTERESIS.A


def test_paper_printed_set_misses_table1_and_is_not_monotone():
    assert not monotonicity(PAPER_PRINTED_HYSTERESIS, 0.0, 150.0).is_monotone
    plant = CALIBRATED_PLANT.__class__(**{**CALIBRATED_PLANT.__dict__,
                                          'hysteresis': PAPER_PRINTED_HYSTERESIS})
    row = open_loop_table_row(plant)
    assert abs(row['max_error_m'] / TABLE1_OPEN_LOOP['max_error_m'] - 1.0) > 0.05


def test_calibration_recovers_the_presets_from_another_start():
    start = CALIBRATED_HYSTERESIS.replace(k_v=CALIBRATED_HYSTERESIS.k_v * 1.1,
                                          A=CALIBRATED_HYSTERESIS.A * 0.8)
    plant = calibrate_hysteresis(initial=start)
    for name in ('k_v', 'A', 'beta', 'gamma'):
        assert getattr(plant.hysteresis, name) == pytest.approx(
            getattr(CALIBRATED_HYSTERESIS, name), rel=1e-5)
