"""Tests of the loop-delay identification against known delays."""

from hvi_ros.core.bouc_wen import simulate_output
from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.loop_delay import identify_loop_delay, identify_stamped_loop_delay
from hvi_ros.core.plant import linear_discretization
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR,
)
import numpy as np
import pytest

DT = CALIBRATED_PLANT.dt
# Voltage steps held 10 ms each, up and down across the range.
LEVELS = np.array([20.0, 60.0, 35.0, 90.0, 50.0, 110.0, 70.0, 30.0, 80.0, 40.0, 100.0, 20.0])
HOLD = 100


def _step_drive():
    return np.repeat(LEVELS, HOLD)


def _group_delay(plant, frequency_hz):
    """Return the delay of the plant's linear part at one frequency [samples]."""
    ad, bd = linear_discretization(plant.natural_frequency_hz, plant.damping_ratio,
                                   plant.creep_gain, plant.creep_time_constant_s, plant.dt)
    w = 2 * np.pi * frequency_hz * plant.dt
    response = np.linalg.solve(np.exp(1j * w) * np.eye(3) - ad, bd)[1]
    return float(-np.angle(response) / w)


@pytest.mark.parametrize('taps', [[1.0], [0.3, 0.7], [0.5, 0.8, -0.3]])
def test_a_known_response_of_a_hysteretic_stack_gives_its_centroid(taps):
    # y[k] = sum_j taps[j] y_s[k - 1 - j] with y_s the static Bouc-Wen output:
    # the delay is the centroid 1 + sum_j j taps[j] / sum(taps).
    v = _step_drive()
    static = simulate_output(v, CALIBRATED_HYSTERESIS, v0=v[0])
    taps = np.array(taps) / np.sum(taps)
    y = np.convolve(np.r_[np.full(len(taps), static[0]), static], np.r_[0.0, taps])
    y = y[len(taps):len(taps) + v.size]
    found = identify_loop_delay(v, y)
    assert found.samples == pytest.approx(1.0 + np.arange(taps.size) @ taps, abs=1e-9)
    assert found.steps == LEVELS.size - 1


def test_the_plant_record_gives_the_delay_of_its_mode_and_hold():
    # The independent reference: the plant's own linear part at 60 Hz. The
    # record has the sensor's noise and the plant's creep and hysteresis.
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                      'none', 'open_loop', v_start=LEVELS[0])
    v = _step_drive()
    record = run_closed_loop(loop, CALIBRATED_HYSTERESIS.k_v * v, DT)
    np.testing.assert_allclose(record.v, v, rtol=1e-12)
    found = identify_loop_delay(record.v, record.y_m)
    assert found.samples == pytest.approx(_group_delay(CALIBRATED_PLANT, 60.0), abs=0.01)
    assert found.spread < 0.02


def test_a_slower_mode_is_a_longer_delay():
    plant = CALIBRATED_PLANT.__class__(**{**CALIBRATED_PLANT.__dict__,
                                          'natural_frequency_hz': 1000.0})
    loop = build_loop(plant, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI, 'none',
                      'open_loop', v_start=LEVELS[0])
    record = run_closed_loop(loop, CALIBRATED_HYSTERESIS.k_v * _step_drive(), DT)
    found = identify_loop_delay(record.v, record.y_m)
    assert found.samples == pytest.approx(_group_delay(plant, 60.0), abs=0.02)
    assert found.samples > 1.0


@pytest.mark.parametrize('v, y, reason', [
    (np.ones(100), np.ones(99), 'one output per drive sample'),
    (np.r_[np.ones(60), 2 * np.ones(60)], np.r_[np.nan, np.ones(119)], 'finite'),
    (np.repeat([1.0, 2.0, 1.0], 30), np.zeros(90), 'no voltage step held'),
])
def test_bad_records_are_refused_with_a_reason(v, y, reason):
    with pytest.raises(ValueError, match=reason):
        identify_loop_delay(v, y)


@pytest.mark.parametrize('delay_s, period_s', [(2e-3, 1e-3), (0.7e-3, 0.5e-3), (5e-3, 2e-3)])
def test_a_stamped_record_gives_its_delay_in_seconds(delay_s, period_s):
    # Drive steps at jittered stamps; each output, at its own jittered stamp t, is the
    # drive held until t - delay_s. A step shows from the first output stamp at or after
    # its own stamp + delay_s: that wait is its delay, seen as the held outputs show it.
    rng = np.random.default_rng(4)
    count = int(LEVELS.size * 0.1 / period_s)
    v_ns = (np.arange(count) + rng.uniform(0.0, 0.2, count)) * period_s * 1e9
    v = np.repeat(LEVELS, count // LEVELS.size + 1)[:count]
    y_ns = (np.arange(count) + rng.uniform(0.0, 1.0, count)) * period_s * 1e9
    index = np.searchsorted(v_ns, y_ns - delay_s * 1e9, side='right') - 1
    y = v[np.maximum(index, 0)] * CALIBRATED_HYSTERESIS.k_v
    found = identify_stamped_loop_delay(v_ns, v, y_ns, y, period_s, 0.02)
    changes = np.flatnonzero(np.diff(v)) + 1
    shown = y_ns[np.searchsorted(y_ns, v_ns[changes] + delay_s * 1e9)]
    waits = (shown - v_ns[changes]) * 1e-9
    expected = np.average(waits, weights=np.diff(LEVELS) ** 2)
    assert delay_s <= expected <= delay_s + period_s
    assert found.samples == pytest.approx(expected, abs=0.1 * period_s)
    assert found.steps == LEVELS.size - 1
