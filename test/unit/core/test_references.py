"""Tests of the reference signals against their analytic values."""

import math

from hvi_ros.core.references import (
    chirp, make_reference, multisine, paper_test_voltage, Reference, REFERENCE_KINDS,
    schroeder_phases, sine, steps, triangle,
)
import numpy as np
import pytest
import scipy.integrate


def test_sine_peaks_and_zeros():
    f = 50.0
    t = np.array([0.0, 0.25, 0.5, 0.75]) / f
    np.testing.assert_allclose(sine(t, 2.0, 1.0, f), [1.0, 3.0, 1.0, -1.0], atol=1e-12)
    assert sine(0.0, 2.0, phase=0.5 * math.pi) == pytest.approx(2.0)
    assert isinstance(sine(0.1, 1.0), float)


def test_triangle_corners_and_constant_slope():
    f, amplitude, offset = 2.0, 3.0, 1.0
    corners = np.array([0.0, 0.25, 0.5, 0.75, 1.0]) / f
    np.testing.assert_allclose(triangle(corners, amplitude, offset, f),
                               [1.0, 4.0, 1.0, -2.0, 1.0], atol=1e-12)
    rising = np.linspace(-0.2, 0.2, 41) / f
    slope = np.diff(triangle(rising, amplitude, offset, f)) / np.diff(rising)
    np.testing.assert_allclose(slope, 4.0 * amplitude * f, rtol=1e-9)


def test_steps_hold_each_level_and_cycle():
    levels = [0.0, 5e-6, 10e-6]
    # Sample times computed as k dt land on the boundaries (0.3 / 0.1 < 3 in floats).
    t = np.arange(62) * 0.01
    expected = np.array(levels)[(np.arange(62) // 10) % 3]
    np.testing.assert_allclose(steps(t, levels, 0.1), expected)


def _sweep_frequency(t, f0, f1, duration, method):
    inside = np.clip(t, 0.0, duration) / duration
    if method == 'linear':
        return f0 + (f1 - f0) * inside
    return f0 * (f1 / f0) ** inside


@pytest.mark.parametrize('method', ['linear', 'logarithmic'])
def test_chirp_instantaneous_frequency_is_the_sweep(method):
    f0, f1, duration, h = 10.0, 1000.0, 2.0, 1e-8
    t = np.linspace(-0.5, 3.0, 20001)
    y = chirp(t, 1.0, 0.0, f0, f1, duration, method)
    slope = (chirp(t + h, 1.0, 0.0, f0, f1, duration, method)
             - chirp(t - h, 1.0, 0.0, f0, f1, duration, method)) / (2.0 * h)
    # y = sin(phase), so phase' = |y'| / |cos(phase)|; well conditioned where |y| < 0.5.
    usable = np.abs(y) < 0.5
    measured = np.abs(slope[usable]) / np.sqrt(1.0 - y[usable] ** 2) / (2.0 * math.pi)
    np.testing.assert_allclose(measured,
                               _sweep_frequency(t[usable], f0, f1, duration, method),
                               rtol=1e-5)


@pytest.mark.parametrize('method', ['linear', 'logarithmic'])
def test_chirp_phase_is_the_integral_of_the_frequency(method):
    f0, f1, duration = 5.0, 45.0, 1.0
    t = np.linspace(-0.5, 1.5, 200001)
    frequency = _sweep_frequency(t, f0, f1, duration, method)
    cycles = scipy.integrate.cumulative_trapezoid(frequency, t, initial=0.0)
    cycles -= np.interp(0.0, t, cycles)
    np.testing.assert_allclose(chirp(t, 2.0, 1.0, f0, f1, duration, method),
                               1.0 + 2.0 * np.sin(2.0 * math.pi * cycles), atol=1e-6)


def _crest_factor(y):
    return np.max(np.abs(y)) / np.sqrt(np.mean(y ** 2))


def test_schroeder_phases_lower_the_crest_factor():
    count = 16
    frequencies = 10.0 * np.arange(1, count + 1)
    amplitudes = np.ones(count)
    t = np.arange(0.0, 0.1, 1e-5)
    schroeder = _crest_factor(multisine(t, amplitudes, frequencies))
    zero = _crest_factor(multisine(t, amplitudes, frequencies, phases=np.zeros(count)))
    # All components peaking together (cosines) give the worst case sqrt(2 N).
    aligned = _crest_factor(multisine(t, amplitudes, frequencies,
                                      phases=np.full(count, 0.5 * math.pi)))
    assert aligned == pytest.approx(math.sqrt(2.0 * count), rel=1e-9)
    assert schroeder < 0.5 * zero < zero < aligned
    # Equal amplitudes: phi_k = -pi k (k - 1) / N, counting k from 1.
    k = np.arange(1, count + 1)
    np.testing.assert_allclose(schroeder_phases(amplitudes), -math.pi * k * (k - 1) / count,
                               atol=1e-12)


def test_multisine_is_the_sum_of_its_components():
    t = np.linspace(0.0, 0.2, 101)
    phases = [0.3, -1.0]
    y = multisine(t, [1.0, 0.5], [7.0, 31.0], offset=2.0, phases=phases)
    expected = (2.0 + np.sin(2 * math.pi * 7.0 * t + 0.3)
                + 0.5 * np.sin(2 * math.pi * 31.0 * t - 1.0))
    np.testing.assert_allclose(y, expected, atol=1e-12)
    assert isinstance(multisine(0.01, [1.0], [7.0]), float)


def test_paper_test_voltage_spans_90_volts_at_60_hz():
    t = np.arange(0.0, 0.1, 1e-5)
    v = paper_test_voltage(t)
    assert v[0] == pytest.approx(15.0, abs=1e-12)
    assert v.min() == pytest.approx(15.0, abs=1e-9)
    assert v.max() == pytest.approx(105.0, abs=1e-6)
    assert paper_test_voltage(1.0 / 120.0) == pytest.approx(105.0)
    np.testing.assert_allclose(paper_test_voltage(t + 1.0 / 60.0), v, atol=1e-9)


@pytest.mark.parametrize('kind, kwargs, function', [
    ('sine', {'amplitude': 1.0, 'offset': 0.5, 'frequency_hz': 3.0}, sine),
    ('triangle', {'amplitude': 1.0, 'frequency_hz': 3.0}, triangle),
    ('steps', {'levels': [1.0, -1.0], 'step_duration': 0.1}, steps),
    ('chirp', {'amplitude': 1.0, 'offset': 0.0, 'f0_hz': 1.0, 'f1_hz': 9.0,
               'duration': 1.0}, chirp),
    ('multisine', {'amplitudes': [1.0, 2.0], 'frequencies_hz': [1.0, 3.0]}, multisine),
])
def test_make_reference_evaluates_the_function(kind, kwargs, function):
    assert kind in REFERENCE_KINDS
    reference = make_reference(kind, **kwargs)
    assert isinstance(reference, Reference) and reference.kind == kind
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(reference(t), function(t, **kwargs))
    assert reference(0.3) == pytest.approx(function(0.3, **kwargs))
    assert kind in repr(reference)


@pytest.mark.parametrize('kind, kwargs', [
    ('square', {'amplitude': 1.0}),
    ('sine', {}),
    ('sine', {'amplitude': 1.0, 'frequency': 3.0}),
    ('sine', {'amplitude': -1.0}),
    ('sine', {'amplitude': 1.0, 'frequency_hz': -3.0}),
    ('sine', {'amplitude': math.nan}),
    ('sine', {'amplitude': '1'}),
    ('triangle', {'amplitude': 1.0, 'offset': math.inf}),
    ('steps', {'levels': [], 'step_duration': 0.1}),
    ('steps', {'levels': [1.0], 'step_duration': 0.0}),
    ('chirp', {'amplitude': 1.0, 'offset': 0.0, 'f0_hz': 0.0, 'f1_hz': 9.0,
               'duration': 1.0, 'method': 'logarithmic'}),
    ('chirp', {'amplitude': 1.0, 'offset': 0.0, 'f0_hz': 1.0, 'f1_hz': 9.0,
               'duration': 1.0, 'method': 'cubic'}),
    ('chirp', {'amplitude': 1.0, 'offset': 0.0, 'f0_hz': 1.0, 'f1_hz': 9.0, 'duration': -1}),
    ('multisine', {'amplitudes': [1.0, 2.0], 'frequencies_hz': [1.0]}),
    ('multisine', {'amplitudes': [1.0], 'frequencies_hz': [1.0], 'phases': [0.0, 1.0]}),
    ('multisine', {'amplitudes': [-1.0], 'frequencies_hz': [1.0]}),
])
def test_make_reference_rejects_bad_input(kind, kwargs):
    with pytest.raises(ValueError):
        make_reference(kind, **kwargs)
