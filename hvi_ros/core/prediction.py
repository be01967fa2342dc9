"""
Setpoint prediction across the loop delay, and preview.

The drive computed at sample ``k`` is held over the interval that follows
and shows in the output only later: one sample in lockstep at the earliest,
one latency in real time, plus the lag of the plant's own dynamics (its
mode and the zero-order hold). A compensator that inverts the setpoint of
sample ``k`` therefore produces it that much too late, and eqs. (22)-(23),
which compare output and setpoint of the same instant, count the lag as
error. The compensator inverts instead the setpoint predicted at the
instant its drive takes effect, ``horizon`` samples ahead:

* prediction: the polynomial through the last ``order + 1`` setpoints,
  evaluated ``horizon`` samples after the newest (Lagrange extrapolation,
  with weights computed once). A horizon of 0 passes the setpoint through
  unchanged, bit for bit: prediction off;
* preview: a source that knows its trajectory (the reference generator)
  gives the future setpoint itself, which is used instead of the
  prediction. An upstream controller that computes its setpoint sample by
  sample cannot.

The history starts with the first setpoint after a reset, as if it had
rested there: the setpoint before the first is unknown, and taking it for
anything else would start the prediction with a step.

For a smooth setpoint the prediction error is about
``h (h + 1) ... (h + order) / (order + 1)! dt^(order + 1) |y_d^(order + 1)|``:
0.6 nm for the paper's 60 Hz test at 10 kHz with ``order = 2`` and
``h = 1``. The price is noise and steps: white noise on the setpoint comes
out amplified by ``sqrt(sum(w^2))`` (4.4 for ``order = 2``, ``h = 1``), and
a step is overshot for ``order`` samples (by 3 times its size for that
case). Use prediction for smooth setpoints; a stepped one wants a lower
order, or preview.
"""

import math
import numbers

from hvi_ros.core._jit import njit
from hvi_ros.core.stepper import require_type
import numpy as np

__all__ = [
    'MAX_PREDICTION_HORIZON', 'MAX_PREDICTION_ORDER', 'SetpointPredictor',
    'extrapolation_weights', 'predicted_setpoint',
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
        How far after the newest sample the polynomial is evaluated
        [samples].

    Returns
    -------
    numpy.ndarray
        ``order + 1`` weights of the samples at ``-order, ..., -1, 0``
        (oldest first): the prediction is their weighted sum.

    """
    nodes = np.arange(-order, 1, dtype=float)
    weights = np.ones(order + 1)
    for j, node in enumerate(nodes):
        for other in np.delete(nodes, j):
            weights[j] *= (horizon - other) / (node - other)
    return weights


@njit
def predicted_setpoint(state, coeffs, y_d, preview):
    """
    Remember a setpoint and return the one the compensator is to invert.

    Parameters
    ----------
    state : numpy.ndarray
        The last setpoints, oldest first, and whether they were filled yet;
        updated in place with ``y_d`` when it is finite.
    coeffs : numpy.ndarray
        Extrapolation weights, aligned with ``state``.
    y_d : float
        Setpoint of this sample [m]; a non-finite value is returned as it
        is (the compensator then holds its output) and not remembered.
    preview : float
        Setpoint at the horizon given by the source [m]; when finite it is
        returned instead of the prediction.

    Returns
    -------
    float
        The preview if finite, else the prediction [m].

    """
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
        How far ahead to predict [samples], 0 to
        ``MAX_PREDICTION_HORIZON``; 0, the default, turns prediction off.
    order : int, optional
        Degree of the polynomial, 0 to ``MAX_PREDICTION_ORDER``.

    Raises
    ------
    ValueError
        If a value is out of range, with the reason.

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
        """
        Continue from the setpoint history of ``old``, of any horizon and order.

        Parameters
        ----------
        old : SetpointPredictor
            The predictor whose history is taken over.

        """
        self.state[:] = require_type(old, SetpointPredictor).state

    def step(self, y_d, preview=math.nan):
        """
        Remember a setpoint and return the one to invert.

        Parameters
        ----------
        y_d : float
            Setpoint of this sample [m].
        preview : float, optional
            Setpoint at the horizon from the source [m]; NaN for none.

        Returns
        -------
        float
            See :func:`predicted_setpoint`.

        """
        return predicted_setpoint(self.state, self.coeffs, float(y_d), float(preview))
