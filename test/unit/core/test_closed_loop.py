"""Tests of the offline closed loop on the calibrated plant."""

from dataclasses import replace

from hvi_ros.core.bouc_wen import simulate_hysteresis
from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.metrics import summarize
from hvi_ros.core.plant import linear_discretization
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST,
    paper_test_setpoint,
)
from hvi_ros.experiment.design import EXPERIMENT_ROWS
import numpy as np
import pytest

# The experiment's six controls (feedforward, mode); the delay is set here.
CONTROLS = {name: row[:2] for name, row in EXPERIMENT_ROWS.items() if row[2] == 'none'}
DT = CALIBRATED_PLANT.dt
T = np.arange(int(PAPER_TEST['cycles'] / PAPER_TEST['frequency_hz'] / DT)) * DT
V_START = PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude']
# A model a little off the truth, as an identified one is.
MODEL = CALIBRATED_HYSTERESIS.replace(k_v=CALIBRATED_HYSTERESIS.k_v * 1.01,
                                      A=CALIBRATED_HYSTERESIS.A * 0.97)


# The loop's delay from a drive to the output: the group delay of the
# plant's mode and zero-order hold at 60 Hz, from its discrete state space.
AD, BD = linear_discretization(CALIBRATED_PLANT.natural_frequency_hz,
                               CALIBRATED_PLANT.damping_ratio, 0.0, 1.0, DT)
_Z = np.exp(2j * np.pi * PAPER_TEST['frequency_hz'] * DT)
LOOP_DELAY = float(-np.angle(np.linalg.solve(_Z * np.eye(3) - AD, BD)[1])
                   / (2 * np.pi * PAPER_TEST['frequency_hz'] * DT))


def _run(row, model=MODEL, sensor=DEFAULT_SENSOR, preview=None, plant=CALIBRATED_PLANT,
         **kwargs):
    feedforward, mode = CONTROLS[row]
    loop = build_loop(plant, sensor, model, DEFAULT_PI, feedforward, mode,
                      v_start=V_START, **kwargs)
    if preview is not None:
        preview = paper_test_setpoint(T + preview * DT, model.k_v, model.y0)
    return run_closed_loop(loop, paper_test_setpoint(T, model.k_v, model.y0), DT,
                           preview=preview)


def _true_metrics(result):
    return result.metrics(settle_time=T[-1] / 2)['true']


@pytest.fixture(scope='module')
def rows():
    return {row: _true_metrics(_run(row, prediction_samples=LOOP_DELAY))
            for row in CONTROLS}


def test_the_loop_delay_is_that_of_the_mode_and_the_hold():
    # Half a sample of zero-order hold and 2 zeta / omega of the mode.
    omega = 2 * np.pi * CALIBRATED_PLANT.natural_frequency_hz
    expected = 0.5 + 2 * CALIBRATED_PLANT.damping_ratio / omega / DT
    assert LOOP_DELAY == pytest.approx(expected, abs=0.01)


def test_metrics_compare_output_and_setpoint_of_the_same_instant():
    result = _run('hybrid', prediction_samples=LOOP_DELAY)
    keep = T >= T[-1] / 2
    metrics = result.metrics(settle_time=T[-1] / 2)
    assert metrics['true'] == summarize(result.y_d[keep], result.y_a[keep])
    assert metrics['measured'] == summarize(result.y_d[keep], result.y_m[keep])
    # The measurement differs from the truth by the sensor's noise alone.
    noise = np.std(result.y_m - result.y_a)
    assert noise == pytest.approx(DEFAULT_SENSOR.noise_rms_m, rel=0.1)


def test_ordering_open_loop_feedforward_hybrid(rows):
    errors = {row: values['max_error_m'] for row, values in rows.items()}
    assert errors['open_loop'] > errors['feedforward_paper'] > errors['feedforward_inverse']
    assert errors['feedforward_inverse'] > errors['hybrid']
    assert errors['feedforward_paper'] > errors['hybrid_paper'] > errors['hybrid']
    assert errors['pi_only'] > errors['hybrid']


def test_drive_stays_within_the_amplifier_limits():
    for row in CONTROLS:
        v = _run(row).v
        assert v.min() >= CALIBRATED_PLANT.v_min and v.max() <= CALIBRATED_PLANT.v_max


@pytest.mark.parametrize('with_preview', [False, True])
def test_stepping_the_objects_equals_the_compiled_loop(with_preview):
    feedforward, mode = CONTROLS['hybrid']
    y_d = paper_test_setpoint(T[:400], MODEL.k_v)
    preview = paper_test_setpoint(T[:400] + 0.5 * DT, MODEL.k_v) if with_preview else None
    settings = {'v_start': V_START, 'prediction_samples': 0.5}
    compiled = run_closed_loop(build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, MODEL, DEFAULT_PI,
                                          feedforward, mode, **settings), y_d, DT,
                               preview=preview)
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, MODEL, DEFAULT_PI, feedforward, mode,
                      **settings)
    y = loop.plant.state[3]
    drive, output, measured = [], [], []
    for k, setpoint in enumerate(y_d):
        v_ff = loop.feedforward.step(setpoint, np.nan if preview is None else preview[k])
        output.append(y)
        measured.append(loop.sensor.step(y))
        drive.append(loop.law.step(setpoint, v_ff, measured[-1]))
        y = loop.plant.step(drive[-1])
    np.testing.assert_array_equal(drive, compiled.v)
    np.testing.assert_array_equal(output, compiled.y_a)
    np.testing.assert_array_equal(measured, compiled.y_m)


def test_initial_states_of_plant_and_model_enter_the_loop():
    """z0 on both: the inverse compensates the stack from its first sample as from rest."""
    z0 = -1.0e-6
    fast = replace(CALIBRATED_PLANT, creep_gain=0.0, natural_frequency_hz=1e8,
                   damping_ratio=1.0)
    exact = replace(DEFAULT_SENSOR, noise_rms_m=0.0, resolution_m=0.0)
    y_d = paper_test_setpoint(T[:600], CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0)
    # The setpoint one sample ahead, where each drive shows in the output.
    ahead = paper_test_setpoint(T[:600] + DT, CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0)
    errors = {}
    for model_z0 in (z0, 0.0):
        loop = build_loop(fast, exact, CALIBRATED_HYSTERESIS, DEFAULT_PI, 'inverse',
                          'feedforward', v_start=V_START, plant_z0=z0, model_z0=model_z0)
        assert loop.plant.state[1] == z0 and loop.feedforward.state[1] == model_z0
        run = run_closed_loop(loop, y_d, DT, preview=ahead)
        # From sample 1, the first that a drive reaches.
        errors[model_z0] = np.max(np.abs(run.y_a - run.y_d)[1:101])
    # The model that knows the state meets the setpoint; the one that does not is off by z0.
    assert errors[z0] < 0.01e-6
    assert errors[0.0] > 0.5e-6


def test_open_loop_error_is_the_hysteresis_of_the_plant():
    # Without control and with a perfect model gain, the output at the end
    # of each interval is the static output of the voltage held over it,
    # seen through the plant's fast mode and slow creep.
    result = _run('open_loop', model=CALIBRATED_HYSTERESIS)
    keep = (T >= T[-1] / 2)[1:]
    z = simulate_hysteresis(result.v, CALIBRATED_HYSTERESIS, v0=V_START)
    static = CALIBRATED_HYSTERESIS.k_v * result.v + z
    error = result.y_a[1:] - static[:-1]
    assert np.abs(error)[keep].max() < 0.1 * np.abs(z[:-1][keep]).max()


def test_prediction_removes_the_loop_delay():
    # The exact inverse on its own, with the true model, on the plant without
    # creep (a slow offset, not a lag): without prediction the output lags
    # the setpoint by the loop delay, an error of omega A delay dt at 60 Hz,
    # and predicting one sample ahead leads it by 1 - delay samples.
    # Predicting the delay itself leaves the prediction's own error.
    plant = CALIBRATED_PLANT.__class__(**{**CALIBRATED_PLANT.__dict__, 'creep_gain': 0.0})
    amplitude = CALIBRATED_HYSTERESIS.k_v * PAPER_TEST['v_amplitude']
    error_per_sample = 2 * np.pi * PAPER_TEST['frequency_hz'] * amplitude * DT
    errors = {horizon: _true_metrics(_run('feedforward_inverse', model=CALIBRATED_HYSTERESIS,
                                          plant=plant, prediction_samples=horizon))
              for horizon in (0.0, 1.0, LOOP_DELAY)}
    assert errors[0.0]['max_error_m'] == pytest.approx(error_per_sample * LOOP_DELAY, rel=0.05)
    assert errors[1.0]['max_error_m'] == pytest.approx(error_per_sample * (1 - LOOP_DELAY),
                                                       rel=0.05)
    assert errors[LOOP_DELAY]['max_error_m'] < 0.05 * errors[1.0]['max_error_m']


def test_preview_of_the_trajectory_does_what_prediction_does(rows):
    previewed = _true_metrics(_run('hybrid', prediction_samples=LOOP_DELAY,
                                   preview=LOOP_DELAY))
    assert previewed['max_error_m'] == pytest.approx(rows['hybrid']['max_error_m'], rel=0.1)


def test_a_slew_limited_step_of_the_loop_does_not_overshoot():
    # 15 V to 100 V worth at 2e4 V/s: a ramp of 43 samples, then hold.
    model = CALIBRATED_HYSTERESIS
    target = model.k_v * 100.0
    for feedforward, mode in (('none', 'pi'), ('inverse', 'hybrid')):
        loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, model, DEFAULT_PI, feedforward,
                          mode, v_start=V_START, max_slew_rate=2e4)
        result = run_closed_loop(loop, np.full(600, target), DT)
        step = target - result.y_a[0]
        assert result.y_a.max() - target < 0.005 * step, mode
        assert result.y_a[-100:] == pytest.approx(target, abs=0.001 * step), mode
