"""Tests of the Bouc-Wen model against fine-step and analytic references."""

import math

from hvi_ros.core.bouc_wen import (
    BoucWenModel, BoucWenParams, DEFAULT_MAX_DV, monotonicity, simulate_hysteresis,
    simulate_output,
)
import numpy as np
import pytest

STACK_LIKE = BoucWenParams.from_micrometres(0.266, -0.07764, 0.018003, 0.004771, 1.51)
PAPER_PRINTED = BoucWenParams.from_micrometres(0.148, -0.774, 0.1583, 0.042, 1.51)


def _sine_drive(cycles=3, samples_per_cycle=167, low=15.0, high=105.0):
    phase = np.linspace(0.0, 2.0 * np.pi * cycles, cycles * samples_per_cycle + 1)
    return low + (high - low) * 0.5 * (1.0 - np.cos(phase))


def _fine_reference(v, params, refine=3200):
    """Integrate on a path refined so that each sub-step is tiny."""
    return simulate_hysteresis(v, params, max_dv=DEFAULT_MAX_DV / refine)


@pytest.mark.parametrize('params', [STACK_LIKE, PAPER_PRINTED], ids=['stack', 'paper'])
def test_whole_loop_error_below_1e_6_of_loop_height(params):
    v = _sine_drive()
    z = simulate_hysteresis(v, params)
    z_ref = _fine_reference(v, params)
    height = z_ref.max() - z_ref.min()
    assert np.max(np.abs(z - z_ref)) < 1e-6 * height


def test_integrator_converges_as_the_substep_shrinks():
    v = _sine_drive()
    z_ref = _fine_reference(v, STACK_LIKE)
    errors = [np.max(np.abs(simulate_hysteresis(v, STACK_LIKE, max_dv=h) - z_ref))
              for h in (2.0, 1.0, 0.5)]
    assert errors[0] > errors[1] > errors[2]
    # At least second order despite the kink of |z|^n at z = 0.
    assert errors[0] / errors[2] > 2.0 ** 2 * 2.0


@pytest.mark.parametrize('direction', [1.0, -1.0])
@pytest.mark.parametrize('z_start', [0.5e-6, -0.5e-6])
def test_n_equal_one_matches_the_closed_form(direction, z_start):
    # With n = 1 each branch is linear in z: dz/dv = A - c z with
    # c = (gamma + beta) sgn(z) when dv z > 0 and (gamma - beta) sgn(z) else.
    params = BoucWenParams(k_v=3e-7, A=-8e-8, beta=0.04, gamma=0.01, n=1.0)
    span = 20.0
    v = 50.0 + direction * np.linspace(0.0, span, 201)
    z = simulate_hysteresis(v, params, z0=z_start, v0=50.0)
    sign_z = math.copysign(1.0, z_start)
    branch = 1.0 if direction * z_start > 0 else -1.0
    c = (params.gamma + params.beta * branch) * sign_z
    z_exact = params.A / c + (z_start - params.A / c) * np.exp(-c * (v - 50.0))
    # Valid while z keeps its sign (one branch).
    keep = np.sign(z_exact) == sign_z
    assert keep.sum() > 20
    np.testing.assert_allclose(z[keep], z_exact[keep], rtol=1e-8, atol=1e-15)


@pytest.mark.parametrize('n', [0.3, 0.5, 1.0, 2.5])
def test_safe_at_zero_for_every_positive_n(n):
    params = BoucWenParams(k_v=3e-7, A=-8e-8, beta=1e-2, gamma=3e-3, n=n)
    z = simulate_hysteresis(_sine_drive(), params, z0=0.0)
    assert np.all(np.isfinite(z))


@pytest.mark.parametrize('signs', [(1, 1, 1), (-1, 1, -1), (1, -1, 1), (-1, -1, -1)])
def test_any_sign_of_a_beta_gamma_is_integrated(signs):
    a, beta, gamma = (s * x for s, x in zip(signs, (0.05, 0.002, 0.0005)))
    params = BoucWenParams.from_micrometres(0.266, a, beta, gamma, 1.5)
    v = _sine_drive(cycles=1)
    z = simulate_hysteresis(v, params)
    assert np.all(np.isfinite(z))
    np.testing.assert_allclose(z, _fine_reference(v, params), rtol=0, atol=1e-6 * np.ptp(z))


def test_rate_independence_same_path_same_output():
    v = _sine_drive(cycles=2)
    # Inserting samples along the same voltage path changes nothing.
    dense = np.interp(np.linspace(0, v.size - 1, 4 * v.size - 3), np.arange(v.size), v)
    z_dense = simulate_hysteresis(dense, STACK_LIKE)[::4]
    np.testing.assert_allclose(simulate_hysteresis(v, STACK_LIKE), z_dense,
                               atol=1e-6 * np.ptp(z_dense))


def test_step_object_equals_array_simulation():
    v = _sine_drive()
    model = BoucWenModel(STACK_LIKE)
    model.reset(v=v[0])
    y = np.array([model.step(x) for x in v])
    np.testing.assert_array_equal(y, simulate_output(v, STACK_LIKE))
    assert model.z == pytest.approx(y[-1] - STACK_LIKE.k_v * v[-1])


def test_monotonicity_flags_the_paper_set_and_accepts_the_stack_set():
    stack = monotonicity(STACK_LIKE, 0.0, 150.0)
    paper = monotonicity(PAPER_PRINTED, 0.0, 150.0)
    assert stack.is_monotone and stack.min_slope > 0.2 * STACK_LIKE.k_v
    assert not paper.is_monotone
    # NOTES.md: right after a reversal dz/dv reaches about -2.1 um/V.
    assert (paper.min_slope - PAPER_PRINTED.k_v) * 1e6 == pytest.approx(-2.1, abs=0.05)


def test_monotonicity_agrees_with_a_dense_loop():
    v = np.concatenate([np.linspace(0, 150, 3001), np.linspace(150, 0, 3001)] * 2)
    y = simulate_output(v, STACK_LIKE, v0=0.0)
    dv = np.diff(v)
    dense_slope = np.diff(y)[dv != 0] / dv[dv != 0]
    report = monotonicity(STACK_LIKE, 0.0, 150.0)
    # Finite differences average the slope over a step, so they see a
    # slightly larger minimum than the exact one.
    assert report.min_slope <= dense_slope.min()
    assert report.min_slope == pytest.approx(dense_slope.min(), rel=1e-2)


@pytest.mark.parametrize('bad', [{'k_v': 0.0}, {'k_v': -1e-7}, {'n': 0.0}, {'n': -1.0},
                                 {'A': float('nan')}, {'beta': float('inf')}])
def test_invalid_parameters_are_refused_with_a_reason(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        STACK_LIKE.replace(**bad)


def test_from_dict_reports_missing_keys():
    with pytest.raises(ValueError, match='gamma'):
        BoucWenParams.from_dict({'k_v': 1e-7, 'A': 0.0, 'beta': 0.0, 'n': 1.0})
    assert BoucWenParams.from_dict(STACK_LIKE.to_dict()) == STACK_LIKE


def test_micrometre_conversion_keeps_the_loop():
    v = _sine_drive()
    z_si = simulate_hysteresis(v, STACK_LIKE)
    # The same model integrated in micrometres by hand (explicit fine Euler).
    z_um, out = 0.0, []
    k_v, a, beta, gamma, n = 0.266, -0.07764, 0.018003, 0.004771, 1.51
    for v0, v1 in zip(np.r_[v[0], v[:-1]], v):
        for _ in range(200):
            dv = (v1 - v0) / 200
            branch = 1.0 if dv * z_um >= 0 else -1.0
            z_um += dv * (a - (gamma + beta * branch) * abs(z_um) ** n)
        out.append(z_um)
    assert k_v > 0
    np.testing.assert_allclose(z_si * 1e6, out, atol=2e-3 * np.ptp(out))
