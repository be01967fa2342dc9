"""
The sample clock of a real-time node: absolute deadlines on the monotonic clock.

They neither drift nor follow the ROS clock; docs/ros.md says which deadline
a wake-up runs. :class:`SampleGrid` counts, ROS-free; :class:`SampleLoop`
wakes a node on it with a steady-clock timer.
"""

import time

from hvi_ros.ros.timing import steady_clock

__all__ = ['DEADLINE_ERROR', 'DEADLINE_WARN', 'SampleGrid', 'SampleLoop']

_NS_PER_S = 1_000_000_000

DEADLINE_WARN, DEADLINE_ERROR = 0.05, 0.25
"""Shares of a window's deadlines missed or late above which health is WARN, ERROR."""


class SampleGrid:
    """
    Absolute deadlines of a periodic loop, and what became of them.

    Counts :attr:`samples`, :attr:`missed`, :attr:`late` and
    :attr:`max_lateness_ns`; the first deadline is one period after
    ``start_ns`` (monotonic) at ``sample_rate_hz``.
    """

    def __init__(self, sample_rate_hz, start_ns):
        self.period_ns = max(1, round(_NS_PER_S / sample_rate_hz))
        # Deadline of sample 0: the first one until the first wake-up.
        self._first_ns = start_ns + self.period_ns
        self._next = None
        self.samples = 0
        self.missed = 0
        self.late = 0
        self.max_lateness_ns = 0
        self._window_start = (0, 0, 0)

    def deadline_ns(self, index):
        """Return the monotonic deadline of sample ``index`` [ns]."""
        return self._first_ns + index * self.period_ns

    def due(self, now_ns):
        """
        Return the sample to run at a wake-up at ``now_ns``, and count it.

        None if the latest passed deadline has run already, or none has passed.
        """
        if now_ns < self.deadline_ns(self._next or 0):
            return None
        index = (now_ns - self._first_ns) // self.period_ns
        if self._next is None:
            # The first wake-up is sample 0: the start is not a missed deadline.
            self._first_ns += index * self.period_ns
            index = self._next = 0
        self.missed += index - self._next
        lateness = now_ns - self.deadline_ns(index)
        if 2 * lateness > self.period_ns:
            self.late += 1
        self.max_lateness_ns = max(self.max_lateness_ns, lateness)
        self.samples += 1
        self._next = index + 1
        return index

    def window(self):
        """
        Return the deadlines since the last call: the share missed or late, and the rate run.

        Returns
        -------
        tuple of float
            ``(share, achieved_hz)``; ``(0.0, nominal rate)`` if no deadline has passed.

        """
        counts = (self.samples, self.missed, self.late)
        samples, missed, late = (now - then for now, then in zip(counts, self._window_start))
        self._window_start = counts
        deadlines = samples + missed
        if deadlines == 0:
            return 0.0, _NS_PER_S / self.period_ns
        return (missed + late) / deadlines, samples / deadlines * _NS_PER_S / self.period_ns

    def items(self):
        """Return the counts as diagnostic key/values."""
        return {'missed deadlines': self.missed, 'late samples': self.late,
                'longest lateness [s]': self.max_lateness_ns / _NS_PER_S}


class SampleLoop:
    """
    Call ``step(index, now_ns)`` of ``node`` once per deadline of a :class:`SampleGrid`.

    ``index`` is the sample, ``now_ns`` the monotonic time of the wake-up; the
    grid at ``sample_rate_hz`` is :attr:`grid`.
    """

    def __init__(self, node, sample_rate_hz, step):
        self._node = node
        self._step = step
        # The grid starts just before the timer, whose first deadline is one
        # period after its creation on the same monotonic clock.
        self.grid = SampleGrid(sample_rate_hz, time.monotonic_ns())
        self._timer = node.create_timer(self.grid.period_ns / _NS_PER_S, self._wake,
                                        clock=steady_clock())

    def _wake(self):
        now_ns = time.monotonic_ns()
        index = self.grid.due(now_ns)
        if index is not None:
            self._step(index, now_ns)

    def destroy(self):
        """Stop the loop: destroy its timer."""
        self._node.destroy_timer(self._timer)
