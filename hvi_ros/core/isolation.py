"""
Tone amplitudes of sampled signals, for the platform's isolation measurements.

:func:`fit_tones` fits an offset and one sine and cosine per given
frequency to samples taken at arbitrary times (least squares), so it works
on the time stamps of real-time messages as well as on a uniform grid; on a
grid spanning whole periods of every tone it equals the DFT.
"""

import numpy as np

__all__ = ['fit_tones']


def fit_tones(t, y, frequencies_hz):
    """
    Return the offset of a signal and the amplitude of each tone in it.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    y : array_like
        Samples.
    frequencies_hz : sequence of float
        The tones [Hz], distinct and > 0.

    Returns
    -------
    offset : float
        Mean value, in the unit of ``y``.
    amplitudes : numpy.ndarray
        Peak amplitude of each tone, in the unit of ``y``.

    Raises
    ------
    ValueError
        If the arrays differ in size or are too short for the fit.

    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    frequencies = np.asarray(frequencies_hz, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or t.size <= 2 * frequencies.size + 1:
        raise ValueError(f'need 1-D t and y of one size above {2 * frequencies.size + 1}, got '
                         f'{t.shape} and {y.shape}')
    phase = 2.0 * np.pi * np.outer(t - t[0], frequencies)
    design = np.column_stack([np.ones_like(t), np.cos(phase), np.sin(phase)])
    coefficients, *_ = np.linalg.lstsq(design, y, rcond=None)
    count = frequencies.size
    return float(coefficients[0]), np.hypot(coefficients[1:1 + count], coefficients[1 + count:])
