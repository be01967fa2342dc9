"""The noise floor of a sampled signal, estimated from the signal itself."""

import math

import numpy as np

__all__ = ['noise_floor']

# Quadratic Savitzky-Golay smoother over 7 samples. For white noise of RMS
# sigma its residual has the variance sigma^2 (1 - 2 h0 + sum(h^2)) = 2/3
# sigma^2 (h0 = sum(h^2) = 1/3), whatever the smooth part of the signal.
_SMOOTHER = np.array([-2.0, 3.0, 6.0, 7.0, 6.0, 3.0, -2.0]) / 21.0
_RESIDUAL_GAIN = math.sqrt(2.0 / 3.0)
_MAD_TO_RMS = 1.4826


def noise_floor(signal):
    """
    Estimate the RMS of the white noise in a sampled signal (docs/identification_report.md).

    Parameters
    ----------
    signal : array_like
        Samples in time order, e.g. a fit's output error [m].

    Returns
    -------
    float
        Estimated noise RMS, same unit; NaN for fewer than 7 samples.

    """
    signal = np.asarray(signal, dtype=float)
    if signal.size < _SMOOTHER.size:
        return math.nan
    # In place, so that a long record needs one array beside the signal.
    residual = np.convolve(signal, _SMOOTHER, mode='valid')
    np.subtract(signal[3:-3], residual, out=residual)
    rms = float(np.sqrt(np.dot(residual, residual) / residual.size))
    residual -= _median_in_place(residual)
    np.abs(residual, out=residual)
    scale = _MAD_TO_RMS * _median_in_place(residual)
    return (scale if scale > 0.0 else rms) / _RESIDUAL_GAIN


def _median_in_place(values):
    """Return the median of an array, reordering it instead of copying it."""
    middle = values.size // 2
    if values.size % 2:
        values.partition(middle)
        return float(values[middle])
    values.partition([middle - 1, middle])
    return 0.5 * (float(values[middle - 1]) + float(values[middle]))
