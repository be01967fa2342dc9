"""
Setpoint prediction across the loop delay, and preview.

A compensator inverts the setpoint of the instant its drive acts, ``horizon``
samples ahead: Lagrange extrapolation, or a source's preview. Its error and
noise gain are in docs/models.md.
"""

import math
import numbers

from hvi_ros.core._jit import njit
from hvi_ros.core.stepper import require_type
import numpy as np

__all__ = [
    'MAX_PREDICTION_HORIZON', 'MAX_PREDICTION_ORDER', 'SetpointPredictor',
    'extrapolation_weights',
]

MAX_PREDICTION_ORDER = 4
"""Highest degree of the extrapolating polynomial."""

MAX_PREDICTION_HORIZON = 10.0
"""Longest horizon [samples]; farther, a polynomial is no prediction."""

# state: the last MAX_PREDICTION_ORDER + 1 setpoints, oldest first, then 1.0
# once the first setpoint has filled them (0.0 after a reset).
# coeffs: the weights of those setpoints, oldest first (zero beyond the order).
_SIZE = MAX_PREDICTION_ORDER + 1
_STARTED = _SIZE


def extrapolation_weights(order, horizon):
    """
    Return the Lagrange weights that extrapolate equally spaced samples.

    Parameters
    ----------
    order : int
        Degree of the polynomial, 0 to ``MAX_PREDICTION_ORDER``.
    horizon : float
        How far after the newest sample it is evaluated [samples].

    Returns
    -------
    numpy.ndarray
        ``order + 1`` weights of the samples at ``-order, ..., 0``.

    """
    nodes = np.arange(-order, 1, dtype=float)
    weights = np.ones(order + 1)
    for j, node in enumerate(nodes):
        for other in np.delete(nodes, j):
            weights[j] *= (horizon - other) / (node - other)
    return weights


@njit
def predicted_setpoint(state, coeffs, y_d, preview):
    """Remember a finite ``y_d``; return a finite ``preview``, else the prediction."""
    if not math.isfinite(y_d):
        return y_d
    if state[_STARTED] == 0.0:
        state[:_SIZE] = y_d
        state[_STARTED] = 1.0
    prediction = 0.0
    for j in range(_SIZE - 1):
        state[j] = state[j + 1]
        prediction += coeffs[j] * state[j]
    state[_SIZE - 1] = y_d
    prediction += coeffs[_SIZE - 1] * y_d
    if math.isfinite(preview):
        return preview
    return prediction


def _checked(name, value, high, integer):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or (integer and not isinstance(value, numbers.Integral)) \
            or not 0 <= value <= high:
        kind = 'an integer' if integer else 'a number'
        raise ValueError(f'{name} must be {kind} from 0 to {high:g}, got {value!r}')
    return value


class SetpointPredictor:
    """
    Polynomial prediction of the setpoint, one sample at a time.

    Parameters
    ----------
    horizon : float, optional
        How far ahead [samples], 0 to ``MAX_PREDICTION_HORIZON``; 0 = off.
    order : int, optional
        Degree of the polynomial, 0 to ``MAX_PREDICTION_ORDER``.

    """

    def __init__(self, horizon=0.0, order=2):
        self.horizon = float(_checked('prediction horizon', horizon, MAX_PREDICTION_HORIZON,
                                      False))
        self.order = int(_checked('prediction order', order, MAX_PREDICTION_ORDER, True))
        self.coeffs = np.zeros(_SIZE)
        self.coeffs[_SIZE - 1 - self.order:] = extrapolation_weights(self.order, self.horizon)
        self.state = np.zeros(_SIZE + 1)

    def reset(self):
        """Forget the setpoints: the next one fills the history."""
        self.state[:] = 0.0

    def carry_state_from(self, old):
        """Continue from the setpoint history of ``old``, of any horizon and order."""
        self.state[:] = require_type(old, SetpointPredictor).state

    def step(self, y_d, preview=math.nan):
        """Remember ``y_d`` [m]; return a finite ``preview`` [m], else the prediction."""
        return predicted_setpoint(self.state, self.coeffs, float(y_d), float(preview))
