"""The least-squares straight line through a record, with its uncertainty."""

from dataclasses import dataclass
import math

import numpy as np

__all__ = ['LineFit', 'fit_line']

_Z95 = 1.959964


@dataclass(frozen=True)
class LineFit:
    """
    The least-squares line ``y = k_v v + y0`` through a record.

    Parameters
    ----------
    k_v, y0 : float
        Slope [m/V] and intercept [m].
    rms_error_m : float
        RMS of the line minus the data [m].
    ci95_k_v, ci95_y0 : float
        95 % half-widths of slope and intercept [m/V, m].

    """

    k_v: float
    y0: float
    rms_error_m: float
    ci95_k_v: float
    ci95_y0: float

    def to_dict(self):
        """Return the line as plain JSON-ready values (SI units)."""
        return {name: float(getattr(self, name))
                for name in ('k_v', 'y0', 'rms_error_m', 'ci95_k_v', 'ci95_y0')}


def fit_line(v, y):
    """
    Fit the least-squares straight line through a record.

    Parameters
    ----------
    v, y : array_like
        Voltage [V] and displacement [m], at least 3 samples.

    Returns
    -------
    LineFit
        Slope, intercept, RMS error and 95 % half-widths.

    """
    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    v_mean, y_mean = float(np.mean(v)), float(np.mean(y))
    dv = v - v_mean
    spread = float(np.dot(dv, dv))
    # The deviations sum to zero, so y needs no centring: one temporary array.
    slope = float(np.dot(dv, y)) / spread
    intercept = y_mean - slope * v_mean
    dv *= -slope
    dv += y
    dv -= y_mean
    squares = float(np.dot(dv, dv))
    variance = squares / max(v.size - 2, 1)
    return LineFit(k_v=slope, y0=intercept, rms_error_m=math.sqrt(squares / v.size),
                   ci95_k_v=_Z95 * math.sqrt(variance / spread),
                   ci95_y0=_Z95 * math.sqrt(variance * (1.0 / v.size + v_mean ** 2 / spread)))
