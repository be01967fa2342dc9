"""
Identification of the loop delay from a record of held voltage steps.

A step's delay is the area above its normalised response over ``window``
samples, the centroid of the impulse response (1 for an output at the new
level one sample after the step); steps are weighted by their size squared.
"""

from dataclasses import asdict, dataclass
import numbers

import numpy as np

__all__ = ['LoopDelay', 'identify_loop_delay']

_MIN_TAIL = 10
# Fewest samples of a hold after the window; their mean is its settled level.


@dataclass(frozen=True)
class LoopDelay:
    """
    Delay from the drive to the measured output, identified from held voltage steps.

    Parameters
    ----------
    samples : float
        Weighted mean delay over the steps [samples].
    steps : int
        Number of steps used.
    spread : float
        Weighted standard deviation of the steps' delays [samples].

    """

    samples: float
    steps: int
    spread: float

    def to_dict(self):
        """Return ``samples``, ``steps`` and ``spread`` as plain values."""
        return asdict(self)


def _holds(v):
    """Return the (start, end) sample ranges over which ``v`` is constant."""
    changes = np.flatnonzero(np.diff(v) != 0.0) + 1
    bounds = np.concatenate([[0], changes, [v.size]])
    return list(zip(bounds[:-1], bounds[1:]))


def identify_loop_delay(v, y, window=40):
    """
    Identify the delay from the drive to the output from held voltage steps.

    Parameters
    ----------
    v : array_like
        Drive voltage of each sample, held from its instant on [V].
    y : array_like
        Output measured at each sample's instant [m].
    window : int, optional
        Samples after each step summed, long enough for the dynamics to settle.

    Returns
    -------
    LoopDelay
        The delay [samples], with the number of steps and their spread.

    """
    if isinstance(window, bool) or not isinstance(window, numbers.Integral) or window < 1:
        raise ValueError(f'window must be an integer >= 1, got {window!r}')
    v = np.asarray(v, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if v.size == 0 or v.size != y.size:
        raise ValueError(f'need one output per drive sample, got {v.size} drive and '
                         f'{y.size} output samples')
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(y))):
        raise ValueError('the drive and the output must be finite')
    holds = [(start, end) for start, end in _holds(v) if end - start >= window + _MIN_TAIL]
    delays, weights = [], []
    for (previous, before_end), (start, end) in zip(holds[:-1], holds[1:]):
        if before_end != start:
            continue  # a short hold in between: no settled level before this step
        before = np.mean(y[previous + window:start])
        after = np.mean(y[start + window:end])
        if after == before:
            continue
        response = (y[start:start + window] - before) / (after - before)
        delays.append(float(np.sum(1.0 - response)))
        weights.append((after - before) ** 2)
    if not delays:
        raise ValueError(f'no voltage step held for at least {window + _MIN_TAIL} samples '
                         'after a hold as long: nothing to measure the delay on')
    delays, weights = np.array(delays), np.array(weights)
    mean = float(np.average(delays, weights=weights))
    spread = float(np.sqrt(np.average((delays - mean) ** 2, weights=weights)))
    return LoopDelay(samples=mean, steps=int(delays.size), spread=spread)
