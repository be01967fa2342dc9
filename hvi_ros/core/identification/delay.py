"""
An input delay the model lacks: each delay fitted as the record is, the best offered if it pays.

A model fitted without the delay takes it up as extra hysteresis, so every
delay gets a fit of its own; delay 0 is the chosen result itself, so the
scan's numbers are those of the fit reported (docs/identification_report.md).
"""

from dataclasses import dataclass
import math

from hvi_ros.core.bouc_wen import DEFAULT_MAX_DV
from hvi_ros.core.identification.nls import identify_nls
from hvi_ros.core.identification.results import IdentificationError

__all__ = ['DELAY_PAYS', 'DelayScan', 'MAX_DELAY_SAMPLES', 'scan_delay']

MAX_DELAY_SAMPLES = 8
"""Longest input delay scanned [samples]."""

DELAY_PAYS = 0.02
"""Fraction by which a delay must lower the fit's RMS error to be offered."""

_PAST_BEST = 2
"""The scan stops this many delays past its best once the error no longer falls."""


@dataclass(frozen=True)
class DelayScan:
    """
    The fit error for each input delay scanned, and the delay offered.

    Parameters
    ----------
    rms_by_delay : tuple of float
        RMS output error over the whole record of the fit pairing output sample
        ``k + d`` with drive sample ``k``, ``d = 0, 1, ...`` (``d = 0``: the chosen
        result) [m]; inf where the fit failed.
    samples : int
        The delay offered; 0 if none pays.
    refined : IdentificationResult or None
        The fit at that delay, if offered; its RMS is ``rms_by_delay[samples]``.

    """

    rms_by_delay: tuple
    samples: int
    refined: object

    @property
    def best(self):
        """Return the delay of the smallest error scanned [samples]."""
        return min(range(len(self.rms_by_delay)), key=self.rms_by_delay.__getitem__)

    def to_dict(self):
        """
        Return the scan as plain JSON-ready values (SI units).

        Returns
        -------
        dict
            ``rms_by_delay_m``, ``samples`` and ``refined`` (a dict, or None).

        """
        return {'rms_by_delay_m': [float(value) for value in self.rms_by_delay],
                'samples': int(self.samples),
                'refined': None if self.refined is None else self.refined.to_dict()}


def scan_delay(v, y, result, max_dv=DEFAULT_MAX_DV, max_delay=MAX_DELAY_SAMPLES):
    """
    Fit the record at each input delay and offer the best one if it pays.

    Parameters
    ----------
    v, y : numpy.ndarray
        Voltage [V] and displacement [m] of the aligned record.
    result : IdentificationResult
        The chosen result: the fit at delay 0, and the start of the next.
    max_dv : float, optional
        Integration sub-step [V].
    max_delay : int, optional
        Longest delay scanned [samples].

    Returns
    -------
    DelayScan
        The error at each delay scanned; the best delay and its fit if its
        error is at least ``DELAY_PAYS`` below that of delay 0.

    """
    max_delay = min(int(max_delay), v.size // 10)
    rms, fits = [result.rms_error_m], [result]
    best, start = 0, result
    for delay in range(1, max_delay + 1):
        try:
            fit = identify_nls(v[:-delay], y[delay:], start.params, z0=start.z0, max_dv=max_dv)
        except IdentificationError:
            fit = None
        fits.append(fit)
        rms.append(math.inf if fit is None else fit.rms_error_m)
        start = fit or start
        if rms[delay] < rms[best]:
            best = delay
        elif delay >= best + _PAST_BEST and not rms[delay] < rms[delay - 1]:
            break
    if best and rms[best] <= (1.0 - DELAY_PAYS) * rms[0]:
        return DelayScan(rms_by_delay=tuple(rms), samples=best, refined=fits[best])
    return DelayScan(rms_by_delay=tuple(rms), samples=0, refined=None)
