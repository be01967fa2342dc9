"""
Count the callbacks of a real-time loop that ran more than a period late.

ROS-free: a comparison and an increment per callback.
"""

import time

__all__ = ['LoopMonitor']


class LoopMonitor:
    """
    Count the callbacks of a periodic loop that ran more than a period late.

    Parameters
    ----------
    period_s : float
        Period of the loop [s].

    Attributes
    ----------
    overruns : int
        Callbacks that came more than two periods after the previous one
        (more than a period late).
    ticks : int
        Callbacks so far.

    """

    def __init__(self, period_s):
        self._limit_ns = 2 * round(period_s * 1e9)
        self._last_ns = None
        self.overruns = 0
        self.ticks = 0

    def tick(self, now_ns=None):
        """
        Record one callback.

        Parameters
        ----------
        now_ns : int, optional
            Steady time of the callback [ns]; defaults to
            :func:`time.monotonic_ns`.

        """
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        if self._last_ns is not None and now_ns - self._last_ns > self._limit_ns:
            self.overruns += 1
        self._last_ns = now_ns
        self.ticks += 1
