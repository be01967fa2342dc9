"""
Tests of the verdict on an identification and of the measures it rests on.

Records are simulated with a known stack and white noise, so every measure
has an independent reference: the noise RMS that was added, the parameters
that were simulated, the spread of the estimates over noise realizations,
and numpy's own straight-line fit.
"""

from hvi_ros.core.bouc_wen import BoucWenParams, simulate_output
from hvi_ros.core.identification import (
    ACCEPTED, assess_identifiability, check_units, data_refusals, fit_line, identify, judge,
    LINEAR, noise_floor, REFUSED, rest_segments,
)
import numpy as np
import pytest

STACK = BoucWenParams.from_micrometres(
    k_v=0.3103, A=-0.08597, beta=0.021767, gamma=0.005768, n=1.51, y0=0.2)
"""A stack-like, monotone parameter set close to the calibrated plant."""

PRINTED = BoucWenParams.from_micrometres(k_v=0.148, A=-0.774, beta=0.1583, gamma=0.042, n=1.51)
"""The paper's printed parameters: a loop that is not monotone."""

NOISE = 20e-9
"""White displacement noise [m RMS]."""


def drive(samples=3000, cycles=18.0, low=0.0, high=90.0):
    """Return a raised-cosine drive [V]."""
    phase = 2.0 * np.pi * cycles * np.arange(samples) / samples
    return low + 0.5 * (high - low) * (1.0 - np.cos(phase))


def noise(size, seed=0):
    """Return white noise of RMS ``NOISE``."""
    return NOISE * np.random.default_rng(seed).standard_normal(size)


def verdict_of(v, y, **options):
    """Identify a record and judge it."""
    return judge(v, y, identify(v, y), **options)


def test_noise_floor_finds_white_noise_on_a_smooth_signal():
    """The estimate comes within 5 % of the RMS that was added, whatever the signal."""
    v = drive(20000)
    for seed, sigma in enumerate((1e-9, 2e-8, 5e-7)):
        signal = simulate_output(v, STACK)
        noisy = signal + sigma * np.random.default_rng(seed).standard_normal(v.size)
        assert noise_floor(noisy) == pytest.approx(sigma, rel=0.05)
    assert noise_floor(simulate_output(v, STACK)) < 1e-3 * NOISE
    assert np.isnan(noise_floor(np.zeros(6)))


def test_noise_floor_of_a_quantized_signal_is_not_zero():
    """Mostly repeated values: the residual's RMS stands in for the median deviation."""
    steps = np.round(np.sin(np.linspace(0.0, 3.0, 5000)) * 4.0)
    assert 0.0 < noise_floor(steps) < 0.2


def test_rest_segments_find_a_lead_in_and_ignore_a_sine():
    """A held drive of 100 samples is one rest; the extremes of a sine are none."""
    v = np.concatenate([np.zeros(100), drive(1000)[1:]])
    assert rest_segments(v) == [(0, 100)]
    assert rest_segments(drive(5000)) == []
    held = np.concatenate([drive(500), np.full(60, 7.0), drive(500)])
    assert rest_segments(held) == [(500, 560)]


@pytest.mark.parametrize('span, k_v, problem, likely', [
    (25.2, 0.31, 'spans 25.2 m', 'displacement looks like micrometres'),
    (2.52e4, 310.0, 'spans 2.52e+04 m', 'displacement looks like nanometres'),
    (2.52e-5, 3.1e-4, 'k_v = 0.00031 m/V is outside', 'voltage looks like kilovolts'),
    (2.52e-11, 3.1e-13, 'k_v = 3.1e-13 m/V', '1e6 times too small'),
], ids=['micrometres', 'nanometres', 'kilovolts', 'too-small'])
def test_unit_mistakes_name_the_likely_unit(span, k_v, problem, likely):
    """Each mistake is a problem, and the likely unit gives the true k_v back."""
    check = check_units(span, k_v)
    assert not check.plausible
    assert any(problem in text for text in check.problems)
    assert likely in check.likely
    assert '(k_v would be 0.31 um/V)' in check.likely


def test_si_record_is_plausible():
    """A 25 um stroke at 0.31 um/V is what a stack does."""
    check = check_units(2.52e-5, 3.1e-7)
    assert check.plausible and check.likely == ''
    assert check_units(25.2, None).problems == ('the displacement spans 25.2 m, above 1 mm',)


def test_line_fit_matches_numpy():
    """Slope, intercept and their intervals against numpy's least squares."""
    v = drive(2000)
    y = 3e-7 * v + 1e-6 + noise(v.size)
    line = fit_line(v, y)
    (slope, intercept), covariance = np.polyfit(v, y, 1, cov='unscaled')
    residual = y - (slope * v + intercept)
    variance = residual @ residual / (v.size - 2)
    assert line.k_v == pytest.approx(slope, rel=1e-9)
    assert line.y0 == pytest.approx(intercept, rel=1e-9)
    assert line.rms_error_m == pytest.approx(np.sqrt(np.mean(residual ** 2)), rel=1e-9)
    assert line.ci95_k_v == pytest.approx(1.96 * np.sqrt(variance * covariance[0, 0]),
                                          rel=1e-3)
    assert line.ci95_y0 == pytest.approx(1.96 * np.sqrt(variance * covariance[1, 1]), rel=1e-3)


def test_confidence_intervals_match_the_spread_over_noise_realizations():
    """The predicted 95 % half-widths of k_v and n against 12 noisy repeats."""
    v = drive(500, cycles=3.0)
    clean = simulate_output(v, STACK)
    estimates, widths = [], []
    for seed in range(12):
        y = clean + noise(v.size, seed)
        result = identify(v, y).result
        check = assess_identifiability(v, y, result.params, result.z0)
        estimates.append((result.params.k_v, result.params.n))
        widths.append((check.ci95['k_v'], check.ci95['n']))
    spread = 1.96 * np.std(estimates, axis=0, ddof=1)
    predicted = np.mean(widths, axis=0)
    # 12 repeats estimate a spread to about +-25 %.
    np.testing.assert_array_less(0.5 * predicted, spread)
    np.testing.assert_array_less(spread, 2.0 * predicted)


def test_good_record_is_accepted_with_every_measure():
    """Fit at the noise level, monotone, every parameter determined, nothing to warn of."""
    v = drive()
    y = simulate_output(v, STACK) + noise(v.size)
    verdict = verdict_of(v, y)
    assert verdict.status == ACCEPTED and verdict.accepted
    assert verdict.reasons == () and verdict.warnings == ()
    assert verdict.fit['rms_over_noise'] == pytest.approx(1.0, abs=0.1)
    assert verdict.fit['noise_floor_m'] == pytest.approx(NOISE, rel=0.1)
    assert verdict.fit['rms_of_span'] == pytest.approx(NOISE / np.ptp(y), rel=0.1)
    assert verdict.identifiability.identifiable
    assert verdict.identifiability.ci95['k_v'] < 0.01 * STACK.k_v
    assert verdict.monotonicity['monotone'] and verdict.monotonicity['min_slope'] > 0.0
    assert verdict.excitation['reversals'] == 35
    assert verdict.units.plausible
    assert verdict.params.k_v == pytest.approx(STACK.k_v, rel=0.01)
    assert verdict.summary().startswith('accepted (fit RMS 0.0')
    assert '0.08% of the 25.1' in verdict.summary()
    assert verdict.to_dict()['offered']['params'] == verdict.params.to_dict()


def test_linear_stack_offers_k_v_and_y0_with_z_zero():
    """No hysteresis: the line is offered, within 1 % of the truth, and it is monotone."""
    v = drive()
    y = STACK.k_v * v + STACK.y0 + noise(v.size)
    verdict = verdict_of(v, y)
    assert verdict.status == LINEAR and verdict.accepted
    assert 'no hysteresis is resolved' in verdict.reasons[0]
    assert verdict.params.k_v == pytest.approx(STACK.k_v, rel=0.01)
    assert verdict.params.y0 == pytest.approx(STACK.y0, abs=0.05e-6)
    assert (verdict.params.A, verdict.params.beta, verdict.params.gamma) == (0.0, 0.0, 0.0)
    assert verdict.z0 == 0.0
    assert 'offered: k_v = 0.310' in verdict.summary()


def test_non_monotone_model_is_refused():
    """The paper's printed loop falls while the voltage rises: no inverse."""
    v = drive()
    y = simulate_output(v, PRINTED) + noise(v.size)
    verdict = verdict_of(v, y)
    assert verdict.status == REFUSED and not verdict.accepted
    assert len(verdict.reasons) == 1
    assert 'not monotone over the recorded 0 to 90 V' in verdict.reasons[0]
    assert verdict.monotonicity['min_slope'] < 0.0


def test_shape_the_record_cannot_determine_is_refused():
    """
    Two loops of 300 samples under 0.3 um of noise: the shape is not determined.

    The loop is there (no straight line fits as well), but the intervals of
    beta, gamma and n are wider than their limits, so the model is refused
    with those names, and k_v and A, which the record does determine, are
    not among them.
    """
    v = drive(300, cycles=2.0)
    y = simulate_output(v, STACK) + 15.0 * noise(v.size)
    verdict = verdict_of(v, y)
    assert verdict.status == REFUSED and not verdict.accepted
    assert verdict.identifiability.undetermined == ('beta', 'gamma', 'n')
    assert verdict.identifiability.at_bounds == {}
    assert verdict.identifiability.ci95['n'] > 0.25
    assert len(verdict.reasons) == 1
    assert verdict.reasons[0].startswith('beta, gamma, n are not determined by the data (95 % '
                                         'intervals too wide; Jacobian condition ')
    assert verdict.summary() == 'refused: ' + verdict.reasons[0]


def test_displacement_of_noise_is_refused_as_noise():
    """A displacement that ignores the voltage: refused for that, not for its units."""
    v = drive()
    for seed in (6, 8):
        y = noise(v.size, seed)
        try:
            verdict = verdict_of(v, y)
        except ValueError:
            reasons = data_refusals(v, y)
        else:
            assert verdict.status == REFUSED
            reasons = verdict.reasons
        assert len(reasons) == 1
        assert reasons[0].startswith('the displacement does not follow the voltage')


@pytest.mark.parametrize('scale_v, scale_y, likely', [
    (1.0, 1e6, 'micrometres'), (1e-3, 1.0, 'kilovolts'), (1.0, 1e-6, '1e6 times too small')])
def test_unit_mistakes_are_refused(scale_v, scale_y, likely):
    """The fit is as good as ever; the units are what is wrong."""
    v = drive()
    y = simulate_output(v, STACK) + noise(v.size)
    verdict = verdict_of(v * scale_v, y * scale_y)
    assert verdict.status == REFUSED
    assert len(verdict.reasons) == 1
    assert 'almost certainly a unit mistake' in verdict.reasons[0]
    assert likely in verdict.reasons[0]


def test_low_overlap_and_single_reversal_are_refused():
    """Coverage: both signals over 10 % of the record; half a loop."""
    v = drive()
    y = simulate_output(v, STACK) + noise(v.size)
    verdict = verdict_of(v, y, overlap=0.1)
    assert verdict.status == REFUSED
    assert 'both exist over only 10% of the record' in verdict.reasons[0]
    short = drive(400, cycles=1.0)[:300]
    verdict = verdict_of(short, simulate_output(short, STACK) + noise(short.size))
    assert any('reverses only 1 time(s)' in reason for reason in verdict.reasons)
    assert data_refusals(v, y, overlap=0.7) == []


def test_partial_overlap_warns():
    """Between half and 95 % of the record: accepted, with a warning."""
    v = drive()
    y = simulate_output(v, STACK) + noise(v.size)
    verdict = verdict_of(v, y, overlap=0.8)
    assert verdict.status == ACCEPTED
    assert verdict.warnings == ('the voltage and the displacement both exist over 80% of the '
                                'record only',)


def test_lead_in_is_reported_and_the_initial_state_fitted():
    """0.3 s at rest before the drive; the state there is -1 um, and the fit finds it."""
    v = np.concatenate([np.zeros(3000), drive(6000)[1:]])
    t = np.arange(v.size) * 1e-4
    y = simulate_output(v, STACK, z0=-1e-6) + noise(v.size)
    verdict = verdict_of(v, y, t=t)
    assert verdict.status == ACCEPTED
    assert verdict.excitation['lead_in_s'] == pytest.approx(0.2999)
    assert verdict.excitation['rests'][0]['voltage'] == 0.0
    assert verdict.z0 == pytest.approx(-1e-6, abs=0.02e-6)
    assert verdict.v_start == 0.0


def test_output_the_model_lacks_draws_a_warning():
    """A slow floor vibration of 0.1 um: the fit error is several noise floors."""
    v = drive()
    vibration = 1e-7 * np.sin(2.0 * np.pi * 2.5 * np.arange(v.size) / v.size)
    verdict = verdict_of(v, simulate_output(v, STACK) + vibration + noise(v.size))
    assert verdict.status == ACCEPTED
    assert verdict.fit['rms_over_noise'] > 2.0
    assert len(verdict.warnings) == 1
    assert 'times the noise floor: the record holds something the model lacks' in (
        verdict.warnings[0])
    # The delays are scanned for what the model lacks, and none pays.
    assert verdict.delay.samples == 0 and verdict.delay.refined is None
    assert int(np.argmin(verdict.delay.rms_by_delay)) == 0
    assert verdict.delay.rms_by_delay[0] == verdict.fit['rms_error_m']
    assert verdict.params == verdict.judged
    assert 'input delay' not in verdict.summary()


def test_a_lag_the_model_lacks_is_taken_up_as_an_input_delay():
    """
    A first-order lag of time constant 2.3 samples, which the model lacks.

    Fitted as hysteresis it folds the loop over (not monotone); the delay
    scan takes most of it up as a delay of 2 samples, and that fit is
    accepted, with the rest of the lag left in its error.
    """
    v = drive()
    y = simulate_output(v, STACK)
    lagged = y.copy()
    for k in range(1, y.size):
        lagged[k] = lagged[k - 1] + 0.3 * (y[k] - lagged[k - 1])
    report = identify(v, lagged + noise(v.size))
    assert not report.result.monotone
    verdict = judge(v, lagged + noise(v.size), report)
    assert verdict.status == ACCEPTED
    assert verdict.delay.samples == 2
    assert verdict.delay.refined.rms_error_m < 0.5 * report.result.rms_error_m
    assert verdict.params.k_v == pytest.approx(STACK.k_v, rel=0.03)


def test_an_input_delay_is_fitted_when_it_pays():
    """
    The output follows the drive by 3 more samples than the pairing says.

    Fitted without it, the delay folds the loop over (refused as not
    monotone); scanned, the 3-sample refit comes back at the noise level
    with the stack's parameters, and is what is offered.
    """
    v = drive(3003)
    y = simulate_output(v, STACK) + noise(v.size)
    # Drive sample k is paired with output sample k + 3.
    report = identify(v[3:], y[:-3])
    verdict = judge(v[3:], y[:-3], report)
    assert verdict.status == ACCEPTED
    assert verdict.delay.samples == 3
    assert int(np.argmin(verdict.delay.rms_by_delay)) == 3
    # The scan's errors are those of the fits: the chosen one at 0, the one offered at 3.
    assert verdict.delay.rms_by_delay[0] == report.result.rms_error_m
    assert verdict.delay.rms_by_delay[3] == verdict.fit['rms_error_m']
    assert verdict.fit['rms_over_noise'] == pytest.approx(1.0, abs=0.1)
    assert verdict.params.k_v == pytest.approx(STACK.k_v, rel=0.01)
    assert verdict.params == verdict.delay.refined.params == verdict.judged
    assert 'with an input delay of 3 samples' in verdict.summary()


def test_no_delay_is_scanned_at_the_noise_floor():
    """A fit at the noise level lacks nothing: no scan, no cost."""
    v = drive()
    verdict = verdict_of(v, simulate_output(v, STACK) + noise(v.size))
    assert verdict.delay is None
