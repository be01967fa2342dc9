"""Tests of the loop-fault rules on synthetic errors, against hand-counted samples."""

import math

from hvi_ros.core.loop_faults import LoopFaultDetector
import numpy as np
import pytest

BAND, STEP = 5.0, 1.0


def _run(errors, at_limit=None, window=20, period=10.0, fraction=0.5):
    # A window of 20 samples and a period of 10: 4 crossings make a limit cycle.
    detector = LoopFaultDetector(window, BAND, period, fraction, STEP)
    at_limit = [False] * len(errors) if at_limit is None else at_limit
    found = [detector.step(e, a) for e, a in zip(errors, at_limit)]
    return detector, [k for k, text in enumerate(found) if text is not None]


def test_a_drive_at_a_limit_for_half_the_window_is_found_at_that_sample():
    # Free for 3 samples, then at a limit: the 10th of 20 samples (index 12) finds it.
    detector, found = _run([0.0] * 30, [False] * 3 + [True] * 27)
    assert found == [12]
    assert (detector.onset, detector.found_at) == (3, 12)
    assert detector.fault == 'drive at a voltage limit in 10 of 20 samples'


def test_a_drive_at_a_limit_counts_once_the_loop_has_closed():
    # An error of 45 V (a plant not started) for 30 samples at the limit, then 0 V: the
    # samples at the limit count from index 30 on, the tenth at 39.
    errors = [45.0] * 30 + [0.0] * 20
    detector, found = _run(errors, [True] * 50)
    assert found == [39] and detector.onset == 30
    assert _run([45.0] * 50, [True] * 50)[1] == []


def test_a_square_limit_cycle_is_found_after_its_fourth_crossing():
    # +10, +10, -10, -10, ...: outside the band always, crossings at 2, 4, 6, 8; the
    # tenth sample outside (index 9) meets both counts.
    errors = [10.0 if k % 4 < 2 else -10.0 for k in range(40)]
    detector, found = _run(errors)
    assert found == [9]
    assert detector.onset == 0
    assert detector.fault.startswith('limit cycle')


def test_a_limit_cycle_inside_the_rails_starts_late_and_is_found_within_the_window():
    # 200 quiet samples, then a sine of 2 * BAND with 50 samples per period.
    k = np.arange(4000)
    errors = np.where(k < 200, 0.0, 2 * BAND * np.sin(2 * np.pi * (k - 200) / 50))
    detector, found = _run(errors, window=2000, period=100.0)
    assert len(found) == 1
    assert detector.onset >= 200 and detector.found_at - detector.onset <= 2000
    assert detector.fault.startswith('limit cycle')


@pytest.mark.parametrize('ratio, fault', [(1.3, False), (1.5, True)])
def test_the_limit_cycle_rule_needs_an_amplitude_near_sqrt2_times_the_band(ratio, fault):
    # A sine of amplitude a is beyond the band in 1 - 2 asin(band / a) / pi of its samples:
    # 0.37 at 1.3, 0.54 at 1.5, half the window at sqrt(2).
    errors = ratio * BAND * np.sin(2 * np.pi * np.arange(4000) / 50 + 0.1)
    assert bool(_run(errors, window=2000, period=100.0)[1]) == fault


def test_nyquist_chatter_inside_the_band_is_found_by_its_reversals():
    # 3 V alternating: changes of 6 V both ways; reversals from sample 2 on, the tenth at 11.
    detector, found = _run([3.0 * (-1) ** k for k in range(40)])
    assert found == [11]
    assert (detector.onset, detector.found_at) == (2, 11)
    assert detector.fault.startswith('oscillation near the Nyquist rate')


def test_a_decaying_alternating_transient_is_no_fault():
    # 40 (-1/2)^k: 4 reversals above 1 V (samples 2-5), 2 crossings: both short of the rules.
    assert _run([40.0 * (-0.5) ** k for k in range(60)])[1] == []


def test_a_missing_error_breaks_the_reversal_chain():
    errors = [3.0 * (-1) ** k if k % 3 else math.nan for k in range(60)]
    assert _run(errors)[1] == []


def test_noise_and_tracking_error_raise_nothing():
    # 5 nm RMS of sensor noise is about 0.02 V; a tracking error of 0.3 V at 60 Hz.
    rng = np.random.default_rng(0)
    k = np.arange(100_000)
    errors = 0.02 * rng.standard_normal(k.size) + 0.3 * np.sin(2 * np.pi * 60 * k / 1e4)
    assert _run(errors, window=2000, period=100.0)[1] == []


def test_a_fault_is_reported_once_and_kept_until_reset():
    detector, found = _run([0.0] * 30, [True] * 30)
    assert found == [9] and detector.fault is not None
    detector.reset()
    assert (detector.fault, detector.onset, detector.samples) == (None, None, 0)
    assert detector.step(0.0, True) is None


def test_the_limit_cycle_rule_can_be_off():
    errors = [10.0 if k % 4 < 2 else -10.0 for k in range(40)]
    assert _run(errors, period=0.0)[1] == []


def test_a_cycle_slower_than_the_period_is_no_limit_cycle():
    # A tracking error of 2 * BAND with 250 samples per period: 16 crossings in 2000 samples,
    # short of the 40 of cycles of 100 samples.
    errors = 2 * BAND * np.sin(2 * np.pi * np.arange(4000) / 250 + 0.1)
    detector, found = _run(errors, window=2000, period=100.0)
    assert found == [] and detector.crossings == 40


@pytest.mark.parametrize('args', [(0, BAND, 4, 0.5, STEP), (20, 0.0, 4, 0.5, STEP),
                                  (20, BAND, -1.0, 0.5, STEP), (20, BAND, 4, 0.0, STEP),
                                  (20, BAND, 4, 1.5, STEP), (20, BAND, 4, 0.5, 0.0)])
def test_bad_settings_are_refused(args):
    with pytest.raises(ValueError):
        LoopFaultDetector(*args)
