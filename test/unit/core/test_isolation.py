"""Tests of the outer isolation loop's model and measurements, against closed forms."""

import math

from hvi_ros.core.isolation import (
    attenuation_db, fit_tones, IsolationLaw, PassiveStage, PassiveStageParams, response_delay,
    transmissibility,
)
import numpy as np
import pytest

DT = 0.01


def test_fit_tones_on_a_grid_of_whole_periods_is_the_dft():
    t = np.arange(800) * DT
    y = 3.0 + 2.0 * np.sin(2 * np.pi * 0.5 * t + 0.3) + 0.5 * np.cos(2 * np.pi * 2.0 * t)
    y += 0.1 * np.random.default_rng(0).standard_normal(t.size)
    offset, phasors = fit_tones(t, y, [0.5, 2.0])
    spectrum = 2.0 * np.fft.rfft(y) / t.size
    frequencies = np.fft.rfftfreq(t.size, DT)
    dft = np.array([spectrum[np.argmin(np.abs(frequencies - f))] for f in (0.5, 2.0)])
    np.testing.assert_allclose(phasors, dft, rtol=1e-9)
    assert offset == pytest.approx(np.mean(y), rel=1e-9)


def test_fit_tones_recovers_tones_from_irregular_times():
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.0, 5.0, 400))
    y = 1e-6 * np.sin(2 * np.pi * 1.0 * t) + 0.2e-6 * np.cos(2 * np.pi * 2.2 * (t - t[0])) + 2e-5
    offset, phasors = fit_tones(t, y, [1.0, 1.4, 2.2])
    np.testing.assert_allclose(np.abs(phasors), [1e-6, 0.0, 0.2e-6], atol=1e-15)
    assert phasors[2] == pytest.approx(0.2e-6, abs=1e-15)
    assert offset == pytest.approx(2e-5, rel=1e-12)


def test_fit_tones_needs_enough_samples():
    with pytest.raises(ValueError, match='one size'):
        fit_tones(np.arange(4.0), np.arange(4.0), [1.0, 2.0])


@pytest.mark.parametrize('frequency', [0.5, 2.0, 4.0, 10.0])
def test_passive_stage_transmits_a_tone_by_its_transmissibility(frequency):
    stage = PassiveStage(PassiveStageParams(2.0, 0.1, DT))
    stage.reset(20e-6)
    t = np.arange(4000) * DT
    w = 20e-6 + 1e-6 * np.sin(2 * np.pi * frequency * t)
    x_p = np.array([stage.step(value) for value in w])
    half = t.size // 2
    _, (phasor,) = fit_tones(t[half:], x_p[half:], [frequency])
    # The held input lags by half a sample on average; at 10 Hz that is 2 % of the tone.
    assert abs(phasor) == pytest.approx(
        1e-6 * transmissibility(frequency, 2.0, 0.1), rel=0.01 + math.pi * frequency * DT ** 2)


def test_passive_stage_rests_where_its_base_stands():
    stage = PassiveStage(PassiveStageParams(2.0, 0.1, DT))
    stage.reset(20e-6)
    assert [stage.step(20e-6) for _ in range(3)] == pytest.approx([20e-6] * 3, rel=1e-12)


def test_transmissibility_has_its_closed_form_peak():
    zeta = 0.1
    # At the natural frequency |T| = sqrt(1 + (2 zeta)^2) / (2 zeta).
    assert transmissibility(2.0, 2.0, zeta) == pytest.approx(
        math.sqrt(1.0 + 4 * zeta ** 2) / (2 * zeta))


def _cancel(horizon, delay, gain=1.0, frequency=2.0):
    """Cancel a tone through legs that follow the command `delay` samples late."""
    law = IsolationLaw(horizon, order=2)
    t = np.arange(1000) * DT
    floor = 1e-6 * np.sin(2 * np.pi * frequency * t)
    commands = np.array([law.step(value) for value in floor])
    legs = gain * np.concatenate([np.zeros(delay), commands[:-delay]])
    half = t.size // 2
    _, (residual,) = fit_tones(t[half:], (floor + legs)[half:], [frequency])
    return abs(residual) / 1e-6


def test_the_law_cancels_a_latency_it_predicts():
    exact = 2 * math.sin(math.pi * 2.0 * 3 * DT)  # |1 - exp(-j w tau)|, tau = 3 samples
    assert _cancel(0.0, 3) == pytest.approx(exact, rel=1e-3)
    # A quadratic predictor leaves h (h + 1) (h + 2) / 3! (w dt)^3 (see hvi_ros.core.prediction).
    assert _cancel(3.0, 3) == pytest.approx(3 * 4 * 5 / 6 * (2 * math.pi * 2.0 * DT) ** 3,
                                            rel=0.05)


def test_the_law_cannot_cancel_what_the_legs_get_wrong():
    # Legs at 71 % of their command leave 29 % of the floor, whatever the prediction.
    assert _cancel(3.0, 3, gain=0.71) == pytest.approx(0.29, abs=0.01)


def test_the_law_limits_its_command():
    law = IsolationLaw(0.0, max_command=1e-6)
    assert law.step(5e-6) == -1e-6 and law.step(-5e-6) == 1e-6


def test_response_delay_reads_a_latency_from_phasors():
    frequencies = np.array([0.5, 1.0, 2.0])
    command = np.array([1.0, 0.5j, -0.3])
    response = -0.9 * command * np.exp(-2j * np.pi * frequencies * 0.023)
    # The response is inverted: compare it with the negated command.
    assert response_delay(-command, response, frequencies) == pytest.approx(0.023)


def test_attenuation_is_in_decibels():
    np.testing.assert_allclose(attenuation_db([0.1, 1.0], [1.0, 1.0]), [-20.0, 0.0])
