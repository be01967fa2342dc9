"""Tests of the offline closed loop on the calibrated plant."""

from hvi_ros.core.bouc_wen import simulate_hysteresis
from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST,
    paper_test_setpoint,
)
from hvi_ros.experiment.design import EXPERIMENT_ROWS
import numpy as np
import pytest

DT = CALIBRATED_PLANT.dt
T = np.arange(int(PAPER_TEST['cycles'] / PAPER_TEST['frequency_hz'] / DT)) * DT
V_START = PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude']
# A model a little off the truth, as an identified one is.
MODEL = CALIBRATED_HYSTERESIS.replace(k_v=CALIBRATED_HYSTERESIS.k_v * 1.01,
                                      A=CALIBRATED_HYSTERESIS.A * 0.97)


def _run(row, model=MODEL, sensor=DEFAULT_SENSOR, **kwargs):
    feedforward, mode = EXPERIMENT_ROWS[row]
    loop = build_loop(CALIBRATED_PLANT, sensor, model, DEFAULT_PI, feedforward, mode,
                      v_start=V_START, **kwargs)
    return run_closed_loop(loop, paper_test_setpoint(T, model.k_v, model.y0), DT)


@pytest.fixture(scope='module')
def rows():
    return {row: _run(row).metrics(settle_time=T[-1] / 2) for row in EXPERIMENT_ROWS}


def test_ordering_open_loop_feedforward_hybrid(rows):
    errors = {row: values['max_error_m'] for row, values in rows.items()}
    assert errors['open_loop'] > errors['feedforward_paper'] > errors['feedforward_inverse']
    assert errors['feedforward_inverse'] > errors['hybrid']
    assert errors['feedforward_paper'] > errors['hybrid_paper'] > errors['hybrid']
    assert errors['pi_only'] > errors['hybrid']


def test_drive_stays_within_the_amplifier_limits():
    for row in EXPERIMENT_ROWS:
        v = _run(row).v
        assert v.min() >= CALIBRATED_PLANT.v_min and v.max() <= CALIBRATED_PLANT.v_max


def test_stepping_the_objects_equals_the_compiled_loop():
    feedforward, mode = EXPERIMENT_ROWS['hybrid']
    y_d = paper_test_setpoint(T[:400], MODEL.k_v)
    compiled = run_closed_loop(build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, MODEL, DEFAULT_PI,
                                          feedforward, mode, v_start=V_START), y_d, DT)
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, MODEL, DEFAULT_PI, feedforward, mode,
                      v_start=V_START)
    y = loop.plant.state[3]
    drive = []
    for setpoint in y_d:
        v_ff = loop.feedforward.step(setpoint)
        y_m = loop.sensor.step(y)
        drive.append(loop.law.step(setpoint, v_ff, y_m))
        y = loop.plant.step(drive[-1])
    np.testing.assert_array_equal(drive, compiled.v)


def test_open_loop_error_is_the_hysteresis_of_the_plant():
    # Without control and with a perfect model gain the error is the plant's
    # hysteretic displacement, seen through its fast mode and slow creep.
    result = _run('open_loop', model=CALIBRATED_HYSTERESIS)
    keep = T >= T[-1] / 2
    z = simulate_hysteresis(result.v, CALIBRATED_HYSTERESIS, v0=V_START)
    error = result.y_a - result.y_d
    assert np.abs(error - z)[keep].max() < 0.1 * np.abs(z[keep]).max()
