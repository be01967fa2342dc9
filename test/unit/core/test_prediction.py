"""Tests of the setpoint prediction: exactness, accuracy, preview, refusals."""

import math

from hvi_ros.core.prediction import (
    extrapolation_weights, MAX_PREDICTION_HORIZON, MAX_PREDICTION_ORDER, SetpointPredictor,
)
import numpy as np
import pytest

DT = 1e-4


@pytest.mark.parametrize('order', range(MAX_PREDICTION_ORDER + 1))
@pytest.mark.parametrize('horizon', [0.0, 0.4, 1.0, 2.7])
def test_weights_extrapolate_like_a_fitted_polynomial(order, horizon):
    # Independent reference: numpy's least-squares polynomial through the
    # same points (exact interpolation for order + 1 points).
    rng = np.random.default_rng(order)
    values = rng.normal(size=order + 1)
    nodes = np.arange(-order, 1, dtype=float)
    expected = np.polyval(np.polyfit(nodes, values, order), horizon)
    assert extrapolation_weights(order, horizon) @ values == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize('order', range(MAX_PREDICTION_ORDER + 1))
def test_a_polynomial_setpoint_of_that_degree_is_predicted_exactly(order):
    predictor = SetpointPredictor(horizon=1.5, order=order)
    k = np.arange(40, dtype=float)
    setpoint = 1e-6 * (0.3 + 0.02 * k) ** order
    predicted = np.array([predictor.step(value) for value in setpoint])
    future = 1e-6 * (0.3 + 0.02 * (k + 1.5)) ** order
    np.testing.assert_allclose(predicted[order:], future[order:], rtol=1e-9, atol=1e-18)


def test_horizon_zero_passes_the_setpoint_through_bit_for_bit():
    predictor = SetpointPredictor(horizon=0.0, order=3)
    setpoint = np.random.default_rng(1).normal(size=200) * 1e-5
    assert [predictor.step(value) for value in setpoint] == list(setpoint)


@pytest.mark.parametrize('order, horizon', [(1, 1.0), (2, 1.0), (2, 0.7), (3, 2.0)])
def test_error_on_a_sine_follows_the_remainder_of_the_polynomial(order, horizon):
    # The paper's 60 Hz test at 10 kHz: amplitude 11.9 um.
    amplitude, omega = 11.9e-6, 2.0 * math.pi * 60.0
    t = np.arange(2000) * DT
    predictor = SetpointPredictor(horizon=horizon, order=order)
    predicted = np.array([predictor.step(value) for value in amplitude * np.sin(omega * t)])
    error = np.abs(predicted - amplitude * np.sin(omega * (t + horizon * DT)))[order:]
    # Lagrange remainder: h (h + 1) ... (h + order) / (order + 1)! times the
    # largest (order + 1)-th derivative, A (omega dt)^(order + 1).
    bound = (np.prod(horizon + np.arange(order + 1)) / math.factorial(order + 1)
             * amplitude * (omega * DT) ** (order + 1))
    assert error.max() <= bound * 1.01
    assert error.max() >= bound * 0.9


def test_the_first_setpoint_after_a_reset_fills_the_history():
    # No step from whatever came before: the first prediction is the setpoint.
    predictor = SetpointPredictor(horizon=1.0, order=2)
    for value in (1.0, 2.0, 3.0):
        predictor.step(value)
    predictor.reset()
    assert predictor.step(7.0) == 7.0
    # The parabola through 7, 7, 8 at one sample ahead, then the line 7, 8, 9.
    assert predictor.step(8.0) == pytest.approx(10.0)
    assert predictor.step(9.0) == pytest.approx(10.0)


def test_preview_is_used_instead_and_the_history_keeps_up():
    predictor = SetpointPredictor(horizon=1.0, order=1)
    assert predictor.step(1.0, preview=5.0) == 5.0
    # The previewed sample is remembered: the line through 1 and 2 at 3.
    assert predictor.step(2.0) == pytest.approx(3.0)


def test_a_non_finite_setpoint_is_returned_and_forgotten():
    predictor = SetpointPredictor(horizon=1.0, order=1)
    predictor.step(1.0)
    assert math.isnan(predictor.step(math.nan))
    assert math.isinf(predictor.step(math.inf, preview=2.0))
    assert predictor.step(2.0) == pytest.approx(3.0)


@pytest.mark.parametrize('kwargs, reason', [
    ({'horizon': -0.5}, 'horizon'), ({'horizon': MAX_PREDICTION_HORIZON + 1}, 'horizon'),
    ({'horizon': math.nan}, 'horizon'), ({'order': MAX_PREDICTION_ORDER + 1}, 'order'),
    ({'order': 1.5}, 'order'), ({'order': True}, 'order'), ({'horizon': '1'}, 'horizon'),
])
def test_bad_settings_are_refused_with_a_reason(kwargs, reason):
    with pytest.raises(ValueError, match=reason):
        SetpointPredictor(**kwargs)
