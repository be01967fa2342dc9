"""Tests of the bumpless hand-overs: the parking ramp, the held start, the integral bleed."""

from fractions import Fraction
import math

from hvi_ros.core.bouc_wen import simulate_hysteresis
from hvi_ros.core.bumpless import holding_integral, IntegralBleed, ramp, rested_hysteresis
from hvi_ros.core.controller import HybridControlLaw
from hvi_ros.core.pi import PIController, PIParams
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hypothesis import example, given
from hypothesis import strategies as st
import numpy as np
import pytest

K_V = CALIBRATED_HYSTERESIS.k_v
DT = 1e-4


def test_ramp_steps_at_the_limit_and_lands_on_the_target():
    np.testing.assert_allclose(ramp(40.0, 30.0, 2.5), [37.5, 35.0, 32.5, 30.0])
    np.testing.assert_allclose(ramp(30.0, 31.2, 0.5), [30.5, 31.0, 31.2])


def test_ramp_without_a_limit_or_distance_is_one_sample():
    assert list(ramp(40.0, 30.0, 0.0)) == [30.0]
    assert list(ramp(30.0, 30.0, 1.0)) == [30.0]


def test_ramp_does_not_end_on_a_repeat_of_its_target():
    # 0.1 V / 1 mV is 100 plus a rounding error: 101 samples ended 1.1, 1.1.
    samples = ramp(1.0, 1.1, 0.001)
    assert samples.size == 100
    assert samples[-2] < samples[-1] == 1.1


@given(st.floats(0.0, 150.0), st.floats(0.0, 150.0), st.floats(1e-3, 200.0))
@example(1.0, 1.1, 0.001)
def test_ramp_is_the_shortest_slew_limited_path(v_from, v_to, max_step):
    samples = ramp(v_from, v_to, max_step)
    assert samples[-1] == v_to
    steps = np.abs(np.diff(np.concatenate([[v_from], samples])))
    assert np.all(steps <= max_step + 1e-12)
    # Counted in exact arithmetic on the floats given; one sample fewer only
    # where that count's last step would be below the voltages' rounding.
    shortest = max(1, math.ceil(abs(Fraction(v_to) - Fraction(v_from)) / Fraction(max_step)))
    assert samples.size in (shortest, shortest - 1)
    if samples.size > 1:
        assert np.all(steps > 0.0)


@pytest.mark.parametrize('bad', [(math.nan, 1.0, 1.0), (1.0, math.inf, 1.0), (1.0, 2.0, -1.0)])
def test_ramp_refuses_non_finite_voltages_and_negative_steps(bad):
    with pytest.raises(ValueError):
        ramp(*bad)


@pytest.mark.parametrize('mode', ['pi', 'hybrid'])
@pytest.mark.parametrize('valid', [True, False])
def test_holding_integral_makes_the_law_output_the_held_voltage(mode, valid):
    pi = PIParams(p=0.4, i=3000.0, dt=DT)
    law = HybridControlLaw(mode, K_V, pi, 0.0, 150.0)
    y_d, v_ff, y_m, held = K_V * 60.0, 63.0, K_V * 57.0, 21.0
    law.reset(voltage=held, setpoint=y_d)
    error = (y_d - y_m) / K_V if valid else 0.0
    law.pi.reset(integral=holding_integral(held, v_ff if mode == 'hybrid' else 0.0, pi.p,
                                           error))
    assert law.step(y_d, v_ff, y_m, valid) == pytest.approx(held, abs=1e-12)


def test_bleed_decays_the_integral_exponentially_without_new_errors():
    pi = PIController(PIParams(p=0.3, i=0.0, dt=DT))
    pi.reset(integral=12.0)
    bleed = IntegralBleed()
    assert bleed.start(pi, 0.01, DT) == 12.0
    commands = [pi.command]
    for _ in range(500):
        bleed.apply(pi)
        commands.append(pi.step(0.0, 40.0))
    k = np.arange(1, 501)
    np.testing.assert_allclose(np.array(commands[1:]) - 40.0, 12.0 * np.exp(-k * DT / 0.01),
                               rtol=1e-9)
    # The largest change per sample is the integral times dt / T.
    assert np.max(np.abs(np.diff(commands[1:]))) <= 12.0 * DT / 0.01
    assert bleed.remaining == pytest.approx(12.0 * math.exp(-500 * DT / 0.01), rel=1e-9)


def test_bleed_keeps_what_the_pi_integrates_meanwhile():
    params = PIParams(p=0.3, i=2000.0, dt=DT)
    bled, plain = PIController(params), PIController(params)
    for pi in (bled, plain):
        pi.reset(integral=-8.0)
    bleed = IntegralBleed()
    bleed.start(bled, 0.005, DT)
    for k in range(1, 301):
        bleed.apply(bled)
        for pi in (bled, plain):
            pi.step(0.01, 50.0)
        # Superposition: the bled integral is the plain one less the removed share.
        assert bled.integral == pytest.approx(
            plain.integral + 8.0 * (1.0 - math.exp(-k * DT / 0.005)), abs=1e-9)


def test_bleed_refuses_a_time_constant_that_is_not_positive():
    with pytest.raises(ValueError):
        IntegralBleed().start(PIController(PIParams(p=0.3, i=1.0)), 0.0, DT)


@pytest.mark.parametrize('v_start, v_rest', [(110.0, 15.0), (20.0, 60.0)])
def test_rested_hysteresis_is_the_model_along_the_ramp(v_start, v_rest):
    z_start = simulate_hysteresis(np.linspace(15.0, v_start, 200), CALIBRATED_HYSTERESIS)[-1]
    path = np.linspace(v_start, v_rest, 2001)[1:]
    along = simulate_hysteresis(path, CALIBRATED_HYSTERESIS, z0=z_start, v0=v_start)[-1]
    rested = rested_hysteresis(CALIBRATED_HYSTERESIS, v_start, z_start, v_rest)
    assert rested == pytest.approx(along, abs=1e-6 * abs(z_start) + 1e-12)
    assert rested != pytest.approx(z_start)
