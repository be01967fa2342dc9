"""Tests of the PI controller: analytic responses, anti-windup, robustness."""

import math

from hvi_ros.core.pi import ANTIWINDUP_STRATEGIES, PIController, PIParams
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

DT = 1e-4
AMPLIFIER = {'u_clamp_min': 0.0, 'u_clamp_max': 150.0}


def _gain_loop(controller, setpoints, u_start=0.0):
    """
    Close the loop around a pure-gain plant ``y = k u`` sampled with delay.

    The error in volts is ``(y_d - y) / k``, so ``k`` drops out: with the
    setpoint in volts, ``e[k] = r[k] - u[k-1]``.
    """
    commands = []
    u = u_start
    for r in setpoints:
        u = controller.step(r - u)
        commands.append(u)
    return np.array(commands)


@pytest.mark.parametrize('strategy', ANTIWINDUP_STRATEGIES)
def test_p_only_is_a_gain_plus_feedforward(strategy):
    pi = PIController(PIParams(p=0.7, i=0.0, antiwindup_strategy=strategy, dt=DT))
    for error, feedforward in ((1.5, 0.0), (-2.0, 30.0), (0.25, -4.0)):
        assert pi.step(error, feedforward) == pytest.approx(0.7 * error + feedforward)
    assert pi.integral == 0.0


@pytest.mark.parametrize('strategy', ANTIWINDUP_STRATEGIES)
def test_i_only_ramps_with_a_constant_error(strategy):
    gain, error = 800.0, 0.5
    pi = PIController(PIParams(p=0.0, i=gain, antiwindup_strategy=strategy, dt=DT))
    u = np.array([pi.step(error) for _ in range(200)])
    # Sample k uses the integral of the k errors before it: u = i e t_k.
    np.testing.assert_allclose(u, gain * error * DT * np.arange(200), rtol=1e-12, atol=1e-15)
    assert pi.integral == pytest.approx(gain * error * DT * 200, rel=1e-12)


def test_integral_stays_within_its_clamps():
    pi = PIController(PIParams(p=0.0, i=1000.0, i_clamp_min=-2.0, i_clamp_max=3.0,
                               antiwindup_strategy='none', dt=DT))
    for error in [10.0] * 100 + [-10.0] * 200:
        pi.step(error)
        assert -2.0 <= pi.integral <= 3.0
    assert pi.integral == -2.0


def _windup_run(strategy):
    """Ask for 200 V (above the 150 V limit) for 50 ms, then return to 100 V."""
    pi = PIController(PIParams(p=0.3, i=500.0, antiwindup_strategy=strategy, dt=DT,
                               **AMPLIFIER))
    commands = _gain_loop(pi, np.r_[np.full(500, 200.0), np.full(1500, 100.0)])
    assert np.all(commands[400:500] == 150.0)
    return commands[500:]


def _recovery(after, target=100.0):
    """Return the samples still at the limit, the largest excursion and the IAE [V s]."""
    return (int(np.argmax(after < 150.0)), float(after[1:].max() - target),
            float(np.abs(after - target).sum() * DT))


def test_antiwindup_recovers_like_a_loop_that_never_wound_up():
    # Reference: the same loop at rest at the limit (no windup) asked for 100 V.
    fresh = PIController(PIParams(p=0.3, i=500.0, antiwindup_strategy='none', dt=DT,
                                  **AMPLIFIER))
    fresh.reset(integral=150.0)
    _, ideal_excursion, ideal_iae = _recovery(_gain_loop(fresh, np.full(1500, 100.0), 150.0))
    for strategy in ('back_calculation', 'conditional_integration'):
        samples_at_limit, excursion, iae = _recovery(_windup_run(strategy))
        assert samples_at_limit <= 2, strategy
        assert excursion <= ideal_excursion + 1.0, strategy
        assert iae <= 1.1 * ideal_iae, strategy
    samples_at_limit, excursion, iae = _recovery(_windup_run('none'))
    # Without anti-windup the integral wound up by ~1200 V and unwinds at
    # i dt |e| = 2.5 V per sample: hundreds of samples stuck at the limit.
    assert samples_at_limit > 300
    assert excursion == pytest.approx(50.0)
    assert iae > 10.0 * ideal_iae


def test_conditional_integration_uses_the_side_of_the_limit():
    # Clamped at a lower limit of 10 V by a positive unclamped command: an
    # error pushing further down must not integrate, whatever the sign of u.
    pi = PIController(PIParams(p=0.0, i=1000.0, u_clamp_min=10.0, u_clamp_max=150.0,
                               antiwindup_strategy='conditional_integration', dt=DT))
    for _ in range(50):
        assert pi.step(-1.0, feedforward=5.0) == 10.0
        assert pi.saturated
    assert pi.integral == 0.0
    pi.step(1.0, feedforward=5.0)
    assert pi.integral == pytest.approx(1000.0 * DT)


def test_the_window_of_a_sample_clamps_and_the_antiwindup_sees_it():
    # An I-only controller held in a window at 5 V by back-calculation with
    # T_t = dt: each sample bleeds the whole excess, so the integral stays
    # one integration step above the window, whatever the duration.
    pi = PIController(PIParams(p=0.0, i=1000.0, antiwindup_strategy='back_calculation',
                               dt=DT, **AMPLIFIER))
    pi.reset(integral=5.0)
    for _ in range(200):
        assert pi.step(10.0, low=-math.inf, high=5.0) == 5.0
    assert pi.saturated
    assert pi.integral == pytest.approx(5.0 + 1000.0 * 10.0 * DT)
    # Without a window the same run integrates freely: 200 steps of 1 V.
    free = PIController(PIParams(p=0.0, i=1000.0, dt=DT))
    free.reset(integral=5.0)
    for _ in range(200):
        free.step(10.0)
    assert free.integral == pytest.approx(205.0)


def test_a_window_outside_the_command_clamps_gives_way_to_them():
    pi = PIController(PIParams(p=1.0, i=0.0, dt=DT, **AMPLIFIER))
    assert pi.step(100.0, 100.0, low=170.0, high=180.0) == 150.0
    assert pi.step(-100.0, 0.0, low=-20.0, high=-10.0) == 0.0
    assert pi.step(10.0, 100.0, low=20.0, high=105.0) == 105.0


def test_back_calculation_default_tracking_time_constant():
    assert PIParams(p=0.3, i=500.0).effective_tracking_time_constant == pytest.approx(6e-4)
    assert PIParams(p=0.3, i=500.0, tracking_time_constant=2e-3) \
        .effective_tracking_time_constant == 2e-3
    # Never below one sample, also for an I-only controller.
    assert PIParams(p=0.0, i=500.0, dt=DT).effective_tracking_time_constant == DT


def test_set_params_keeps_the_command_continuous():
    error, feedforward = 0.8, 20.0
    pi = PIController(PIParams(p=0.2, i=400.0, dt=DT, **AMPLIFIER))
    before = [pi.step(error, feedforward) for _ in range(50)]
    pi.set_params(PIParams(p=0.9, i=1500.0, dt=DT, **AMPLIFIER))
    after = [pi.step(error, feedforward) for _ in range(50)]
    # The first new command continues the old ramp; the new ramp follows.
    assert after[0] - before[-1] == pytest.approx(400.0 * error * DT, rel=1e-9)
    np.testing.assert_allclose(np.diff(after), 1500.0 * error * DT, rtol=1e-9)


def test_set_params_clamps_the_integral_into_new_limits():
    pi = PIController(PIParams(p=0.0, i=1000.0, dt=DT))
    for _ in range(100):
        pi.step(10.0)
    pi.set_params(PIParams(p=0.0, i=1000.0, i_clamp_min=-1.0, i_clamp_max=1.0, dt=DT))
    assert pi.integral == 1.0


def test_hold_does_not_integrate():
    pi = PIController(PIParams(p=0.5, i=1000.0, dt=DT))
    pi.step(2.0)
    integral = pi.integral
    assert pi.step(3.0, 10.0, integrate=False) == pytest.approx(10.0 + 1.5 + integral)
    assert pi.integral == integral


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_hold_the_last_command(bad):
    pi = PIController(PIParams(p=0.5, i=1000.0, dt=DT, **AMPLIFIER))
    last = pi.step(2.0, 40.0)
    integral = pi.integral
    assert pi.step(bad, 40.0) == last
    assert pi.step(1.0, bad) == last
    assert pi.integral == integral


_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf, -math.inf]))


@settings(max_examples=200, deadline=None)
@given(samples=st.lists(st.tuples(_VALUES, _VALUES, st.booleans()), max_size=60),
       strategy=st.sampled_from(ANTIWINDUP_STRATEGIES),
       i_clamp=st.sampled_from([math.inf, 50.0]))
def test_command_is_always_finite_and_within_its_clamps(samples, strategy, i_clamp):
    pi = PIController(PIParams(p=0.4, i=800.0, i_clamp_min=-i_clamp, i_clamp_max=i_clamp,
                               antiwindup_strategy=strategy, dt=DT, **AMPLIFIER))
    for error, feedforward, integrate in samples:
        u = pi.step(error, feedforward, integrate)
        assert math.isfinite(u) and 0.0 <= u <= 150.0
        assert math.isfinite(pi.integral)


@pytest.mark.parametrize('changes', [
    {'p': -0.1}, {'i': math.nan}, {'i_clamp_min': 1.0, 'i_clamp_max': 0.0},
    {'u_clamp_max': math.nan}, {'u_clamp_min': 200.0, 'u_clamp_max': 150.0},
    {'antiwindup_strategy': 'clamping'}, {'tracking_time_constant': -1.0}, {'dt': 0.0},
])
def test_invalid_parameters_are_rejected(changes):
    with pytest.raises(ValueError):
        PIParams(**{'p': 0.3, 'i': 500.0, **changes})
