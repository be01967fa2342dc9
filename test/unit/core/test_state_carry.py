"""Tests of the named state of the step objects and of carrying it to new parameters."""

import math

from hvi_ros.core.controller import HybridControlLaw
from hvi_ros.core.feedforward import InverseFeedforward, PaperFeedforward
from hvi_ros.core.isolation import IsolationLaw, PassiveStage, PassiveStageParams
from hvi_ros.core.pi import PIController
from hvi_ros.core.plant import PiezoPlant
from hvi_ros.core.prediction import SetpointPredictor
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR,
)
from hvi_ros.core.sensor import CapacitiveSensor
import numpy as np
import pytest

K_V = CALIBRATED_HYSTERESIS.k_v
N = 300


def _setpoints(count, phase=0.0):
    k = np.arange(count)
    return K_V * (60.0 + 45.0 * np.sin(2.0 * np.pi * 60.0 * 1e-4 * k + phase))


def _law(mode='hybrid', **kwargs):
    return HybridControlLaw(mode, K_V, DEFAULT_PI, max_slew_rate=2e5, measurement_delay=1.5,
                            **kwargs)


def _inputs(count, seed):
    rng = np.random.default_rng(seed)
    y_d = _setpoints(count)
    return [(y, 60.0 + 45.0 * math.sin(0.01 * k), y + 2e-8 * rng.standard_normal(), k % 37 != 0)
            for k, y in enumerate(y_d)]


# Each case: (build, step) with build() making a fresh object of the same
# parameters and step(obj, k) one sample of a fixed input sequence.
_SETPOINTS = _setpoints(2 * N)
_LAW_INPUTS = _inputs(2 * N, 1)
_CASES = {
    'plant': (lambda: PiezoPlant(CALIBRATED_PLANT), lambda o, k: o.step(_SETPOINTS[k] / K_V)),
    'sensor': (lambda: CapacitiveSensor(DEFAULT_SENSOR), lambda o, k: o.step(_SETPOINTS[k])),
    'pi': (lambda: PIController(DEFAULT_PI),
           lambda o, k: o.step((_SETPOINTS[k] - _SETPOINTS[k - 3]) / K_V, 60.0)),
    'passive stage': (lambda: PassiveStage(PassiveStageParams(8.0, 0.1, 1e-4)),
                      lambda o, k: o.step(_SETPOINTS[k])),
    'hybrid law': (_law, lambda o, k: o.step(*_LAW_INPUTS[k])),
    'inverse': (lambda: InverseFeedforward(CALIBRATED_HYSTERESIS, prediction_samples=1.0),
                lambda o, k: o.step(_SETPOINTS[k])),
    'paper': (lambda: PaperFeedforward(CALIBRATED_HYSTERESIS, prediction_samples=1.0),
              lambda o, k: o.step(_SETPOINTS[k])),
    'predictor': (lambda: SetpointPredictor(1.0, 2), lambda o, k: o.step(_SETPOINTS[k])),
    'isolation law': (lambda: IsolationLaw(1.0), lambda o, k: o.step(1e-7 * _SETPOINTS[k] / K_V)),
}


@pytest.mark.parametrize('name', sorted(_CASES))
def test_a_carried_state_continues_bit_for_bit(name):
    build, step = _CASES[name]
    old = build()
    for k in range(N):
        step(old, k)
    new = build()
    new.carry_state_from(old)
    old_out = [step(old, k) for k in range(N, 2 * N)]
    new_out = [step(new, k) for k in range(N, 2 * N)]
    np.testing.assert_array_equal(new_out, old_out)
    # Without the carry the fresh object does not continue: the test can fail.
    assert [step(build(), k) for k in range(N, N + 5)] != old_out[:5]


@pytest.mark.parametrize('name', sorted(_CASES))
def test_carrying_from_another_kind_is_refused(name):
    build, _ = _CASES[name]
    with pytest.raises(ValueError):
        build().carry_state_from(object())


def test_the_pi_carries_its_state_bumplessly_to_new_gains():
    old = PIController(DEFAULT_PI)
    for k in range(N):
        old.step(0.5 * math.sin(0.05 * k), 60.0)
    error = 0.5 * math.sin(0.05 * N)
    reference = PIController(DEFAULT_PI)
    reference.carry_state_from(old)
    reference.set_params(DEFAULT_PI.replace(p=0.9))
    new = PIController(DEFAULT_PI.replace(p=0.9))
    new.carry_state_from(old)
    np.testing.assert_array_equal(new.state, reference.state)
    # The next command with the same error is the one of the old gains.
    last_error = 0.5 * math.sin(0.05 * (N - 1))
    assert new.step(last_error, 60.0) == pytest.approx(old.step(last_error, 60.0), abs=1e-12)
    assert new.step(error, 60.0) != old.step(error, 60.0)


def test_the_law_moves_its_last_output_into_new_limits():
    old = _law()
    old.reset(voltage=120.0, setpoint=K_V * 120.0)
    old.pi.reset(integral=60.0)
    new = _law(v_max=100.0)
    new.carry_state_from(old)
    assert new.voltage == 100.0
    assert new.pi.integral == old.pi.integral
    np.testing.assert_array_equal(new.state[1:], old.state[1:])


def test_the_voltage_setter_holds_the_output_within_the_limits():
    law = _law(v_min=5.0, v_max=100.0)
    law.voltage = 42.0
    assert law.voltage == 42.0
    law.voltage = 130.0
    assert law.voltage == 100.0
    law.voltage = -3.0
    assert law.voltage == 5.0
    # The slew window is centred on it: 2e5 V/s at 10 kHz is 20 V a sample.
    law.voltage = 42.0
    assert law.step(K_V * 140.0, 140.0, K_V * 42.0) == pytest.approx(62.0)


@pytest.mark.parametrize('old_kind, new_kind', [(InverseFeedforward, PaperFeedforward),
                                                (PaperFeedforward, InverseFeedforward)])
def test_a_compensator_of_the_other_kind_rests_at_the_old_voltage_and_z(old_kind, new_kind):
    old = old_kind(CALIBRATED_HYSTERESIS, prediction_samples=1.0)
    for y in _setpoints(N):
        old.step(y)
    new = new_kind(CALIBRATED_HYSTERESIS, prediction_samples=2.0, prediction_order=1)
    new.carry_state_from(old)
    assert (new.voltage, new.z, new.model_voltage) == (old.voltage, old.z, old.voltage)
    np.testing.assert_array_equal(new.predictor.state, old.predictor.state)
    # Equal to a reset there followed by the old history.
    reference = new_kind(CALIBRATED_HYSTERESIS, prediction_samples=2.0, prediction_order=1)
    reference.reset(v=old.voltage, z=old.z)
    reference.predictor.state[:] = old.predictor.state
    y = _setpoints(N + 20)[N:]
    np.testing.assert_array_equal([new.step(v) for v in y], [reference.step(v) for v in y])


@pytest.mark.parametrize('kind', [InverseFeedforward, PaperFeedforward])
def test_named_state_of_a_compensator(kind):
    compensator = kind(CALIBRATED_HYSTERESIS)
    for y in _setpoints(50):
        compensator.step(y)
    assert compensator.z == compensator.state[1]
    assert compensator.model_voltage == compensator.state[0]
    if kind is PaperFeedforward:
        # The observer is driven by v_r = (y_d - y0) / k_v, not by its output.
        assert compensator.model_voltage == pytest.approx(_setpoints(50)[-1] / K_V, rel=1e-12)
        assert compensator.model_voltage != compensator.voltage
    else:
        assert compensator.model_voltage == compensator.voltage


@pytest.mark.parametrize('kind', [InverseFeedforward, PaperFeedforward])
def test_snapshot_and_restore_undo_a_step(kind):
    compensator = kind(CALIBRATED_HYSTERESIS, prediction_samples=1.0)
    y = _setpoints(60)
    for value in y[:50]:
        compensator.step(value)
    snapshot = compensator.snapshot()
    expected = [compensator.step(value) for value in y[50:]]
    compensator.restore(snapshot)
    assert [compensator.step(value) for value in y[50:]] == expected
    # The snapshot is a copy: stepping did not change it.
    assert not np.array_equal(snapshot[0], compensator.state)


@pytest.mark.parametrize('kind', [InverseFeedforward, PaperFeedforward])
def test_rest_at_keeps_the_setpoint_history(kind):
    compensator = kind(CALIBRATED_HYSTERESIS, prediction_samples=1.0)
    for value in _setpoints(50):
        compensator.step(value)
    history = compensator.predictor.state.copy()
    compensator.rest_at(40.0, 1e-7)
    assert (compensator.voltage, compensator.model_voltage, compensator.z) == (40.0, 40.0, 1e-7)
    np.testing.assert_array_equal(compensator.predictor.state, history)
    compensator.reset(v=40.0, z=1e-7)
    assert compensator.predictor.state[-1] == 0.0
