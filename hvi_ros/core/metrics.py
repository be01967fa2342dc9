"""
Tracking and hysteresis metrics: eqs. (22) and (23) of the paper, and more.

Setpoint and output are paired at the same instant, so a lag is error; empty,
mismatched or non-finite input raises ``ValueError``.
"""

import numbers

import numpy as np

__all__ = [
    'hysteresis_width', 'hysteresis_width_pct', 'max_error', 'nonlinearity_pct',
    'rms_error', 'summarize', 'tracking_metrics',
]


def _checked(**arrays):
    """Return the arrays as flat float64, all of one non-zero length."""
    checked = []
    for name, values in arrays.items():
        values = np.asarray(values, dtype=float).ravel()
        if values.size == 0:
            raise ValueError(f'{name} is empty')
        if not np.all(np.isfinite(values)):
            raise ValueError(f'{name} holds non-finite values '
                             f'(first at index {int(np.argmin(np.isfinite(values)))})')
        checked.append(values)
    lengths = {name: values.size for name, values in zip(arrays, checked)}
    if len(set(lengths.values())) > 1:
        raise ValueError('lengths differ: '
                         + ', '.join(f'{name} has {size}' for name, size in lengths.items()))
    return checked


def max_error(y_d, y_a):
    """
    Return the maximum absolute tracking error, eq. (22).

    Parameters
    ----------
    y_d, y_a : array_like
        Desired and actual displacement [m].

    Returns
    -------
    float
        ``max |y_a - y_d|`` [m].

    """
    y_d, y_a = _checked(y_d=y_d, y_a=y_a)
    return float(np.max(np.abs(y_a - y_d)))


def nonlinearity_pct(y_d, y_a):
    """
    Return the maximum relative error, eq. (23).

    Parameters
    ----------
    y_d, y_a : array_like
        As for :func:`max_error`; ``max(y_a)`` must be > 0.

    Returns
    -------
    float
        ``max |y_a - y_d| / max(y_a) * 100`` [%].

    """
    error = max_error(y_d, y_a)
    peak = float(np.max(np.asarray(y_a, dtype=float)))
    if peak <= 0.0:
        raise ValueError(f'max(y_a) must be > 0 for eq. (23), got {peak!r}')
    return error / peak * 100.0


def rms_error(y_d, y_a):
    """
    Return the root-mean-square tracking error.

    Parameters
    ----------
    y_d, y_a : array_like
        As for :func:`max_error`.

    Returns
    -------
    float
        RMS of ``y_a - y_d`` [m].

    """
    y_d, y_a = _checked(y_d=y_d, y_a=y_a)
    return float(np.sqrt(np.mean((y_a - y_d) ** 2)))


def _branch(v, y, mask):
    order = np.argsort(v[mask], kind='stable')
    return v[mask][order], y[mask][order]


def hysteresis_width(v, y, bins=1000):
    """
    Return the largest vertical gap between a loop's rising and falling branches.

    The branches, by the direction of the input's last change, are compared on a
    grid over their overlap; pass whole, settled cycles.

    Parameters
    ----------
    v, y : array_like
        Input and output of the loop, e.g. voltage [V] and displacement [m].
    bins : int, optional
        Number of grid points, >= 2.

    Returns
    -------
    float
        ``max |y_rising(v) - y_falling(v)|`` [unit of ``y``].

    """
    if isinstance(bins, bool) or not isinstance(bins, numbers.Integral) or bins < 2:
        raise ValueError(f'bins must be an integer >= 2, got {bins!r}')
    v, y = _checked(v=v, y=y)
    step = np.diff(v)
    v, y = v[1:], y[1:]
    if np.count_nonzero(step > 0.0) < 2 or np.count_nonzero(step < 0.0) < 2:
        raise ValueError('the input must both rise and fall over at least two samples')
    v_rise, y_rise = _branch(v, y, step > 0.0)
    v_fall, y_fall = _branch(v, y, step < 0.0)
    low = max(v_rise[0], v_fall[0])
    high = min(v_rise[-1], v_fall[-1])
    if not low < high:
        raise ValueError(f'the rising and falling branches do not overlap in the input '
                         f'(rising {v_rise[0]!r}..{v_rise[-1]!r}, '
                         f'falling {v_fall[0]!r}..{v_fall[-1]!r})')
    grid = np.linspace(low, high, int(bins))
    gap = np.interp(grid, v_rise, y_rise) - np.interp(grid, v_fall, y_fall)
    return float(np.max(np.abs(gap)))


def hysteresis_width_pct(v, y, bins=1000):
    """
    Return the hysteresis width relative to the output span.

    Parameters
    ----------
    v, y, bins
        As for :func:`hysteresis_width`; ``y`` must not be constant.

    Returns
    -------
    float
        Width over ``max(y) - min(y)``, times 100 [%].

    """
    width = hysteresis_width(v, y, bins)
    span = float(np.ptp(np.asarray(y, dtype=float)))
    if span == 0.0:
        raise ValueError('the output is constant: its span is zero')
    return width / span * 100.0


def summarize(y_d, y_a, v=None):
    """
    Return the tracking metrics, and the loop width when an input is given.

    Parameters
    ----------
    y_d, y_a : array_like
        Desired and actual displacement [m].
    v : array_like, optional
        Drive voltage [V], for the width of the loop of ``y_a``.

    Returns
    -------
    dict
        ``max_error_m``, ``nonlinearity_pct``, ``rms_error_m`` and with ``v``
        ``hysteresis_width_m``.

    """
    summary = {'max_error_m': max_error(y_d, y_a),
               'nonlinearity_pct': nonlinearity_pct(y_d, y_a),
               'rms_error_m': rms_error(y_d, y_a)}
    if v is not None:
        summary['hysteresis_width_m'] = hysteresis_width(v, y_a)
    return summary


def tracking_metrics(y_d, y_true, y_measured):
    """
    Return the tracking metrics of the true output and of its measurement.

    Parameters
    ----------
    y_d, y_true, y_measured : array_like
        Setpoint, true and measured output at the same instants [m].

    Returns
    -------
    dict
        ``true`` and ``measured``, each as :func:`summarize` gives.

    """
    return {'true': summarize(y_d, y_true), 'measured': summarize(y_d, y_measured)}
