"""
Bumpless hand-overs of a drive voltage: start from a held voltage, park at rest, clear an integral.

A managed (lifecycle) controller or compensator takes over a drive that an
amplifier holds, and gives it back parked at a rest voltage. Three pieces
of arithmetic keep those hand-overs smooth; they are the same whoever calls
them, so they live here, free of ROS:

* :func:`ramp` is the path from the last drive to the rest voltage at the
  slew limit: one sample per step of at most ``max_step``, the last one
  exactly at rest;
* :func:`holding_integral` is the PI integral that makes the next command
  of the hybrid law equal the held voltage, so activation starts from it
  (``v = v_ff + p e + I`` solved for ``I``);
* :class:`IntegralBleed` clears a PI integral without a jump: the integral
  accumulated so far decays to zero with a time constant while the PI keeps
  integrating new errors, so in closed loop only what the errors after the
  reset call for builds up again.

:func:`rested_hysteresis` moves a compensator's model along the same ramp,
so that after parking its hysteretic state is the one the stack has at rest
(the model is rate-independent: one monotone voltage step gives it).
"""

import math
import sys

from hvi_ros.core.bouc_wen import advance_z, DEFAULT_MAX_DV
import numpy as np

__all__ = ['IntegralBleed', 'holding_integral', 'ramp', 'rested_hysteresis']


def ramp(v_from, v_to, max_step):
    """
    Return the samples of a slew-limited ramp between two voltages.

    Parameters
    ----------
    v_from : float
        Last drive voltage [V], not part of the ramp.
    v_to : float
        Voltage to end at [V].
    max_step : float
        Largest change per sample [V]; 0 means no limit (one sample).

    Returns
    -------
    numpy.ndarray
        The voltages of the coming samples [V], at least one and as few
        as reach ``v_to``; each differs from the one before by at most
        ``max_step`` (to the voltages' rounding) and the last is ``v_to``
        exactly.

    Raises
    ------
    ValueError
        If a voltage is not finite or ``max_step`` is negative.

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
    voltage : float
        Voltage the drive holds [V].
    feedforward : float
        Feedforward voltage of the next sample [V]; 0 in pure PI.
    p : float
        Proportional gain [-].
    error : float
        Error of the next sample in volts [V]; 0 if the measurement is not
        valid (the law then drops the proportional term).

    Returns
    -------
    float
        Integral term [V] with ``feedforward + p error + integral == voltage``.

    """
    return voltage - feedforward - p * error


class IntegralBleed:
    """
    Remove a PI integral over a time constant instead of at once.

    :meth:`start` takes the integral the PI holds; each :meth:`apply`,
    before a sample of the PI, takes away the share of what is left that
    decays in one sample, ``remaining (1 - exp(-dt / T))``. What the PI
    integrates meanwhile is kept. The change of the drive per sample is at
    most the integral times ``dt / T``.

    Attributes
    ----------
    remaining : float
        Part of the cleared integral not yet removed [V].

    """

    _NEGLIGIBLE_V = 1e-12

    def __init__(self):
        self.remaining = 0.0
        self._share = 0.0

    def start(self, pi, time_constant, dt):
        """
        Start clearing the integral a PI holds now.

        Parameters
        ----------
        pi : hvi_ros.core.pi.PIController
            The PI.
        time_constant : float
            Decay time constant [s], > 0.
        dt : float
            Sample period [s], > 0.

        Returns
        -------
        float
            The integral that is being cleared [V].

        Raises
        ------
        ValueError
            If ``time_constant`` or ``dt`` is not positive.

        """
        if not (time_constant > 0.0 and dt > 0.0):
            raise ValueError(f'need time_constant > 0 s and dt > 0 s, got {time_constant!r} '
                             f'and {dt!r}')
        self.remaining = pi.integral
        self._share = -math.expm1(-dt / time_constant)
        return self.remaining

    def apply(self, pi):
        """
        Remove one sample's share of the cleared integral from a PI.

        Parameters
        ----------
        pi : hvi_ros.core.pi.PIController
            The PI given to :meth:`start`.

        """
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
    params : hvi_ros.core.bouc_wen.BoucWenParams
        The model.
    voltage : float
        Voltage the model state belongs to [V].
    z : float
        Hysteretic displacement there [m].
    v_rest : float
        End of the ramp [V].
    max_dv : float, optional
        Largest RK4 sub-step [V].

    Returns
    -------
    float
        Hysteretic displacement at ``v_rest`` [m].

    """
    return float(advance_z(float(z), float(v_rest) - float(voltage), params.A, params.beta,
                           params.gamma, params.n, max_dv))
