"""Tests of the hybrid control law: modes, limits, delay, invalid data."""

import math

from hvi_ros.core.controller import CONTROL_MODES, HybridControlLaw
from hvi_ros.core.pi import PIParams
from hvi_ros.core.presets import DEFAULT_PI
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

K_V = 2.65e-7
PI = PIParams(p=0.5, i=2000.0, dt=1e-4)


def _law(mode, **kwargs):
    law = HybridControlLaw(mode, K_V, PI, 0.0, 150.0, **kwargs)
    law.reset(voltage=20.0, setpoint=K_V * 20.0)
    return law


def test_open_loop_is_the_linear_inverse():
    law = HybridControlLaw('open_loop', K_V, PI, 0.0, 150.0, y0=1e-6)
    assert law.step(K_V * 40.0 + 1e-6, math.nan, math.nan) == pytest.approx(40.0)


def test_feedforward_passes_the_compensator_voltage():
    assert _law('feedforward').step(K_V * 40.0, 42.5, math.nan) == 42.5


@pytest.mark.parametrize('measurement_delay, compared_with', [(0, (30.0, 40.0)),
                                                              (1, (20.0, 30.0))])
def test_hybrid_compares_the_measurement_with_the_setpoint_of_its_instant(
        measurement_delay, compared_with):
    # By default the measurement is of the setpoint's own instant; one
    # sample older, it meets the setpoint of the previous sample.
    law = _law('hybrid', measurement_delay=measurement_delay)
    y_m = K_V * 19.0
    first, second = compared_with
    assert law.step(K_V * 30.0, 31.0, y_m) == pytest.approx(31.0 + PI.p * (first - 19.0))
    integral = PI.i * PI.dt * (first - 19.0)
    assert law.step(K_V * 40.0, 41.0, y_m) == pytest.approx(
        41.0 + PI.p * (second - 19.0) + integral)


def test_a_fractional_measurement_delay_interpolates_the_setpoints():
    law = _law('pi', measurement_delay=2.25)
    for volts in (30.0, 40.0, 50.0, 60.0):
        law.step(K_V * volts, math.nan, K_V * 10.0)
    error = law.pi.state[3]
    # 2.25 samples before 60 V: between 40 V and 30 V, a quarter of the way.
    assert error == pytest.approx(40.0 - 0.25 * 10.0 - 10.0)


def test_pi_mode_has_no_feedforward():
    law = _law('pi')
    assert law.step(K_V * 30.0, 99.0, K_V * 20.0) == pytest.approx(PI.p * 10.0)


def test_invalid_measurement_freezes_the_integral_and_drops_p():
    law = _law('hybrid')
    for _ in range(50):
        law.step(K_V * 30.0, 30.0, K_V * 29.0)
    frozen = law.pi.integral
    for _ in range(50):
        v = law.step(K_V * 30.0, 30.0, math.nan, measurement_valid=False)
        assert v == pytest.approx(30.0 + frozen)
    assert law.pi.integral == frozen


def test_slew_rate_limits_each_step():
    law = _law('feedforward', max_slew_rate=1e4)
    steps = [law.step(K_V * 100.0, 100.0, math.nan) for _ in range(3)]
    assert steps == pytest.approx([21.0, 22.0, 23.0])


def _slew_limited_step(mode, strategy, target=100.0, slew=2e4, samples=400):
    """
    Step the setpoint from rest at 0 V to ``target`` volts worth, slew-limited.

    The plant is a pure gain seen one sample later, ``y[k] = k_v v[k-1]``,
    so the drive itself shows any overshoot, without hysteresis or dynamics.
    """
    law = HybridControlLaw(mode, K_V, DEFAULT_PI.replace(antiwindup_strategy=strategy),
                           0.0, 150.0, max_slew_rate=slew)
    law.reset(voltage=0.0, setpoint=0.0)
    v, drive = 0.0, []
    for _ in range(samples):
        v = law.step(K_V * target, target if mode == 'hybrid' else math.nan, K_V * v)
        drive.append(v)
    return np.array(drive)


@pytest.mark.parametrize('mode', ['pi', 'hybrid'])
@pytest.mark.parametrize('strategy', ['back_calculation', 'conditional_integration'])
def test_a_slew_limited_step_does_not_wind_up(mode, strategy):
    drive = _slew_limited_step(mode, strategy)
    if mode == 'hybrid':
        # The feedforward asks for the target at once: the drive ramps at
        # the slew limit ...
        ramp = DEFAULT_PI.dt * 2e4
        np.testing.assert_allclose(drive[:45], ramp * np.arange(1, 46), rtol=1e-12)
    # ... and the ramp ends at the target: no integral was wound up during it.
    assert drive.max() <= 100.0 + 0.5
    assert drive[-1] == pytest.approx(100.0, abs=1e-6)


def test_without_antiwindup_the_slew_limited_step_overshoots():
    # The reference point of the test above: the integral winds up while the
    # slew limit holds the drive back, and the drive overshoots by far.
    assert _slew_limited_step('pi', 'none').max() > 110.0


@pytest.mark.parametrize('mode', CONTROL_MODES)
def test_non_finite_setpoint_holds_the_last_voltage(mode):
    law = _law(mode)
    assert law.step(math.nan, 50.0, K_V * 20.0) == 20.0


@pytest.mark.parametrize('kwargs, reason', [
    ({'mode': 'fast'}, 'mode'), ({'k_v': 0.0}, 'k_v'), ({'v_min': 150.0}, 'v_min'),
    ({'max_slew_rate': -1.0}, 'max_slew_rate'), ({'measurement_delay': 8.5}, 'measurement_delay'),
    ({'measurement_delay': -0.1}, 'measurement_delay'),
])
def test_bad_values_are_refused_with_a_reason(kwargs, reason):
    arguments = {'mode': 'hybrid', 'k_v': K_V, 'pi': PI, 'v_min': 0.0, 'v_max': 150.0}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=reason):
        HybridControlLaw(**arguments)


ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)


@settings(max_examples=200, deadline=None)
@given(mode=st.sampled_from(CONTROL_MODES),
       inputs=st.lists(st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT, st.booleans()),
                       min_size=1, max_size=60))
def test_drive_never_leaves_its_limits(mode, inputs):
    law = HybridControlLaw(mode, K_V, PI, 5.0, 120.0, max_slew_rate=2e5)
    law.reset(voltage=50.0)
    last = 50.0
    for y_d, v_ff, y_m, valid in inputs:
        v = law.step(y_d, v_ff, y_m, valid)
        assert 5.0 <= v <= 120.0
        assert abs(v - last) <= 2e5 * PI.dt * (1 + 1e-12)
        last = v
