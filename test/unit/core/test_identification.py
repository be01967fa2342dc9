"""
Tests of the Bouc-Wen identification against records of known parameters.

Parameters are compared in the paper's micrometre units: the shape
coefficients scale as ``(unit)^(n - 1)``, and with ``z`` of the order of a
micrometre these units do not amplify an error in ``n`` (in metres a 0.1 %
error in ``n`` would read as a 2 % error in ``beta``).
"""

import json
import math

from hvi_ros.core import _jit
from hvi_ros.core.bouc_wen import (
    BoucWenParams, DEFAULT_MAX_DV, simulate_hysteresis, simulate_output,
)
from hvi_ros.core.identification import (
    align_zero_order_hold, IdentificationError, identify, identify_nls, identify_paper,
    reduce_path, turning_points,
)
from hvi_ros.core.identification.output_fit import _OutputFit, simulate_trial
import numpy as np
import pytest

STACK = BoucWenParams.from_micrometres(
    k_v=0.3103, A=-0.08597, beta=0.021767, gamma=0.005768, n=1.51)
"""A stack-like, monotone parameter set close to the calibrated plant."""

RATE = 1e4
"""Sample rate of the simulated records [Hz]."""

NOISE = 20e-9
"""White displacement noise of the noisy records [m RMS]."""


def micrometre_units(params):
    """Return the parameters in the paper's units (um/V, um^(1-n)/V, um)."""
    shape = 1e-6 ** (params.n - 1.0)
    return {'k_v': params.k_v * 1e6, 'A': params.A * 1e6, 'beta': params.beta * shape,
            'gamma': params.gamma * shape, 'n': params.n, 'y0': params.y0 * 1e6}


def assert_params_close(found, truth, rtol, y0_atol_um=0.01):
    """Compare every parameter within ``rtol``, ``y0`` absolutely [um]."""
    found, truth = micrometre_units(found), micrometre_units(truth)
    for name in ('k_v', 'A', 'beta', 'gamma', 'n'):
        assert found[name] == pytest.approx(truth[name], rel=rtol), name
    assert found['y0'] == pytest.approx(truth['y0'], abs=y0_atol_um)


def paper_drive(cycles, frequency=60.0, low=0.0, high=90.0, phase=0.0):
    """Return ``low + (high - low) (1 - cos)/2`` sampled at ``RATE`` [V]."""
    t = np.arange(int(round(cycles * RATE / frequency))) / RATE
    return low + 0.5 * (high - low) * (1.0 - np.cos(2.0 * np.pi * frequency * t + phase))


def noisy(y, seed=0):
    """Return ``y`` with ``NOISE`` of white noise added."""
    return y + NOISE * np.random.default_rng(seed).standard_normal(y.size)


def exact_n1_hysteresis(v, a, beta, gamma, z0=0.0):
    """
    Return ``z`` along ``v`` for ``n = 1`` in closed form.

    With ``n = 1`` each branch is linear, ``dz/dv = A - kappa z`` with
    ``kappa = sgn(z) gamma + sgn(dv) beta``, so ``z`` moves exponentially
    towards ``A / kappa``; a step that crosses ``z = 0`` is split where the
    exponential reaches zero. Independent of the RK4 integrator.
    """
    def advance(z, dv, side):
        kappa = side * gamma + math.copysign(beta, dv)
        target = a / kappa
        return target + (z - target) * math.exp(-kappa * dv), target, kappa

    out = np.empty(len(v))
    z, previous = z0, v[0]
    for i, voltage in enumerate(v):
        dv = voltage - previous
        if dv != 0.0:
            # Side of zero the step starts on; from z = 0 the slope is A.
            side = math.copysign(1.0, z if z != 0.0 else a * dv)
            new, target, kappa = advance(z, dv, side)
            if z != 0.0 and new * z < 0.0:
                # The voltage step after which the exponential reaches zero.
                to_zero = -math.log(target / (target - z)) / kappa
                new = advance(0.0, dv - to_zero, -side)[0]
            z = new
        out[i] = z
        previous = voltage
    return out


@pytest.fixture(scope='module')
def clean_record():
    """Three cycles of the paper's 0-90 V, 60 Hz drive, from z = 0."""
    v = paper_drive(3)
    return v, simulate_output(v, STACK)


def test_paper_method_with_offset_run_on_clean_data(clean_record):
    """The two-offset protocol of eqs. (3)-(5) and the rest recover the parameters."""
    v, y = clean_record
    offset_run = (v + 10.0, simulate_output(v + 10.0, STACK))
    result = identify_paper(v, y, offset_run=offset_run)
    assert result.method == 'paper'
    assert micrometre_units(result.params)['k_v'] == pytest.approx(0.3103, rel=1e-9)
    assert_params_close(result.params, STACK, rtol=0.02)
    assert result.monotone


def test_paper_method_single_run_scans_k_v(clean_record):
    """Without an offset run the biased line slope is corrected by the k_v scan."""
    v, y = clean_record
    slope = np.polyfit(v, y, 1)[0]
    # The paper's straight line reads k_v low by the hysteresis' mean slope.
    assert slope < 0.9 * STACK.k_v
    result = identify_paper(v, y)
    assert_params_close(result.params, STACK, rtol=0.02)
    assert result.rms_error_m < 5e-9


def test_nls_recovers_clean_parameters(clean_record):
    """The output fit is exact on clean data: within 0.5 %, sub-nanometre error."""
    v, y = clean_record
    result = identify_nls(v, y)
    assert result.method == 'nls'
    assert_params_close(result.params, STACK, rtol=0.005, y0_atol_um=1e-3)
    assert result.rms_error_m < 1e-10
    assert result.max_error_m < 1e-9
    assert result.n_samples == v.size


def test_noisy_record_fits_to_the_noise_level():
    """
    With 20 nm noise the fit is within 2 % and its residual is the noise.

    One second (60 loops) of the drive. Seeds 0-9 scatter the fitted
    parameters by well under 1 % (gamma, the small difference of two
    coefficients, the most); 2 % leaves room while still failing a wrong
    model. Since Bouc-Wen parameters are not always unique, the output fit
    is checked too: a consistent model leaves the white noise, so its RMS
    residual is the noise RMS to within sampling scatter.
    """
    v = paper_drive(60)
    y = noisy(simulate_output(v, STACK))
    report = identify(v, y)
    assert report.chosen == 'nls'
    result = report.result
    assert_params_close(result.params, STACK, rtol=0.02)
    assert 0.95 * NOISE < result.rms_error_m < 1.05 * NOISE
    # The analytical method differentiates the noise: its output fits worse.
    assert report.paper.rms_error_m >= result.rms_error_m


def test_unknown_initial_state_is_fitted():
    """A record that starts mid-loop, from a non-zero hysteretic state."""
    v = paper_drive(3, phase=1.0)
    z0 = 1.5e-6
    y = noisy(simulate_output(v, STACK, z0=z0), seed=1)
    result = identify(v, y).result
    assert_params_close(result.params, STACK, rtol=0.02, y0_atol_um=0.05)
    assert result.z0 == pytest.approx(z0, abs=3 * NOISE)
    assert result.rms_error_m < 1.2 * NOISE


@pytest.mark.parametrize('low, high', [(0.0, 90.0), (-60.0, 60.0), (20.0, 130.0)],
                         ids=['unipolar', 'bipolar', 'offset'])
def test_slow_sine_with_few_cycles(low, high):
    """A 1 Hz sine of 2.5 cycles, unipolar or bipolar, identifies both ways."""
    v = paper_drive(2.5, frequency=1.0, low=low, high=high)
    y = simulate_output(v, STACK)
    report = identify(v, y)
    assert_params_close(report.paper.params, STACK, rtol=0.03)
    assert_params_close(report.nls.params, STACK, rtol=0.005)
    assert report.nls.monotone


def test_noisy_slow_sine():
    """Densely sampled noisy slow loops: the fit stays at the noise level."""
    v = paper_drive(3, frequency=1.0, low=-60.0, high=60.0)
    y = noisy(simulate_output(v, STACK), seed=2)
    result = identify(v, y).result
    assert_params_close(result.params, STACK, rtol=0.02, y0_atol_um=0.05)
    assert result.rms_error_m < 1.2 * NOISE


def test_exponent_one_against_closed_form():
    """Data from the closed-form n = 1 solution, not from the integrator."""
    truth = BoucWenParams.from_micrometres(k_v=0.25, A=-0.1, beta=0.03, gamma=0.01, n=1.0,
                                           y0=0.4)
    v = paper_drive(3)
    y = truth.k_v * v + truth.y0 + exact_n1_hysteresis(v, truth.A, truth.beta, truth.gamma)
    # The closed form agrees with the integrator to its accuracy.
    np.testing.assert_allclose(y, simulate_output(v, truth), rtol=0, atol=1e-12)
    report = identify(v, y)
    # This loop settles slowly, so y0 from the loop mean is rougher.
    assert_params_close(report.paper.params, truth, rtol=0.02, y0_atol_um=0.05)
    assert_params_close(report.nls.params, truth, rtol=0.005, y0_atol_um=1e-3)


def test_classic_hysteresis_with_positive_a():
    """No sign assumption: A > 0 and a negative gamma identify as well."""
    truth = BoucWenParams.from_micrometres(k_v=0.2, A=0.1, beta=0.03, gamma=-0.005, n=1.2)
    v = paper_drive(3)
    result = identify(v, simulate_output(v, truth)).result
    assert_params_close(result.params, truth, rtol=0.005)


def test_long_record_is_fitted_on_windows():
    """A record longer than the travel budget: windows, one initial state each."""
    v = paper_drive(30)
    # A growing amplitude: every part of the record differs from the first.
    v = v * np.linspace(0.6, 1.0, v.size)
    y = simulate_output(v, STACK, z0=0.5e-6)
    result = identify_nls(v, y, max_sweeps=12)
    assert_params_close(result.params, STACK, rtol=0.005, y0_atol_um=1e-3)
    assert result.z0 == pytest.approx(0.5e-6, abs=1e-9)
    assert result.rms_error_m < 1e-10


def test_report_falls_back_to_paper_with_reason(clean_record):
    """A failing fit leaves the analytical estimate chosen, and says why."""
    v, y = clean_record
    report = identify(v, y, max_points=2)
    assert report.chosen == 'paper'
    assert report.nls is None
    assert 'falling back to the paper method' in report.reason
    assert report.result is report.paper


def test_paper_method_requested(clean_record):
    """``method='paper'`` skips the fit."""
    v, y = clean_record
    report = identify(v, y, method='paper')
    assert (report.chosen, report.nls) == ('paper', None)


def test_result_is_json_ready(clean_record):
    """The result serializes to plain JSON with SI parameters."""
    v, y = clean_record
    data = json.loads(json.dumps(identify(v, y).result.to_dict()))
    assert set(data) == {'params', 'z0', 'rms_error_m', 'max_error_m', 'n_samples',
                         'method', 'monotone', 'min_slope', 'steady_rms_error_m',
                         'noise_floor_m'}
    assert data['params']['k_v'] == pytest.approx(STACK.k_v, rel=1e-3)


def _ramp(size=100):
    return np.linspace(0.0, 90.0, size)


def _up_down():
    return np.concatenate([_ramp(), _ramp()[::-1]])


@pytest.mark.parametrize('v, y, reason', [
    (np.zeros(10), np.zeros(10), 'too few samples'),
    (np.full(100, 5.0), np.zeros(100), 'constant'),
    (_ramp(), STACK.k_v * _ramp(), 'never reverses'),
    (_up_down(), np.zeros(200), 'displacement is constant'),
    (_up_down(), -STACK.k_v * _up_down(), 'does not rise'),
    (paper_drive(2)[:-1], np.zeros(paper_drive(2).size), '1-D of equal length'),
], ids=['short', 'constant', 'no-reversal', 'flat', 'falling', 'lengths'])
def test_unusable_records_raise_with_reason(v, y, reason):
    """Each unusable record raises IdentificationError naming the problem."""
    with pytest.raises(IdentificationError, match=reason):
        identify(v, y)


def test_hysteresis_without_sign_change_raises():
    """With k_v known, a loop-free (linear) record has no hysteresis to analyse."""
    v = _up_down()
    with pytest.raises(IdentificationError, match='does not change sign'):
        identify_paper(v, STACK.k_v * v, k_v=STACK.k_v)


def test_non_finite_samples_raise(clean_record):
    """Refuse non-finite samples; they must be dropped before identification."""
    v, y = clean_record
    y = y.copy()
    y[[5, 50]] = np.nan
    with pytest.raises(IdentificationError, match='2 non-finite'):
        identify_paper(v, y)
    assert issubclass(IdentificationError, ValueError)


def test_unknown_method_is_refused(clean_record):
    """Only 'nls' and 'paper' exist."""
    with pytest.raises(ValueError, match='method'):
        identify(*clean_record, method='magic')


def test_bad_offset_run_is_refused(clean_record):
    """The offset run must be the same drive shifted by a constant."""
    v, y = clean_record
    with pytest.raises(IdentificationError, match='shifted by a constant'):
        identify_paper(v, y, offset_run=(v * 1.1, y))


def test_turning_points_ignore_held_samples():
    """Repeated voltages do not count as reversals."""
    v = np.array([0.0, 1.0, 1.0, 2.0, 2.0, 1.0, 0.0, 0.0, 3.0])
    np.testing.assert_array_equal(turning_points(v), [3, 6])


def test_reduced_path_gives_the_same_output_at_kept_samples():
    """Rate independence: simulating the kept samples only changes nothing."""
    v = paper_drive(5, frequency=7.0, low=-40.0, high=80.0)
    kept = reduce_path(v, 300)
    assert set(turning_points(v)) <= set(kept)
    assert kept[0] == 0 and kept[-1] == v.size - 1
    full = simulate_hysteresis(v, STACK, z0=0.3e-6)
    reduced = simulate_hysteresis(v[kept], STACK, z0=0.3e-6)
    # Equal to the integrator's accuracy, which is all the fit relies on.
    np.testing.assert_allclose(reduced, full[kept], rtol=0, atol=1e-6 * np.ptp(full))


def test_zero_order_hold_alignment():
    """Each displacement takes the latest voltage stamped strictly before it."""
    t_v = np.array([30, 10, 20])
    volts = np.array([3.0, 1.0, 2.0])
    t_y = np.array([5, 10, 15, 20, 35])
    y = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    t, v, kept = align_zero_order_hold(t_v, volts, t_y, y)
    # A voltage with the same stamp as a displacement has not acted on it.
    np.testing.assert_array_equal(t, [15, 20, 35])
    np.testing.assert_array_equal(v, [1.0, 1.0, 3.0])
    np.testing.assert_array_equal(kept, [2.0, 3.0, 4.0])
    with pytest.raises(IdentificationError, match='first voltage'):
        align_zero_order_hold(t_v, volts, t_y[:1], y[:1])


@pytest.mark.skipif(not _jit.JIT_AVAILABLE, reason='numba is not available')
@pytest.mark.parametrize('shape', [-0.02, -2.0])
def test_a_diverging_trial_fits_alike_with_python_and_compiled_kernels(monkeypatch, shape):
    """
    Shape coefficients of the wrong sign blow the loop up within a sweep.

    Compiled kernels go on in inf, Python kernels (a node's) raise: the fit
    sees the same errors and Jacobian from both, so a node and hvi-identify
    fit a record alike.
    """
    v = paper_drive(2)
    y = simulate_output(v, STACK)
    trial = BoucWenParams.from_micrometres(k_v=0.31, A=0.1, beta=shape, gamma=shape, n=1.5)
    seen = []
    for compiled in (True, False):
        monkeypatch.setattr(_jit, '_compile', compiled)
        fit = _OutputFit(v, y, [(0, v.size // 2), (v.size // 2, v.size)], 300, DEFAULT_MAX_DV)
        x = fit.to_x(trial, [0.0, 0.0])
        with np.errstate(over='ignore', invalid='ignore'):
            seen.append((simulate_trial(v, trial, 0.0, DEFAULT_MAX_DV), fit.residuals(x),
                         fit.jacobian(x)))
    with np.errstate(over='ignore', invalid='ignore'), pytest.raises(ValueError):
        simulate_hysteresis(v, trial)
    (z_compiled, *compiled), (z_python, *python) = seen
    finite = np.isfinite(z_compiled)
    assert 0 < np.count_nonzero(finite) < v.size
    np.testing.assert_array_equal(np.isfinite(z_python), finite)
    np.testing.assert_array_equal(z_python[finite], z_compiled[finite])
    for a, b in zip(compiled, python):
        np.testing.assert_array_equal(a, b)
