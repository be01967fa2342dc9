"""Tests of the tracking and hysteresis metrics against analytic cases."""

import math

from hvi_ros.core.metrics import (
    hysteresis_width, hysteresis_width_pct, max_error, nonlinearity_pct, rms_error, summarize,
    tracking_metrics,
)
import numpy as np
import pytest


def _cycles(count=3, samples_per_cycle=4000):
    return np.arange(count * samples_per_cycle) * (2.0 * math.pi / samples_per_cycle)


def test_constant_offset_error():
    y_d = np.linspace(0.0, 20e-6, 501)
    y_a = y_d + 0.3e-6
    assert max_error(y_d, y_a) == pytest.approx(0.3e-6, rel=1e-9)
    assert rms_error(y_d, y_a) == pytest.approx(0.3e-6, rel=1e-9)
    assert nonlinearity_pct(y_d, y_a) == pytest.approx(0.3 / 20.3 * 100.0, rel=1e-9)


def test_sinusoidal_error_has_rms_a_over_sqrt_2():
    phase = _cycles()
    amplitude = 0.05e-6
    y_d = 10e-6 * (1.0 - np.cos(phase))
    y_a = y_d + amplitude * np.sin(7.0 * phase)
    assert rms_error(y_d, y_a) == pytest.approx(amplitude / math.sqrt(2.0), rel=1e-9)
    assert max_error(y_d, y_a) == pytest.approx(amplitude, rel=1e-6)


def test_nonlinearity_is_relative_to_the_largest_actual_displacement():
    # Table 1, first row: 2.813 um of error for about 25 um of displacement.
    y_a = np.array([0.0, 12.0e-6, 25.0e-6, 12.0e-6])
    y_d = y_a - np.array([0.0, 2.813e-6, 0.0, -1e-6])
    assert nonlinearity_pct(y_d, y_a) == pytest.approx(2.813 / 25.0 * 100.0)


@pytest.mark.parametrize('phi', [0.05, 0.4, 1.2])
def test_ellipse_width_is_twice_the_sine_of_the_phase_lag(phi):
    phase = _cycles()
    v = 40.0 + 30.0 * np.sin(phase)
    y = 5e-6 * np.sin(phase + phi)
    # Rising branch: y/B = s cos(phi) + sqrt(1 - s^2) sin(phi), falling: minus
    # the root, with s the normalised input; the gap peaks at 2 B sin(phi).
    assert hysteresis_width(v, y) == pytest.approx(2.0 * 5e-6 * math.sin(phi), rel=1e-5)
    assert hysteresis_width_pct(v, y) == pytest.approx(100.0 * math.sin(phi), rel=1e-5)


def test_single_valued_curve_has_no_width():
    phase = _cycles(count=2)
    v = 75.0 * (1.0 - np.cos(phase))
    y = 1e-9 * v ** 2
    assert hysteresis_width(v, y) < 1e-6 * np.ptp(y)


def test_summarize_collects_the_metrics():
    phase = _cycles()
    v = 45.0 - 45.0 * np.cos(phase)
    y_d = 0.2e-6 * v
    y_a = 0.2e-6 * 45.0 * (1.0 - np.cos(phase + 0.1)) + 1e-6
    summary = summarize(y_d, y_a)
    assert set(summary) == {'max_error_m', 'nonlinearity_pct', 'rms_error_m'}
    assert summary['max_error_m'] == max_error(y_d, y_a)
    assert summary['nonlinearity_pct'] == nonlinearity_pct(y_d, y_a)
    assert summary['rms_error_m'] == rms_error(y_d, y_a)
    with_loop = summarize(y_d, y_a, v=v)
    assert with_loop['hysteresis_width_m'] == pytest.approx(2 * 9e-6 * math.sin(0.1), rel=1e-5)
    assert all(isinstance(value, float) for value in with_loop.values())


def test_a_lag_at_the_same_instant_is_error():
    # A sine that lags its setpoint by one sample of 10 kHz at 60 Hz: the
    # same-instant error is 2 A sin(omega dt / 2), about A omega dt.
    amplitude, omega, dt = 12e-6, 2 * math.pi * 60.0, 1e-4
    t = np.arange(2000) * dt
    y_d = 15e-6 + amplitude * np.sin(omega * t)
    y_a = 15e-6 + amplitude * np.sin(omega * (t - dt))
    expected = 2 * amplitude * math.sin(omega * dt / 2)
    assert max_error(y_d, y_a) == pytest.approx(expected, rel=1e-4)
    assert rms_error(y_d, y_a) == pytest.approx(expected / math.sqrt(2), rel=1e-3)


def test_tracking_metrics_of_the_true_and_the_measured_output():
    phase = _cycles()
    y_d = 10e-6 * (1.0 - np.cos(phase))
    y_true = y_d + 0.1e-6 * np.sin(phase)
    y_measured = y_true + 0.02e-6 * np.cos(3 * phase)
    metrics = tracking_metrics(y_d, y_true, y_measured)
    assert metrics['true'] == summarize(y_d, y_true)
    assert metrics['measured'] == summarize(y_d, y_measured)
    assert metrics['true']['max_error_m'] == pytest.approx(0.1e-6, rel=1e-4)
    with pytest.raises(ValueError, match='lengths differ'):
        tracking_metrics(y_d, y_true, y_measured[1:])


@pytest.mark.parametrize('function', [max_error, nonlinearity_pct, rms_error, summarize])
@pytest.mark.parametrize('y_d, y_a', [
    ([1.0, 2.0], [1.0, 2.0, 3.0]),
    ([], []),
    ([1.0, math.nan], [1.0, 2.0]),
    ([1.0, 2.0], [1.0, math.inf]),
])
def test_bad_tracking_input_is_rejected(function, y_d, y_a):
    with pytest.raises(ValueError):
        function(y_d, y_a)


def test_nonlinearity_needs_a_positive_peak():
    with pytest.raises(ValueError, match='max'):
        nonlinearity_pct([0.0, -1.0], [0.0, -2.0])


@pytest.mark.parametrize('v, y, bins', [
    (np.linspace(0.0, 1.0, 50), np.linspace(0.0, 1.0, 50), 100),
    ([0.0, 1.0, 2.0, 1.0, 0.0], [0.0, 1.0, 2.0, math.nan, 0.0], 100),
    ([0.0, 1.0, 2.0, 1.0], [0.0, 1.0, 2.0], 100),
    ([0.0, 1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0], np.arange(8.0), 1),
    ([0.0, 1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0], np.arange(8.0), 10.5),
    # Rising over 1..2 and falling over -10..-12: no common input.
    ([0.0, 1.0, 2.0, -10.0, -11.0, -12.0], np.arange(6.0), 100),
])
def test_bad_loop_input_is_rejected(v, y, bins):
    with pytest.raises(ValueError):
        hysteresis_width(v, y, bins)


def test_width_pct_needs_a_varying_output():
    with pytest.raises(ValueError, match='span'):
        hysteresis_width_pct(np.sin(_cycles()), np.zeros(_cycles().size))
