"""Input delays the model lacks: each fitted like the record, the best offered if it pays."""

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
    The fit error at each input delay scanned, and the delay offered.

    Parameters
    ----------
    rms_by_delay : tuple of float
        Whole-record RMS error of the fit pairing output ``k + d`` with drive ``k`` [m].
    samples : int
        The delay offered; 0 if none pays.
    refined : IdentificationResult or None
        The fit at that delay, if offered.

    """

    rms_by_delay: tuple
    samples: int
    refined: object

    @property
    def best(self):
        """Return the delay of the smallest error scanned [samples]."""
        return min(range(len(self.rms_by_delay)), key=self.rms_by_delay.__getitem__)

    def to_dict(self):
        """Return the scan as plain JSON-ready values (SI units)."""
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
        The chosen result: the fit at delay 0.
    max_dv, max_delay : optional
        Integration sub-step [V]; longest delay scanned [samples].

    Returns
    -------
    DelayScan
        The errors, and the best delay if ``DELAY_PAYS`` below that of delay 0.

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
