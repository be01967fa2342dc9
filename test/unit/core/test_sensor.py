"""Tests of the capacitive sensor model against analytic and statistical references."""

import math

from hvi_ros.core.sensor import CapacitiveSensor, sensor_step, SensorParams
import numpy as np
import pytest

# A sensor that only filters (no noise, no quantization).
CLEAN = {'noise_rms_m': 0.0, 'resolution_m': 0.0}


def _measure(sensor, y_true):
    return np.array([sensor.step(y) for y in y_true])


def test_noise_rms_matches_its_parameter():
    rms, samples = 5e-9, 20000
    sensor = CapacitiveSensor(SensorParams(noise_rms_m=rms, resolution_m=0.0,
                                           bandwidth_hz=math.inf, seed=3))
    y = _measure(sensor, np.zeros(samples))
    # The sample RMS has a relative standard error of 1 / sqrt(2 N) = 0.5 %.
    assert np.sqrt(np.mean(y ** 2)) == pytest.approx(rms, rel=0.03)
    assert abs(np.mean(y)) < 5.0 * rms / math.sqrt(samples)


def test_same_seed_gives_the_block_drawn_sequence():
    params = SensorParams(seed=42)
    y_true = 10e-6 * np.sin(np.linspace(0.0, 20.0, 500))
    first = _measure(CapacitiveSensor(params), y_true)
    sensor = CapacitiveSensor(params)
    assert np.array_equal(_measure(sensor, y_true), first)
    sensor.reset()
    assert np.array_equal(_measure(sensor, y_true), first)
    # An offline loop draws the whole block at once and calls the kernel.
    noise = np.random.default_rng(42).standard_normal(len(y_true))
    state = np.array([0.0, 0.0, 0.0])
    offline = [sensor_step(state, params.coeffs(), y, n) for y, n in zip(y_true, noise)]
    assert np.array_equal(np.array(offline), first)
    other = _measure(CapacitiveSensor(SensorParams(seed=43)), y_true)
    assert not np.array_equal(other, first)


def test_quantization_rounds_to_the_nearest_step():
    step = 1e-9
    sensor = CapacitiveSensor(SensorParams(noise_rms_m=0.0, resolution_m=step,
                                           bandwidth_hz=math.inf))
    assert sensor.step(2.4e-9) == pytest.approx(2e-9, abs=1e-21)
    assert sensor.step(2.6e-9) == pytest.approx(3e-9, abs=1e-21)
    y_true = np.linspace(-3e-6, 3e-6, 1001) + 0.123e-9
    y = _measure(sensor, y_true)
    np.testing.assert_allclose(y / step, np.round(y / step), rtol=0.0, atol=1e-6)
    assert np.max(np.abs(y - y_true)) <= 0.5 * step * (1.0 + 1e-9)


def test_range_clamps_and_flags_saturation():
    sensor = CapacitiveSensor(SensorParams(**CLEAN, bandwidth_hz=math.inf))
    assert not sensor.saturated
    assert sensor.step(100e-6) == pytest.approx(75e-6)
    assert sensor.saturated
    assert sensor.step(10e-6) == pytest.approx(10e-6)
    assert not sensor.saturated
    assert sensor.step(-30e-6) == pytest.approx(-25e-6)
    assert sensor.saturated


def test_low_pass_step_response_is_the_analytic_exponential():
    params = SensorParams(**CLEAN, bandwidth_hz=500.0, offset_m=1e-7, dt=1e-4)
    sensor = CapacitiveSensor(params)
    y = _measure(sensor, np.full(50, 10e-6))
    tau = 1.0 / (2.0 * math.pi * 500.0)
    # Sample k closes the interval held since the step: t = (k + 1) dt.
    t = params.dt * np.arange(1, 51)
    np.testing.assert_allclose(y, 1e-7 + 10e-6 * (1.0 - np.exp(-t / tau)), rtol=1e-12)


def test_reset_settles_the_filter_at_a_displacement():
    sensor = CapacitiveSensor(SensorParams(**CLEAN, bandwidth_hz=100.0))
    sensor.reset(displacement=5e-6)
    assert sensor.output == pytest.approx(5e-6, rel=1e-12)
    np.testing.assert_allclose(_measure(sensor, np.full(20, 5e-6)), 5e-6, rtol=1e-12)
    with pytest.raises(ValueError):
        sensor.reset(math.nan)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_input_holds_the_last_measurement(bad):
    sensor = CapacitiveSensor(SensorParams(bandwidth_hz=1000.0))
    last = _measure(sensor, np.full(10, 3e-6))[-1]
    state = sensor.state.copy()
    assert sensor.step(bad) == last
    assert np.array_equal(sensor.state, state)


@pytest.mark.parametrize('changes', [
    {'noise_rms_m': -1e-9}, {'resolution_m': math.nan}, {'bandwidth_hz': 0.0},
    {'range_min_m': 1e-4}, {'seed': -1}, {'seed': 1.5}, {'dt': 0.0},
])
def test_invalid_parameters_are_rejected(changes):
    with pytest.raises(ValueError):
        SensorParams(**changes)
