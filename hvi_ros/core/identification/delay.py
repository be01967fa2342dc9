"""
An input delay the model lacks: scanned, and refitted only when it pays.

A record's output may follow its drive by more than the pairing assumes
(sensor filtering, a slow amplifier, a stamp offset). Pairing each output
sample with the drive ``d`` samples earlier then lowers the fit error. A
model fitted without the delay takes part of it up as extra hysteresis
(enough to fold a stack-like loop over), so each delay ``d = 0 .. 8`` is
judged by a quick refit of its own: the output fit from the chosen
parameters, on the first 24 sweeps of the record reduced to 2000 points, 30
evaluations at most. If the best delay's refit lowers the RMS error by at
least 2 % against that of ``d = 0``, the whole record is fitted with that
pairing, and the delay is offered if that fit also lowers the chosen
result's error by 2 %.
"""

from dataclasses import dataclass
import math

from hvi_ros.core.bouc_wen import DEFAULT_MAX_DV
from hvi_ros.core.identification.excitation import _fit_windows
from hvi_ros.core.identification.nls import _solve, identify_nls
from hvi_ros.core.identification.output_fit import _OutputFit
from hvi_ros.core.identification.results import IdentificationError
import numpy as np

__all__ = ['DELAY_PAYS', 'DelayScan', 'MAX_DELAY_SAMPLES', 'scan_delay']

MAX_DELAY_SAMPLES = 8
"""Longest input delay scanned [samples]."""

DELAY_PAYS = 0.02
"""Fraction by which a delay must lower the fit's RMS error to be offered."""

_SCAN_SWEEPS = 24
_SCAN_POINTS = 2000
_SCAN_EVALUATIONS = 30


@dataclass(frozen=True)
class DelayScan:
    """
    The fit error for each input delay, and the delay offered.

    Parameters
    ----------
    rms_by_delay : tuple of float
        RMS output error of the quick refit that pairs output sample
        ``k + d`` with drive sample ``k``, for ``d = 0, 1, ...``, on the
        same stretch of the record [m]; inf where the refit failed.
    samples : int
        The delay offered; 0 if none pays.
    refined : IdentificationResult or None
        The fit with that delay (its record is the drive without its last
        ``samples`` samples and the output without its first), if offered.

    """

    rms_by_delay: tuple
    samples: int
    refined: object

    def to_dict(self):
        """
        Return the scan as plain JSON-ready values (SI units).

        Returns
        -------
        dict
            ``rms_by_delay_m``, ``samples`` and ``refined`` (the refit's
            result as a dict, or None).

        """
        return {'rms_by_delay_m': [float(value) for value in self.rms_by_delay],
                'samples': int(self.samples),
                'refined': None if self.refined is None else self.refined.to_dict()}


def _rms_by_delay(v, y, result, max_delay, max_dv):
    """Return the RMS error of a quick refit for each delay, on one stretch of the record."""
    stop = min(_fit_windows(v, _SCAN_SWEEPS)[0][1], v.size - max_delay)
    rms = []
    for delay in range(max_delay + 1):
        fit = _OutputFit(v[:stop], y[delay:delay + stop], [(0, stop)], _SCAN_POINTS, max_dv)
        try:
            solution = _solve(fit, fit.to_x(result.params, [result.z0]), _SCAN_EVALUATIONS)
        except IdentificationError:
            rms.append(math.inf)
            continue
        rms.append(fit.y_scale * math.sqrt(float(np.mean(solution.fun ** 2))))
    return tuple(rms)


def scan_delay(v, y, result, max_dv=DEFAULT_MAX_DV, max_delay=MAX_DELAY_SAMPLES):
    """
    Scan input delays for a result and refit with the best one if it pays.

    Parameters
    ----------
    v, y : numpy.ndarray
        Voltage [V] and displacement [m] of the aligned record.
    result : IdentificationResult
        The chosen result.
    max_dv : float, optional
        Integration sub-step [V].
    max_delay : int, optional
        Longest delay scanned [samples].

    Returns
    -------
    DelayScan
        The error for each delay; the delay and refit offered, if any: the
        best delay's quick refit lowers the error by ``DELAY_PAYS``, and so
        does the fit of the whole record against the chosen result.

    """
    max_delay = min(int(max_delay), max(v.size // 10, 0))
    if max_delay < 1:
        return DelayScan(rms_by_delay=(result.rms_error_m,), samples=0, refined=None)
    rms = _rms_by_delay(v, y, result, max_delay, max_dv)
    best = int(np.argmin(rms))
    if best == 0 or not rms[best] <= (1.0 - DELAY_PAYS) * rms[0]:
        return DelayScan(rms_by_delay=rms, samples=0, refined=None)
    try:
        refined = identify_nls(v[:-best], y[best:], result.params, z0=result.z0,
                               max_dv=max_dv)
    except IdentificationError:
        return DelayScan(rms_by_delay=rms, samples=0, refined=None)
    if not refined.rms_error_m <= (1.0 - DELAY_PAYS) * result.rms_error_m:
        return DelayScan(rms_by_delay=rms, samples=0, refined=None)
    return DelayScan(rms_by_delay=rms, samples=best, refined=refined)
