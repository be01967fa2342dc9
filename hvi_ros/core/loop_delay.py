"""
Identification of the loop delay from a record of held voltage steps.

The drive computed at sample ``k`` is held from ``t_k`` on; the plant's
mode, the zero-order hold and the sensor make it show in the output
gradually, in the samples after. For a setpoint that is slow against these
dynamics their whole effect is a delay, the centroid of the response: the
compensator removes it by inverting the setpoint predicted that far ahead
(:mod:`hvi_ros.core.prediction`). At the paper's 60 Hz test a tenth of a
sample of delay is 45 nm of error, so it is measured, not assumed.

The record is of the open-loop stack driven by voltage steps, each held
long enough for the mode to ring out. The hysteresis does not blur the
measurement: it is rate-independent, so the static displacement jumps at
the step, by however much the hysteresis makes it, and the shape of the
response in time is the linear dynamics alone. Each step is normalised by
its own size, ``s[j] = (y[k0 + j] - before) / (after - before)`` with
``k0`` the first sample of the new voltage and ``before``, ``after`` the
settled levels of the holds around it, and its delay is the area above the
normalised response,

    d = sum over j = 0 .. window - 1 of (1 - s[j]),

the centroid of the impulse response (``d = 1`` for an output that reaches
the new level exactly one sample after the step). Steps are combined with
weights ``(after - before)^2``, since the noise of ``s`` falls with the size
of the step. Creep, slow against a hold, adds a bias of the order of the
creep reached during the window.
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
        """
        Return the result as plain values.

        Returns
        -------
        dict
            ``samples``, ``steps`` and ``spread``.

        """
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
        Drive voltage computed at each sample and held from its instant on
        [V]: constant over holds, changing in steps.
    y : array_like
        Output measured at each sample's instant [m].
    window : int, optional
        Samples after each step over which the response is summed, > 0:
        long enough for the dynamics to settle (40 samples, 4 ms at
        10 kHz, for a 3 kHz mode with 0.2 damping leaves 3e-7 of its
        ringing).

    Returns
    -------
    LoopDelay
        The delay [samples], with the number of steps and their spread.

    Raises
    ------
    ValueError
        If the input is empty, of different lengths or not finite, or if
        no step is held, after a hold, for more than ``window + 10``
        samples.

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
