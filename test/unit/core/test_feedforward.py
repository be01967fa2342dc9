"""Tests of the feedforward compensators against the forward model."""

from hvi_ros.core import _jit, feedforward
from hvi_ros.core.bouc_wen import BoucWenParams, simulate_hysteresis, simulate_output
from hvi_ros.core.feedforward import InverseFeedforward, PaperFeedforward
import numpy as np
import pytest

STACK_LIKE = BoucWenParams.from_micrometres(0.266, -0.07764, 0.018003, 0.004771, 1.51)
PAPER_PRINTED = BoucWenParams.from_micrometres(0.148, -0.774, 0.1583, 0.042, 1.51)


def _setpoint(params, cycles=3, low=15.0, high=105.0, samples=167):
    phase = np.linspace(0.0, 2.0 * np.pi * cycles, cycles * samples + 1)
    return params.y0 + params.k_v * (low + (high - low) * 0.5 * (1.0 - np.cos(phase)))


def _run(compensator, setpoint, v_start):
    compensator.reset(v=v_start)
    return np.array([compensator.step(y) for y in setpoint])


@pytest.mark.parametrize('y0', [0.0, 2e-6])
def test_inverse_composed_with_the_model_is_the_identity(y0):
    params = STACK_LIKE.replace(y0=y0)
    y_d = _setpoint(params)
    v = _run(InverseFeedforward(params), y_d, 15.0)
    # A much finer forward integration is the independent reference; the
    # tolerance is the integrators' accuracy at their default sub-step (1e-6 of
    # the span, as for the forward model over a loop).
    y = simulate_output(v, params, v0=15.0, max_dv=1e-3)
    np.testing.assert_allclose(y, y_d, rtol=0, atol=1e-6 * np.ptp(y_d))


def test_inverse_tracks_its_own_model_state():
    y_d = _setpoint(STACK_LIKE)
    inverse = InverseFeedforward(STACK_LIKE)
    v = _run(inverse, y_d, 15.0)
    z = simulate_hysteresis(v, STACK_LIKE, v0=15.0)
    assert inverse.state[1] == pytest.approx(z[-1], abs=1e-6 * np.ptp(z))


def test_inverse_stays_within_limits_and_follows_the_clamped_voltage():
    y_d = _setpoint(STACK_LIKE, low=0.0, high=150.0)
    inverse = InverseFeedforward(STACK_LIKE, v_min=10.0, v_max=120.0)
    v = _run(inverse, y_d, 10.0)
    assert v.min() >= 10.0 and v.max() <= 120.0
    assert np.any(v == 120.0) and np.any(v == 10.0)
    # Where it is not clamped it is still exact, since its state followed
    # the voltage it actually commanded.
    y = simulate_output(v, STACK_LIKE, v0=10.0, max_dv=1e-3)
    free = (v > 10.0) & (v < 120.0)
    np.testing.assert_allclose(y[free], y_d[free], atol=1e-6 * np.ptp(y_d))


def test_inverse_refuses_a_non_monotone_model():
    with pytest.raises(ValueError, match='not monotone'):
        InverseFeedforward(PAPER_PRINTED)


@pytest.mark.parametrize('kind', [InverseFeedforward, PaperFeedforward])
def test_non_finite_setpoint_holds_the_last_voltage(kind):
    compensator = kind(STACK_LIKE)
    compensator.reset(v=15.0)
    v = compensator.step(STACK_LIKE.k_v * 40.0)
    for bad in (float('nan'), float('inf'), -float('inf')):
        assert compensator.step(bad) == v
    assert np.isfinite(compensator.step(STACK_LIKE.k_v * 41.0))


def test_paper_feedforward_is_eq_18_and_worse_than_the_inverse():
    y_d = _setpoint(STACK_LIKE)
    v_paper = _run(PaperFeedforward(STACK_LIKE), y_d, 15.0)
    # Eq. (18): the observer runs on the reference voltage v_r = y_d / k_v.
    v_r = y_d / STACK_LIKE.k_v
    z_hat = simulate_hysteresis(v_r, STACK_LIKE, v0=15.0)
    np.testing.assert_allclose(v_paper, v_r - z_hat / STACK_LIKE.k_v, rtol=1e-12)
    open_loop = np.abs(simulate_output(v_r, STACK_LIKE, v0=15.0) - y_d).max()
    paper = np.abs(simulate_output(v_paper, STACK_LIKE, v0=15.0) - y_d).max()
    assert 1e-3 * open_loop > 1e-9 * np.ptp(y_d)
    assert paper < 0.5 * open_loop


def test_with_prediction_the_inverse_gives_the_next_setpoint():
    # The model as a plant that shows a held voltage one sample later: the
    # output at sample k + 1 is the model's at v[k]. Predicting one sample
    # ahead, the inverse makes that the setpoint of sample k + 1, up to the
    # prediction's own error (its remainder for a 3-cycle sine of 501
    # samples, order 2: about 3e-5 of the span).
    y_d = _setpoint(STACK_LIKE)
    y_next = {}
    for horizon in (0.0, 1.0):
        v = _run(InverseFeedforward(STACK_LIKE, prediction_samples=horizon), y_d, 15.0)
        y_next[horizon] = simulate_output(v, STACK_LIKE, v0=15.0, max_dv=1e-3)[:-1] - y_d[1:]
    span = np.ptp(y_d)
    assert np.abs(y_next[1.0][2:]).max() < 1e-4 * span
    # Without prediction the output is one sample late: the setpoint's step.
    assert np.abs(y_next[0.0]).max() > 0.9 * np.abs(np.diff(y_d)).max()


@pytest.mark.parametrize('kind', [InverseFeedforward, PaperFeedforward])
def test_preview_replaces_the_prediction(kind):
    y_d = _setpoint(STACK_LIKE)
    predicted = kind(STACK_LIKE, prediction_samples=1.0)
    previewed = kind(STACK_LIKE, prediction_samples=1.0)
    exact = kind(STACK_LIKE)
    for compensator in (predicted, previewed, exact):
        compensator.reset(v=15.0)
    for now, ahead in zip(y_d[:-1], y_d[1:]):
        # The preview is the setpoint one sample ahead: what a compensator
        # without prediction would invert one sample later.
        assert previewed.step(now, preview=ahead) == exact.step(ahead)
        predicted.step(now)
    assert previewed.voltage != predicted.voltage


@pytest.mark.parametrize('bad', [(150.0, 0.0), (float('nan'), 150.0), (0.0, float('inf'))])
def test_invalid_limits_are_refused(bad):
    with pytest.raises(ValueError, match='v_min'):
        PaperFeedforward(STACK_LIKE, *bad)


@pytest.mark.parametrize('y_d, limit', [(1.0, 120.0), (-1.0, 10.0)])
def test_a_setpoint_far_beyond_reach_gives_the_limit_at_a_bounded_cost(monkeypatch, y_d, limit):
    """1 m: the limit and the model's state there, without integrating the inverse to 1 m."""
    monkeypatch.setattr(_jit, '_compile', False)  # to count the Python sub-steps
    steps = []
    integrate = feedforward.integrate_branch.py_func
    monkeypatch.setattr(feedforward, 'integrate_branch', lambda *args: (
        steps.append(args[2]), integrate(*args))[1])
    inverse = InverseFeedforward(STACK_LIKE, v_min=10.0, v_max=120.0)
    inverse.reset(v=60.0)
    assert inverse.step(y_d) == limit
    z = simulate_hysteresis(np.array([limit]), STACK_LIKE, v0=60.0, max_dv=1e-3)[-1]
    assert inverse.state[1] == pytest.approx(z, abs=1e-6 * STACK_LIKE.k_v * 110.0)
    assert sum(steps) < 10_000
