"""Tests of the isolation report: transfers, latency and attenuation from synthetic windows."""

import json

from hvi_ros.core.isolation import transmissibility
from hvi_ros.experiment.isolation_report import (
    attenuation_table, format_table, margin_verdict, measured_latency, transfer, WAY_LABELS,
    write_outputs,
)
import numpy as np
import pytest

TONES = [0.5, 1.0, 2.0, 4.0]
AMPLITUDES = [0.5e-6] * 4
RATE = 100.0
FN, ZETA = 2.0, 0.1


def _mounts(frequency):
    s = 2j * np.pi * frequency
    omega = 2 * np.pi * FN
    return (2 * ZETA * omega * s + omega ** 2) / (s ** 2 + 2 * ZETA * omega * s + omega ** 2)


def _window(legs, start, jitter=0.0):
    """Floor and payload series of a window whose legs add `legs(f)` per unit of floor."""
    rng = np.random.default_rng(int(start))
    t = start + np.arange(800) / RATE + jitter * rng.uniform(0, 1, 800)
    floor = sum(a * np.cos(2 * np.pi * f * t + f) for a, f in zip(AMPLITUDES, TONES))
    payload = 20e-6 + sum(
        a * np.abs(_mounts(f) * (1 + legs(f))) * np.cos(
            2 * np.pi * f * t + f + np.angle(_mounts(f) * (1 + legs(f))))
        for a, f in zip(AMPLITUDES, TONES))
    return np.column_stack([t, floor]), np.column_stack([t, payload])


def _series(latency_s, hybrid_gain, open_loop_gain):
    ways = {'passive': lambda f: 0.0,
            'latency': lambda f: -np.exp(-2j * np.pi * f * latency_s),
            'hybrid': lambda f: -hybrid_gain,
            'open_loop': lambda f: -open_loop_gain}
    series = {}
    for index, (window, legs) in enumerate(ways.items()):
        floor, payload = _window(legs, 100.0 * index, jitter=0.002)
        series[window, 'floor_displacement'] = floor
        series[window, 'payload_displacement'] = payload
    return {'series': series, 'rate_hz': RATE, 'latency_s': latency_s}


def test_the_passive_transfer_is_the_mounts_transmissibility():
    result = _series(0.018, 0.99, 0.7)
    np.testing.assert_allclose(transfer(result['series'], 'passive', TONES),
                               [_mounts(f) for f in TONES], rtol=1e-9)


def test_the_latency_is_read_from_the_passive_and_latency_windows():
    assert measured_latency(_series(0.018, 0.99, 0.7), TONES, AMPLITUDES) == pytest.approx(
        0.018, rel=1e-6)


def test_the_latency_is_kept_within_the_predictors_reach():
    assert measured_latency(_series(0.3, 0.99, 0.7), TONES[:1], AMPLITUDES[:1]) == 0.1


def test_the_table_gives_each_way_against_passive_and_the_margin():
    table = attenuation_table(_series(0.018, 0.99, 0.7), TONES, FN, ZETA)
    np.testing.assert_allclose(table['db']['passive'], 0.0, atol=1e-9)
    np.testing.assert_allclose(table['db']['hybrid'], 20 * np.log10(0.01), rtol=1e-6)
    np.testing.assert_allclose(table['db']['open_loop'], 20 * np.log10(0.3), rtol=1e-6)
    assert table['smallest_margin_db'] == pytest.approx(20 * np.log10(30.0), rel=1e-6)
    np.testing.assert_allclose(table['transmissibility']['measured'],
                               table['transmissibility']['model'], rtol=1e-9)
    np.testing.assert_allclose(table['transmissibility']['model'],
                               transmissibility(TONES, FN, ZETA))


def test_the_margin_verdict_names_the_tones_where_hybrid_legs_do_no_better():
    table = attenuation_table(_series(0.018, 0.99, 0.7), TONES, FN, ZETA)
    assert margin_verdict(table) == (
        True, 'hybrid legs better than uncompensated ones at every tone by at least 29.5 dB')
    table['margin_db'][1:3] = [-0.4, 0.0]
    better, line = margin_verdict(table)
    assert not better and 'NOT better' in line and '1 Hz (-0.4 dB), 2 Hz (+0.0 dB)' in line


def test_the_outputs_hold_the_table_and_the_figure(tmp_path):
    result = _series(0.018, 0.99, 0.7)
    table = attenuation_table(result, TONES, FN, ZETA)
    write_outputs(tmp_path, table, result, 8.0)
    assert json.loads((tmp_path / 'isolation.json').read_text()) == table
    markdown = (tmp_path / 'isolation.md').read_text()
    assert markdown == format_table(table) + '\n'
    for label in WAY_LABELS.values():
        assert label in markdown
    assert '| hybrid better than open loop by [dB] | 29.5 | 29.5 | 29.5 | 29.5 |' in markdown
    assert (tmp_path / 'figures' / 'isolation.png').stat().st_size > 10000
