"""
Identification of the loop delay from a record of held voltage steps.

Each step's response, normalised by its size, shows the linear dynamics
alone; its delay is their centroid (docs/models.md).
"""

from dataclasses import asdict, dataclass
import numbers

import numpy as np

__all__ = ['LoopDelay', 'identify_loop_delay', 'identify_stamped_loop_delay']

_MIN_TAIL = 10
# Fewest samples of a hold after the window; their mean is its settled level.


@dataclass(frozen=True)
class LoopDelay:
    """
    Delay from the drive to the measured output, from held voltage steps.

    Parameters
    ----------
    samples : float
        Weighted mean delay [samples].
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

    ``ValueError`` on invalid input, or if no step is held long enough after a hold.

    Parameters
    ----------
    v : array_like
        Drive voltage of each sample, held from its instant on, in steps [V].
    y : array_like
        Output measured at each sample's instant [m].
    window : int, optional
        Samples after a step over which the response settles and is summed.

    Returns
    -------
    LoopDelay
        The delay, the number of steps and their spread.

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


def identify_stamped_loop_delay(v_ns, v, y_ns, y, period_s, window_s, oversample=10):
    """
    Identify the delay of a real-time record, whose samples carry their own times, in seconds.

    Both series are held from their stamps onto a grid ``oversample`` times finer than the
    loop's period, as :func:`identify_loop_delay` takes them.

    Parameters
    ----------
    v_ns, y_ns : array_like
        Stamps of the drive voltages and of the outputs, increasing [ns].
    v, y : array_like
        The drive voltages [V] and the outputs [m].
    period_s, window_s : float
        Sample period of the loop, and the time after a step over which it settles [s].
    oversample : int, optional
        Grid points per period.

    Returns
    -------
    LoopDelay
        ``samples`` and ``spread`` in seconds here, and the number of steps.

    """
    v_ns, y_ns = np.asarray(v_ns, dtype=float), np.asarray(y_ns, dtype=float)
    if v_ns.size < 2 or y_ns.size < 2:
        raise ValueError('need two stamped samples of the drive and of the output at least')
    step_ns = period_s * 1e9 / oversample
    grid = np.arange(max(v_ns[0], y_ns[0]), min(v_ns[-1], y_ns[-1]), step_ns)
    held = [np.asarray(values, dtype=float)[np.searchsorted(stamps, grid, side='right') - 1]
            for stamps, values in ((v_ns, v), (y_ns, y))]
    found = identify_loop_delay(*held, window=max(1, int(round(window_s * 1e9 / step_ns))))
    return LoopDelay(samples=found.samples * step_ns * 1e-9, steps=found.steps,
                     spread=found.spread * step_ns * 1e-9)
