"""Bumpless hand-overs of a drive: start from a held voltage, park at rest, clear an integral."""

import math
import sys

from hvi_ros.core.bouc_wen import advance_z, DEFAULT_MAX_DV
import numpy as np

__all__ = ['IntegralBleed', 'holding_integral', 'ramp', 'rested_hysteresis']


def ramp(v_from, v_to, max_step):
    """
    Return the fewest samples of a slew-limited ramp that reach ``v_to``, the last exactly.

    Parameters
    ----------
    v_from, v_to : float
        Last drive voltage (not part of the ramp) and the end [V], finite.
    max_step : float
        Largest change per sample [V], >= 0; 0 means one sample.

    Returns
    -------
    numpy.ndarray
        The ramp's samples [V].

    """
    if not (math.isfinite(v_from) and math.isfinite(v_to)):
        raise ValueError(f'ramp voltages must be finite, got {v_from!r} and {v_to!r}')
    if not (math.isfinite(max_step) and max_step >= 0.0):
        raise ValueError(f'max_step must be finite and >= 0 V, got {max_step!r}')
    distance = v_to - v_from
    if max_step == 0.0 or abs(distance) <= max_step:
        return np.array([float(v_to)])
    count = math.ceil(abs(distance) / max_step)
    # A quotient a rounding error above a whole number would end the ramp on
    # a repeat of v_to: one sample fewer reaches it to the voltages' rounding.
    rounding = 8.0 * sys.float_info.epsilon * max(abs(v_from), abs(v_to), max_step)
    if count > 1 and abs(distance) - (count - 1) * max_step <= rounding:
        count -= 1
    samples = v_from + math.copysign(max_step, distance) * np.arange(1, count + 1)
    samples[-1] = v_to
    return samples


def holding_integral(voltage, feedforward, p, error):
    """
    Return the PI integral that makes the next command equal a held voltage.

    Parameters
    ----------
    voltage, feedforward : float
        Held voltage and the next feedforward (0 in pure PI) [V].
    p : float
        Proportional gain [-].
    error : float
        Next error in volts, 0 if the measurement is invalid [V].

    Returns
    -------
    float
        ``voltage - feedforward - p error`` [V].

    """
    return voltage - feedforward - p * error


class IntegralBleed:
    """
    Remove a PI integral over a time constant instead of at once.

    Each :meth:`apply` removes the share ``1 - exp(-dt / T)`` of what is left,
    ``remaining`` [V]; what the PI integrates meanwhile is kept.
    """

    _NEGLIGIBLE_V = 1e-12

    def __init__(self):
        self.remaining = 0.0
        self._share = 0.0

    def start(self, pi, time_constant, dt):
        """Start clearing the integral of ``pi`` [V], which it returns; times in seconds."""
        if not (time_constant > 0.0 and dt > 0.0):
            raise ValueError(f'need time_constant > 0 s and dt > 0 s, got {time_constant!r} '
                             f'and {dt!r}')
        self.remaining = pi.integral
        self._share = -math.expm1(-dt / time_constant)
        return self.remaining

    def apply(self, pi):
        """Remove one sample's share of the cleared integral from the PI given to :meth:`start`."""
        if self.remaining == 0.0:
            return
        removed = self.remaining * self._share
        if abs(self.remaining - removed) < self._NEGLIGIBLE_V:
            removed = self.remaining
        self.remaining -= removed
        # reset() clamps into the integral limits and forgets the held
        # command, which the law does not use (it holds its own last drive).
        pi.reset(integral=pi.integral - removed)


def rested_hysteresis(params, voltage, z, v_rest, max_dv=DEFAULT_MAX_DV):
    """
    Return the hysteretic state of a model after a monotone ramp to rest.

    Parameters
    ----------
    params : BoucWenParams
        The model.
    voltage, z : float
        Voltage the model's state belongs to [V] and its ``z`` [m].
    v_rest : float
        End of the ramp [V].
    max_dv : float, optional
        Largest RK4 sub-step [V].

    Returns
    -------
    float
        ``z`` at ``v_rest`` [m].

    """
    return float(advance_z(float(z), float(v_rest) - float(voltage), params.A, params.beta,
                           params.gamma, params.n, max_dv))
