"""The delay rule's integral gain and the margins of a PI around a delay."""

import math

from hvi_ros.core.gain_rule import (
    estimated_loop_delay, integral_gain_for_delay, LOCKSTEP_LOOP_DELAY_SAMPLES, loop_margins,
    REALTIME_LOOP_DELAY,
)
from hvi_ros.core.pi import PIController, PIParams
from hvi_ros.core.presets import DEFAULT_PI
import numpy as np
import pytest


def test_the_rule_gives_the_tuned_gain_in_lockstep_at_10_khz():
    rate = 10000.0
    assert integral_gain_for_delay(estimated_loop_delay('lockstep', rate), 1.0 / rate) == (
        DEFAULT_PI.i)


@pytest.mark.parametrize('rate', [100.0, 500.0, 1000.0, 2000.0, 10000.0])
def test_the_gain_times_the_loop_time_is_kept(rate):
    delay = estimated_loop_delay('realtime', rate)
    samples, seconds = REALTIME_LOOP_DELAY
    assert delay == pytest.approx(samples / rate + seconds)
    tuned = DEFAULT_PI.i * (LOCKSTEP_LOOP_DELAY_SAMPLES + 1.0) * 1e-4
    assert integral_gain_for_delay(delay, 1.0 / rate) * (delay + 1.0 / rate) == (
        pytest.approx(tuned, rel=1e-12))


@pytest.mark.parametrize('delay, period', [(-1e-3, 1e-3), (math.nan, 1e-3), (1e-3, 0.0)])
def test_the_rule_refuses_a_bad_delay_or_period(delay, period):
    with pytest.raises(ValueError):
        integral_gain_for_delay(delay, period)


@pytest.mark.parametrize('i, tau', [(100.0, 2e-3), (300.0, 3e-3), (50.0, 10e-3)])
def test_an_integrator_around_a_delay_has_its_textbook_margins(i, tau):
    # i/s exp(-s tau): the gain is 1 at w = i, where the phase is -90 deg - i tau; the phase
    # is -180 deg at w = pi / (2 tau), where the gain is 2 i tau / pi.
    period = 1e-5
    phase, gain = loop_margins(0.0, i, tau - period, period)
    assert phase == pytest.approx(90.0 - math.degrees(i * tau), abs=0.05)
    assert gain == pytest.approx(math.pi / (2.0 * i * tau), rel=1e-3)


def test_margins_without_a_crossing():
    assert loop_margins(0.0, 0.0, 1e-3, 1e-3) == (math.inf, math.inf)
    phase, gain = loop_margins(0.5, 0.0, 1e-3, 1e-3)
    assert phase == math.inf and gain == pytest.approx(2.0, rel=1e-3)
    phase, gain = loop_margins(0.3, 1e5, 1e-3, 1e-3)  # above 1 up to Nyquist
    assert phase == -math.inf and gain < 1.0


def _settles(p, i, delay_samples, rate, samples=4000):
    """Step the PI around a unit gain and a whole-sample delay; True if the error decays."""
    pi = PIController(PIParams(p=p, i=i, dt=1.0 / rate))
    drives = [0.0] * delay_samples
    errors = []
    for _ in range(samples):
        error = 1.0 - drives[-delay_samples]
        drives.append(pi.step(error))
        errors.append(abs(error))
    late = np.max(errors[-samples // 4:])
    return late < 1e-3


@pytest.mark.parametrize('rate, delay_samples', [(1000.0, 2), (1000.0, 4), (500.0, 1),
                                                 (2000.0, 6)])
def test_the_rule_and_the_margin_predict_a_simulated_loop(rate, delay_samples):
    """
    Check the model against a simulated discrete loop.

    It settles with the rule's gain, and oscillates a little beyond the model's gain margin.
    """
    # The drive of sample k reaches the error of sample k + delay_samples.
    delay = (delay_samples - 1) / rate
    i = integral_gain_for_delay(delay, 1.0 / rate)
    assert _settles(DEFAULT_PI.p, i, delay_samples, rate)
    _, gain = loop_margins(DEFAULT_PI.p, i, delay, 1.0 / rate)
    assert 1.5 < gain < 3.0
    assert not _settles(DEFAULT_PI.p * gain * 1.3, i * gain * 1.3, delay_samples, rate)
    assert _settles(DEFAULT_PI.p * gain * 0.7, i * gain * 0.7, delay_samples, rate)


@pytest.mark.parametrize('rate, delay_samples', [(1000.0, 2), (1000.0, 3), (500.0, 2),
                                                 (2000.0, 4), (2000.0, 6)])
def test_the_rule_removes_an_offset_step_within_seven_loop_times(rate, delay_samples):
    delay = (delay_samples - 1) / rate
    pi = PIController(PIParams(p=DEFAULT_PI.p, i=integral_gain_for_delay(delay, 1.0 / rate),
                               dt=1.0 / rate))
    drives, errors = [0.0] * delay_samples, []
    for _ in range(2000):
        errors.append(1.0 - drives[-delay_samples])
        drives.append(pi.step(errors[-1]))
    settled = np.flatnonzero(np.abs(errors) > 0.02)[-1] + 1
    assert settled <= 7.0 * (delay + 1.0 / rate) * rate
