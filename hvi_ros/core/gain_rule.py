"""
The integral gain from the loop's delay, and the stability margins of a PI around a delay.

The error is in volts (eq. 21), so the loop around the PI is a unit gain and a delay: the
integral gain that keeps the tuned loop's margins scales with the inverse of the delay
(docs/safety.md).
"""

import math

from hvi_ros.core.presets import DEFAULT_PI
import numpy as np

__all__ = ['estimated_loop_delay', 'integral_gain_for_delay', 'LOCKSTEP_LOOP_DELAY_SAMPLES',
           'loop_margins', 'REALTIME_LOOP_DELAY']

LOCKSTEP_LOOP_DELAY_SAMPLES = 0.7194
"""Loop delay of the lockstep graph, from the experiment's delay run [samples]."""

REALTIME_LOOP_DELAY = (0.75, 1.2e-3)
"""Real-time loop delay, ``samples / rate + seconds``, measured as docs/safety.md says."""

_REFERENCE_RATE_HZ = 10000.0
# The tuned loop the rule keeps: DEFAULT_PI's integral gain in lockstep at 10 kHz.


def _loop_time(loop_delay_s, sample_period_s):
    # The delay as the PI sees it: the measured delay and one sample.
    return loop_delay_s + sample_period_s


def integral_gain_for_delay(loop_delay_s, sample_period_s):
    """
    Return the integral gain that keeps the tuned loop's margins at this delay.

    ``i = i_ref (d_ref + T_ref) / (d + T)``: the lockstep loop's 5000 1/s scaled by the ratio
    of the loop times; with a fixed ``p`` the margins stay.

    Parameters
    ----------
    loop_delay_s : float
        Delay from a drive's publication to the receipt of its measured response [s], >= 0.
    sample_period_s : float
        Sample period of the loop [s], > 0.

    Returns
    -------
    float
        Integral gain [1/s].

    """
    if not (math.isfinite(loop_delay_s) and loop_delay_s >= 0.0):
        raise ValueError(f'loop_delay_s must be a finite number >= 0, got {loop_delay_s!r}')
    if not (math.isfinite(sample_period_s) and sample_period_s > 0.0):
        raise ValueError(f'the sample period must be > 0 s, got {sample_period_s!r}')
    reference = _loop_time(estimated_loop_delay('lockstep', _REFERENCE_RATE_HZ),
                           1.0 / _REFERENCE_RATE_HZ)
    return DEFAULT_PI.i * reference / _loop_time(loop_delay_s, sample_period_s)


def estimated_loop_delay(time_mode, rate_hz):
    """
    Return the loop delay of a timing when nothing measured it [s].

    Parameters
    ----------
    time_mode : str
        ``'lockstep'``, or a real-time timing.
    rate_hz : float
        Sample rate [Hz], > 0.

    Returns
    -------
    float
        From :data:`LOCKSTEP_LOOP_DELAY_SAMPLES` or :data:`REALTIME_LOOP_DELAY` [s].

    """
    if time_mode == 'lockstep':
        return LOCKSTEP_LOOP_DELAY_SAMPLES / rate_hz
    samples, seconds = REALTIME_LOOP_DELAY
    return samples / rate_hz + seconds


def loop_margins(p, i, loop_delay_s, sample_period_s):
    """
    Return the phase and gain margins of the PI around a unit gain and the loop's delay.

    The loop is ``(p + i / s) exp(-s (d + T))``, on frequencies up to Nyquist.

    Parameters
    ----------
    p, i : float
        Proportional gain [-] and integral gain [1/s], >= 0.
    loop_delay_s, sample_period_s : float
        As :func:`integral_gain_for_delay` takes them [s].

    Returns
    -------
    phase_margin_deg : float
        Phase margin [deg]; inf if the loop gain stays below 1, -inf if above 1 up to
        Nyquist.
    gain_margin : float
        Factor by which the gain may grow before the loop oscillates [-]; inf if the phase
        never reaches -180 deg below Nyquist; <= 1 is unstable.

    """
    delay = _loop_time(loop_delay_s, sample_period_s)
    omega = np.geomspace(1e-3, math.pi / sample_period_s, 20000)
    with np.errstate(divide='ignore'):
        loop = (p + i / (1j * omega)) * np.exp(-1j * omega * delay)
    magnitude = np.abs(loop)
    phase = np.unwrap(np.angle(loop))
    crossing = np.flatnonzero((magnitude[:-1] >= 1.0) & (magnitude[1:] < 1.0))
    if crossing.size:
        phase_margin = 180.0 + math.degrees(phase[crossing[0]])
    else:  # the gain never falls to 1 below Nyquist, or is below 1 throughout
        phase_margin = -math.inf if magnitude[-1] >= 1.0 else math.inf
    turn = np.flatnonzero((phase[:-1] > -math.pi) & (phase[1:] <= -math.pi))
    gain_margin = math.inf if turn.size == 0 or magnitude[turn[0]] == 0.0 else float(
        1.0 / magnitude[turn[0]])
    return phase_margin, gain_margin
