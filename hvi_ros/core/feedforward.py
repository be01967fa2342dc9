"""
Feedforward hysteresis compensators: the paper's observer and an exact inverse.

``PaperFeedforward`` is eq. (18), errata fixed; ``InverseFeedforward``
solves ``k_v v + y0 + z(v) = y_d`` exactly, for a monotone loop. Both
clamp to the amplifier limits and invert the predicted setpoint.
"""

import math

from hvi_ros.core._jit import njit
from hvi_ros.core.bouc_wen import (
    advance_z, DEFAULT_MAX_DV, hysteresis_slope, integrate_branch, monotonicity, step_limit,
)
from hvi_ros.core.prediction import predicted_setpoint, SetpointPredictor
from hvi_ros.core.stepper import require_type
import numpy as np

__all__ = ['InverseFeedforward', 'PaperFeedforward']

# Coefficient layout shared by both kernels.
_K_V, _A, _BETA, _GAMMA, _N, _Y0, _MAX_DV, _V_MIN, _V_MAX = range(9)


@njit
def _advance_z_in_output(z, dy, a, beta, gamma, n, k_v, max_dy):
    # Same scheme as bouc_wen.advance_z, with the output as variable.
    direction = 1.0 if dy > 0.0 else -1.0
    # dz/dy = s / (k_v + s) changes with z k_v / (k_v + s)^2 times faster
    # than s does: the same accuracy rule as the forward model, in y.
    s = hysteresis_slope(z, direction, a, beta, gamma, n)
    h_v = step_limit(z, a, beta, gamma, n, max_dy / k_v)
    h_y = min(max_dy, h_v * (k_v + s) ** 2 / k_v)
    steps = int(math.ceil(abs(dy) / max(h_y, max_dy / 64.0)))
    return integrate_branch(z, dy / steps, steps, direction, a, beta, gamma, n, k_v)


@njit
def inverse_feedforward_step(state, coeffs, y_d):
    """Return the voltage where the model's output is ``y_d``; clamped, the model follows."""
    v, z = state[0], state[1]
    if not math.isfinite(y_d):
        return v
    k_v, a, beta, gamma, n = coeffs[_K_V], coeffs[_A], coeffs[_BETA], coeffs[_GAMMA], coeffs[_N]
    # Beyond the linear reach the setpoint may lie beyond what a voltage
    # limit reaches: then the answer is that limit, read off the forward
    # model, instead of an integration over all of the setpoint's distance
    # (a setpoint of 1 m would take millions of sub-steps).
    v_limit = coeffs[_V_MAX] if y_d > k_v * coeffs[_V_MAX] + coeffs[_Y0] else (
        coeffs[_V_MIN] if y_d < k_v * coeffs[_V_MIN] + coeffs[_Y0] else v)
    if v_limit != v:
        z_limit = advance_z(z, v_limit - v, a, beta, gamma, n, coeffs[_MAX_DV])
        if (y_d - (k_v * v_limit + coeffs[_Y0] + z_limit)) * (v_limit - v) >= 0.0:
            state[0] = v_limit
            state[1] = z_limit
            return v_limit
    dy = y_d - (k_v * v + coeffs[_Y0] + z)
    if dy != 0.0:
        z_new = _advance_z_in_output(z, dy, a, beta, gamma, n, k_v, k_v * coeffs[_MAX_DV])
        v_new = (y_d - coeffs[_Y0] - z_new) / k_v
        v_limited = min(max(v_new, coeffs[_V_MIN]), coeffs[_V_MAX])
        if v_limited != v_new:
            z_new = advance_z(z, v_limited - v, a, beta, gamma, n, coeffs[_MAX_DV])
        state[0] = v_limited
        state[1] = z_new
    return state[0]


@njit
def paper_feedforward_step(state, coeffs, y_d):
    """Return the paper's feedforward for ``y_d``; ``state`` is ``[v_r, z_hat, v_ff]``."""
    if not math.isfinite(y_d):
        return state[2]
    k_v = coeffs[_K_V]
    v_r = (y_d - coeffs[_Y0]) / k_v
    z_hat = advance_z(state[1], v_r - state[0], coeffs[_A], coeffs[_BETA], coeffs[_GAMMA],
                      coeffs[_N], coeffs[_MAX_DV])
    state[0] = v_r
    state[1] = z_hat
    state[2] = min(max(v_r - z_hat / k_v, coeffs[_V_MIN]), coeffs[_V_MAX])
    return state[2]


class _Feedforward:
    """Common set-up of both compensators: coefficients, limits, prediction, state."""

    _state_size = 2
    _voltage_index = 0

    def __init__(self, params, v_min=0.0, v_max=150.0, max_dv=DEFAULT_MAX_DV,
                 prediction_samples=0.0, prediction_order=2):
        if not (math.isfinite(v_min) and math.isfinite(v_max) and v_min < v_max):
            raise ValueError(f'need finite v_min < v_max, got {v_min!r} and {v_max!r}')
        if not max_dv > 0.0:
            raise ValueError(f'max_dv must be > 0 V, got {max_dv!r}')
        self.params = params
        self.v_min = float(v_min)
        self.v_max = float(v_max)
        self.coeffs = np.append(params.coeffs(), [max_dv, v_min, v_max])
        self.predictor = SetpointPredictor(prediction_samples, prediction_order)
        self.state = np.zeros(self._state_size)
        self.reset()

    def reset(self, v=None, z=0.0):
        """Rest at ``v`` [V] (``v_min``) and ``z`` [m], with a new setpoint history."""
        self.rest_at(self.v_min if v is None else v, z)
        self.predictor.reset()

    def rest_at(self, v, z):
        """Rest the model at ``v`` [V] and ``z`` [m], keeping the setpoint history."""
        v = float(v)
        self.state[:] = 0.0
        self.state[0] = v
        self.state[1] = z
        self.state[self._voltage_index] = v

    @property
    def voltage(self):
        """Last feedforward voltage [V]."""
        return float(self.state[self._voltage_index])

    @property
    def z(self):
        """Hysteretic displacement of the model (the observer's for the paper's) [m]."""
        return float(self.state[1])

    @property
    def model_voltage(self):
        """Voltage the model's ``z`` belongs to [V]: the output, or the paper's ``v_r``."""
        return float(self.state[0])

    def snapshot(self):
        """Return a copy of the state and the setpoint history, for :meth:`restore`."""
        return self.state.copy(), self.predictor.state.copy()

    def restore(self, snapshot):
        """Go back to a :meth:`snapshot` of this compensator."""
        self.state[:], self.predictor.state[:] = snapshot

    def carry_state_from(self, old):
        """Continue from ``old``'s setpoint history and state (of the other kind, its v and z)."""
        if type(old) is type(self):
            self.state[:] = old.state
        else:
            self.rest_at(require_type(old, _Feedforward).voltage, old.z)
        self.predictor.carry_state_from(old.predictor)

    def step(self, y_d, preview=math.nan):
        """Return the voltage [V] for ``y_d`` [m], predicted unless ``preview`` [m] is finite."""
        target = predicted_setpoint(self.predictor.state, self.predictor.coeffs, float(y_d),
                                    float(preview))
        return self._kernel(self.state, self.coeffs, target)


class InverseFeedforward(_Feedforward):
    """
    Exact inverse of a monotone Bouc-Wen model, one setpoint at a time.

    ``ValueError`` if the limits are invalid or the loop not monotone over them.

    Parameters
    ----------
    params : BoucWenParams
        Identified model.
    v_min, v_max, max_dv : float, optional
        Voltage limits and largest integration sub-step [V].
    prediction_samples, prediction_order : float, int, optional
        Horizon [samples] (0 = none) and degree of the setpoint prediction.

    """

    _kernel = staticmethod(inverse_feedforward_step)

    def __init__(self, params, v_min=0.0, v_max=150.0, max_dv=DEFAULT_MAX_DV,
                 prediction_samples=0.0, prediction_order=2):
        report = monotonicity(params, v_min, v_max, max_dv) if v_min < v_max else None
        if report is not None and not report.is_monotone:
            raise ValueError(
                'the Bouc-Wen loop is not monotone over the voltage range (smallest slope '
                f'{report.min_slope:.3g} m/V), so it has no inverse')
        super().__init__(params, v_min, v_max, max_dv, prediction_samples, prediction_order)


class PaperFeedforward(_Feedforward):
    """
    The paper's feedforward: observer driven by the reference voltage.

    Parameters
    ----------
    params, v_min, v_max, max_dv, prediction_samples, prediction_order
        As for :class:`InverseFeedforward`.

    """

    _state_size = 3
    _voltage_index = 2
    _kernel = staticmethod(paper_feedforward_step)
