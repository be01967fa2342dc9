"""Tests of the simulated piezo plant against analytic responses."""

import math

from hvi_ros.core.bouc_wen import BoucWenParams, simulate_output
from hvi_ros.core.plant import PiezoPlant, PlantParams
import numpy as np
import pytest

STACK_LIKE = BoucWenParams.from_micrometres(0.266, -0.07764, 0.018003, 0.004771, 1.51)
# Without hysteresis the quasi-static displacement is k_v v + y0 exactly.
LINEAR = BoucWenParams(k_v=2e-7, A=0.0, beta=0.0, gamma=0.0, n=1.0, y0=1e-6)
# A mode so fast that it settles well within one sample.
FAST_MODE = {'natural_frequency_hz': 1e8, 'damping_ratio': 1.0}


def _step_response(zeta, omega, t):
    """Analytic unit-step response of w^2 / (s^2 + 2 zeta w s + w^2)."""
    if zeta < 1.0:
        omega_d = omega * math.sqrt(1.0 - zeta ** 2)
        return 1.0 - np.exp(-zeta * omega * t) * (
            np.cos(omega_d * t) + zeta / math.sqrt(1.0 - zeta ** 2) * np.sin(omega_d * t))
    if zeta == 1.0:
        return 1.0 - np.exp(-omega * t) * (1.0 + omega * t)
    root = omega * math.sqrt(zeta ** 2 - 1.0)
    s1, s2 = -zeta * omega + root, -zeta * omega - root
    return 1.0 - (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)


def _run(plant, commands, disturbances=None):
    if disturbances is None:
        disturbances = np.zeros(len(commands))
    return np.array([plant.step(v, d) for v, d in zip(commands, disturbances)])


@pytest.mark.parametrize('zeta', [0.0, 0.2, 1.0, 2.5])
def test_mode_step_response_matches_the_analytic_one(zeta):
    params = PlantParams(LINEAR, natural_frequency_hz=3000.0, damping_ratio=zeta, dt=1e-4)
    plant = PiezoPlant(params)
    y_start = LINEAR.y0
    y_end = LINEAR.k_v * 100.0 + LINEAR.y0
    y = _run(plant, np.full(300, 100.0))
    # The output returned by step k is the one at the end of its interval.
    t = params.dt * np.arange(1, 301)
    expected = y_start + (y_end - y_start) * _step_response(zeta, 2 * math.pi * 3000.0, t)
    np.testing.assert_allclose(y, expected, rtol=0.0, atol=1e-9 * (y_end - y_start))


def test_dc_gain_is_one():
    plant = PiezoPlant(PlantParams(LINEAR))
    y = _run(plant, np.full(400, 80.0))
    assert y[-1] == pytest.approx(LINEAR.k_v * 80.0 + LINEAR.y0, rel=1e-12)


def test_with_a_fast_mode_the_plant_is_the_bouc_wen_model():
    plant = PiezoPlant(PlantParams(STACK_LIKE, **FAST_MODE))
    t = np.arange(2000) * 1e-4
    v = 75.0 - 75.0 * np.cos(2 * math.pi * 20.0 * t) * np.exp(-t)
    y = _run(plant, v)
    # y[k] is the output at t[k] + dt, i.e. what the loop sees one sample later.
    expected = simulate_output(v, STACK_LIKE, v0=0.0)
    np.testing.assert_allclose(y, expected, rtol=0.0, atol=1e-9 * np.ptp(expected))


def test_amplifier_clamps_and_holds_non_finite_commands():
    plant = PiezoPlant(PlantParams(LINEAR, **FAST_MODE))
    assert plant.step(1000.0) == pytest.approx(LINEAR.k_v * 150.0 + LINEAR.y0)
    assert plant.applied_voltage == 150.0
    plant.step(-20.0)
    assert plant.applied_voltage == 0.0
    y_40 = plant.step(40.0)
    for bad in (math.nan, math.inf, -math.inf):
        assert plant.step(bad) == pytest.approx(y_40, rel=1e-12)
        assert plant.applied_voltage == 40.0
    assert np.all(np.isfinite(plant.state))


def test_creep_approaches_its_gain_with_the_time_constant():
    gain, tau, dt = 0.05, 0.1, 1e-4
    plant = PiezoPlant(PlantParams(LINEAR, creep_gain=gain, creep_time_constant_s=tau, dt=dt,
                                   **FAST_MODE))
    steps = 3000
    y = _run(plant, np.full(steps, 100.0))
    y_s = LINEAR.k_v * 100.0 + LINEAR.y0
    t = dt * np.arange(1, steps + 1)
    # c' = (gain y_s - c) / tau from c(0) = gain * y0 (at rest at 0 V).
    c0 = gain * LINEAR.y0
    creep = gain * y_s + (c0 - gain * y_s) * np.exp(-t / tau)
    # The fast mode lags a ramp by 2 zeta / w, a relative error of ~1e-9 here.
    np.testing.assert_allclose(y, y_s + creep, rtol=1e-8)


def test_reset_puts_the_plant_at_rest():
    plant = PiezoPlant(PlantParams(LINEAR, creep_gain=0.1))
    plant.reset(voltage=500.0)
    assert plant.applied_voltage == 150.0
    y = _run(plant, np.full(100, 150.0))
    np.testing.assert_allclose(y, 1.1 * (LINEAR.k_v * 150.0 + LINEAR.y0), rtol=1e-12)


def test_reset_to_an_initial_hysteretic_state():
    """At rest with z0: the output holds k_v v + y0 + z0, and the loop goes on from z0."""
    z0 = -1.5e-6
    plant = PiezoPlant(PlantParams(STACK_LIKE, **FAST_MODE))
    plant.reset(voltage=40.0, z=z0)
    assert plant.displacement == pytest.approx(STACK_LIKE.k_v * 40.0 + STACK_LIKE.y0 + z0,
                                               rel=1e-12)
    v = 40.0 + 30.0 * np.sin(np.linspace(0.0, 6.0 * math.pi, 1200))
    expected = simulate_output(v, STACK_LIKE, z0=z0, v0=40.0)
    np.testing.assert_allclose(_run(plant, v), expected, rtol=0.0, atol=1e-9 * np.ptp(expected))


def test_disturbance_adds_to_the_output_only():
    params = PlantParams(STACK_LIKE)
    v = np.linspace(0.0, 120.0, 500)
    d = np.where(np.arange(500) < 250, 1e-7 * np.sin(np.arange(500)), 0.0)
    d[10] = math.nan
    clean = _run(PiezoPlant(params), v)
    disturbed = _run(PiezoPlant(params), v, d)
    np.testing.assert_allclose(disturbed - clean, np.nan_to_num(d), rtol=0.0, atol=1e-20)


@pytest.mark.parametrize('changes', [
    {'v_min': 150.0}, {'v_max': math.nan}, {'natural_frequency_hz': 0.0},
    {'damping_ratio': -0.1}, {'creep_gain': -0.5}, {'creep_time_constant_s': 0.0},
    {'dt': -1e-4}, {'hysteresis': {'k_v': 1.0}},
])
def test_invalid_parameters_are_rejected(changes):
    values = {'hysteresis': STACK_LIKE, **changes}
    with pytest.raises(ValueError):
        PlantParams(**values)
