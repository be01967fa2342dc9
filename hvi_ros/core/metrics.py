"""
Tracking and hysteresis metrics: eqs. (22) and (23) of the paper, and more.

``y_d`` is the desired and ``y_a`` the actual displacement [m], sample ``k``
of both of the same instant ``t_k``, as the paper compares them: a lag of
the output behind the setpoint is error. (Pairing the output of ``t_(k+1)``
with the setpoint of ``t_k`` would hide one sample of lag, 0.45 um at the
paper's 60 Hz test and 10 kHz.) Every function takes array_like input and
raises ``ValueError`` with the reason when the input is empty, of
mismatched lengths or not finite.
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

    Raises
    ------
    ValueError
        On empty, mismatched or non-finite input.

    """
    y_d, y_a = _checked(y_d=y_d, y_a=y_a)
    return float(np.max(np.abs(y_a - y_d)))


def nonlinearity_pct(y_d, y_a):
    """
    Return the maximum relative error, eq. (23).

    Parameters
    ----------
    y_d, y_a : array_like
        As for :func:`max_error`; the peak of ``y_a`` must be positive.

    Returns
    -------
    float
        ``max |y_a - y_d| / max(y_a) * 100`` [%].

    Raises
    ------
    ValueError
        As :func:`max_error`, or when ``max(y_a) <= 0``.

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
        ``sqrt(mean((y_a - y_d)^2))`` [m].

    Raises
    ------
    ValueError
        As :func:`max_error`.

    """
    y_d, y_a = _checked(y_d=y_d, y_a=y_a)
    return float(np.sqrt(np.mean((y_a - y_d) ** 2)))


def _branch(v, y, mask):
    order = np.argsort(v[mask], kind='stable')
    return v[mask][order], y[mask][order]


def hysteresis_width(v, y, bins=1000):
    """
    Return the largest vertical gap between the two branches of a loop.

    A sample belongs to the rising branch when the input rose to it from
    the previous sample, to the falling branch when it fell (samples with
    an unchanged input belong to neither). Each branch, sorted by input, is
    interpolated linearly on a common grid of ``bins`` inputs spanning the
    overlap of the two branches. Pass whole, settled cycles: several
    identical cycles are fine, a first-loading curve or drift widens the
    result.

    Parameters
    ----------
    v : array_like
        Input of the loop, e.g. the drive voltage [V].
    y : array_like
        Output of the loop, e.g. the displacement [m].
    bins : int, optional
        Number of grid points, >= 2.

    Returns
    -------
    float
        ``max |y_rising(v) - y_falling(v)|`` over the grid [unit of ``y``].

    Raises
    ------
    ValueError
        On empty, mismatched or non-finite input, a bad ``bins``, a missing
        branch or branches that do not overlap.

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
    v : array_like
        Input of the loop [V].
    y : array_like
        Output of the loop [m].
    bins : int, optional
        Number of grid points, see :func:`hysteresis_width`.

    Returns
    -------
    float
        ``hysteresis_width(v, y) / (max(y) - min(y)) * 100`` [%].

    Raises
    ------
    ValueError
        As :func:`hysteresis_width`, or when the output is constant.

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
        Drive voltage [V]; adds the width of the loop of ``y_a`` against it.

    Returns
    -------
    dict
        ``max_error_m``, ``nonlinearity_pct`` and ``rms_error_m``; with
        ``v``, also ``hysteresis_width_m``.

    Raises
    ------
    ValueError
        As the individual metrics.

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

    The true output is what the stage does; the measurement, what an
    experimenter sees, adds the sensor's noise, resolution and lag. Both
    are compared with the setpoint of the same instant.

    Parameters
    ----------
    y_d : array_like
        Setpoint [m].
    y_true : array_like
        True output at the same instants [m].
    y_measured : array_like
        Measured output at the same instants [m].

    Returns
    -------
    dict
        ``true`` and ``measured``, each the dict of :func:`summarize`
        (``max_error_m``, ``nonlinearity_pct``, ``rms_error_m``).

    Raises
    ------
    ValueError
        As the individual metrics.

    """
    return {'true': summarize(y_d, y_true), 'measured': summarize(y_d, y_measured)}
