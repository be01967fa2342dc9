"""Tests of the isolation measurements and model."""

from hvi_ros.core.isolation import fit_tones
import numpy as np
import pytest


def test_fit_tones_on_a_grid_of_whole_periods_is_the_dft():
    t = np.arange(800) / 100.0
    y = 3.0 + 2.0 * np.sin(2 * np.pi * 0.5 * t + 0.3) + 0.5 * np.cos(2 * np.pi * 2.0 * t)
    y += 0.1 * np.random.default_rng(0).standard_normal(t.size)
    offset, amplitudes = fit_tones(t, y, [0.5, 2.0])
    spectrum = 2.0 * np.abs(np.fft.rfft(y)) / t.size
    frequencies = np.fft.rfftfreq(t.size, 0.01)
    dft = [spectrum[np.argmin(np.abs(frequencies - f))] for f in (0.5, 2.0)]
    np.testing.assert_allclose(amplitudes, dft, rtol=1e-9)
    assert offset == pytest.approx(np.mean(y), rel=1e-9)


def test_fit_tones_recovers_tones_from_irregular_times():
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.0, 5.0, 400))
    y = 1e-6 * np.sin(2 * np.pi * 1.0 * t) + 0.2e-6 * np.sin(2 * np.pi * 2.2 * t + 1.0) + 2e-5
    offset, amplitudes = fit_tones(t, y, [1.0, 1.4, 2.2])
    np.testing.assert_allclose(amplitudes, [1e-6, 0.0, 0.2e-6], atol=1e-15)
    assert offset == pytest.approx(2e-5, rel=1e-12)


def test_fit_tones_needs_enough_samples():
    with pytest.raises(ValueError, match='one size'):
        fit_tones(np.arange(4.0), np.arange(4.0), [1.0, 2.0])
