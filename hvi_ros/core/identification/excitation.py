"""What a voltage record excites: its turning points, sweeps and settled loops."""

import math

from hvi_ros.core.identification.results import IdentificationError, MIN_SAMPLES
import numpy as np

__all__ = ['REST_MIN_SAMPLES', 'reduce_path', 'rest_segments', 'turning_points']

REST_MIN_SAMPLES = 50
"""Fewest samples of a held voltage that count as a rest."""

_REST_TOLERANCE = 1e-6


def _steps(v):
    """Return the sizes of the voltage steps, in one new array."""
    steps = np.diff(v)
    return np.abs(steps, out=steps)


def turning_points(v):
    """
    Return the indices of the voltage reversals of a path (held samples are no direction).

    Parameters
    ----------
    v : array_like
        Voltage samples [V].

    Returns
    -------
    numpy.ndarray
        Sorted indices of the extreme samples, first and last excluded.

    """
    dv = np.diff(np.asarray(v, dtype=float))
    rising, falling = dv > 0.0, dv < 0.0
    # Free the steps before the indices: a long record holds one array less.
    del dv
    moving = np.flatnonzero(rising | falling)
    direction = rising[moving]
    change = np.flatnonzero(direction[1:] != direction[:-1])
    return moving[change] + 1


def rest_segments(v, min_samples=REST_MIN_SAMPLES):
    """
    Return the stretches where the drive rests (within 1e-6 of the span, a held drive).

    Parameters
    ----------
    v : array_like
        Voltage samples [V].
    min_samples : int, optional
        Fewest samples of a rest.

    Returns
    -------
    list of tuple
        ``(start, stop)`` sample slices of the rests, in order.

    """
    v = np.asarray(v, dtype=float)
    if v.size < 2:
        return []
    tolerance = _REST_TOLERANCE * float(np.ptp(v))
    held = np.zeros(v.size + 1, dtype=bool)
    held[1:-1] = _steps(v) <= tolerance
    edges = np.flatnonzero(held[1:] != held[:-1])
    # Steps first..last-1 are held, so samples first..last rest.
    rests = []
    for first, last in zip(edges[::2], edges[1::2]):
        stop = int(last) + 1
        if stop - first >= min_samples and np.ptp(v[first:stop]) <= tolerance:
            rests.append((int(first), stop))
    return rests


def reduce_path(v, max_points):
    """
    Return indices that keep every reversal and an even stride between (exact: rate-independent).

    Parameters
    ----------
    v : array_like
        Voltage samples [V].
    max_points : int
        Target number of kept samples.

    Returns
    -------
    numpy.ndarray
        Sorted unique indices, first and last sample included.

    """
    v = np.asarray(v, dtype=float)
    reversals = turning_points(v)
    stride = max(1, math.ceil(v.size / max(int(max_points) - reversals.size, 1)))
    kept = np.concatenate([np.arange(0, v.size, stride), reversals, [v.size - 1]])
    return np.unique(kept)


def _fit_windows(v, max_sweeps):
    """Split a record into up to 8 ``(start, stop)`` windows of equal travel within a budget."""
    travel = np.empty(v.size)
    travel[0] = 0.0
    np.cumsum(_steps(v), out=travel[1:])
    budget = max_sweeps * np.ptp(v)
    if travel[-1] <= budget:
        return [(0, v.size)]
    count = max(1, min(8, int(max_sweeps // 4)))
    length = budget / count
    reversals = turning_points(v)
    windows = []
    for k in range(count):
        target = k * (travel[-1] - length) / max(count - 1, 1)
        if k == 0:
            start = 0
        else:
            later = reversals[travel[reversals] >= target]
            if later.size == 0:
                break
            start = int(later[0])
        stop = int(np.searchsorted(travel, travel[start] + length, side='right'))
        if windows and start < windows[-1][1]:
            start = windows[-1][1]
        if stop - start >= MIN_SAMPLES:
            windows.append((start, min(stop, v.size)))
    return windows


def _rising_samples(v):
    """Return the samples of the rising branches (minimum to next maximum) and their segment."""
    bounds = np.concatenate([[0], turning_points(v), [v.size - 1]])
    starts, stops = bounds[:-1], bounds[1:]
    up = v[stops] > v[starts]
    starts, stops = starts[up], stops[up]
    lengths = stops - starts + 1
    segment = np.repeat(np.arange(starts.size), lengths)
    # Sample k of the rising samples is at starts[s] + (k - first k of s).
    index = np.repeat(starts - (np.cumsum(lengths) - lengths), lengths)
    index += np.arange(index.size)
    return index, segment


def _settled_loops(v):
    """Return the slice over the settled whole loops: second reversal to a later one alike."""
    reversals = turning_points(v)
    if reversals.size >= 4:
        reversals = reversals[1:]
    if reversals.size < 3:
        return slice(None)
    last = reversals[(reversals.size - 1) // 2 * 2]
    return slice(int(reversals[0]), int(last) + 1)


def _check_record(v, y):
    """Return ``v`` and ``y`` as float arrays, or raise with the reason."""
    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    if v.ndim != 1 or v.shape != y.shape:
        raise IdentificationError(
            f'voltage and displacement must be 1-D of equal length, got shapes '
            f'{v.shape} and {y.shape}')
    if v.size < MIN_SAMPLES:
        raise IdentificationError(f'too few samples: {v.size} < {MIN_SAMPLES}')
    bad = np.count_nonzero(~np.isfinite(v)) + np.count_nonzero(~np.isfinite(y))
    if bad:
        raise IdentificationError(f'{bad} non-finite sample(s); drop them first')
    if not np.ptp(v) > 0.0:
        raise IdentificationError('the voltage is constant')
    if not np.ptp(y) > 0.0:
        raise IdentificationError('the displacement is constant')
    if turning_points(v).size == 0:
        raise IdentificationError('the voltage never reverses, so there is no loop')
    return v, y
