"""
The sample clock of a real-time node: absolute deadlines on the monotonic clock.

They neither drift nor follow the ROS clock; docs/ros.md says which deadline
a wake-up runs. :class:`SampleGrid` counts and :class:`LoopTiming` measures, ROS-free;
:class:`SampleLoop` wakes a node on the grid with a steady-clock timer. Garbage is
collected after a sample, not within one (:func:`settle_garbage`, :func:`collect_at_idle`;
docs/benchmarks.md measures it).
"""

import gc
import math
import time

from hvi_ros.ros.timing import steady_clock

__all__ = ['DEADLINE_ERROR', 'DEADLINE_WARN', 'GC_THRESHOLDS', 'LoopTiming', 'SampleGrid',
           'SampleLoop', 'collect_at_idle', 'settle_garbage']

_NS_PER_S = 1_000_000_000

DEADLINE_WARN, DEADLINE_ERROR = 0.05, 0.25
"""Shares of a window's deadlines missed above which health is WARN, ERROR (late: WARN)."""

GC_THRESHOLDS = (700, 10, 10)
"""Counts at which a sample's end collects each generation, CPython's automatic thresholds."""

_GC_BACKSTOP = 20
"""The automatic young collection, a backstop: at this many times the idle threshold."""


def settle_garbage():
    """Collect and freeze the objects of the start-up; leave collections to the samples' ends."""
    gc.collect()
    gc.freeze()  # never scanned again: a young collection only sees what samples made
    gc.set_threshold(GC_THRESHOLDS[0] * _GC_BACKSTOP, *GC_THRESHOLDS[1:])


def collect_at_idle():
    """After a sample: collect the oldest generation past its threshold of GC_THRESHOLDS."""
    counts = gc.get_count()
    for generation in (2, 1, 0):
        if counts[generation] >= GC_THRESHOLDS[generation]:
            gc.collect(generation)
            return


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
        Return the deadlines since the last call: the shares missed and late, and the rate run.

        Returns
        -------
        tuple of float
            ``(missed, late, achieved_hz)``; ``(0.0, 0.0, nominal rate)`` if no deadline
            has passed.

        """
        counts = (self.samples, self.missed, self.late)
        samples, missed, late = (now - then for now, then in zip(counts, self._window_start))
        self._window_start = counts
        deadlines = samples + missed
        if deadlines == 0:
            return 0.0, 0.0, _NS_PER_S / self.period_ns
        return missed / deadlines, late / deadlines, samples / deadlines * _NS_PER_S / (
            self.period_ns)

    def items(self):
        """Return the counts as diagnostic key/values."""
        return {'missed deadlines': self.missed, 'late samples': self.late,
                'longest lateness [s]': self.max_lateness_ns / _NS_PER_S}


class LoopTiming:
    """
    Achieved rate, jitter and latency of a loop's outputs over one diagnostics window.

    :meth:`sample` is called at each output, :meth:`items` reports the window since the
    previous report (or ``start_ns``) and starts the next; docs/safety.md defines the figures.
    """

    def __init__(self, start_ns):
        self._start_ns = start_ns
        self._last_ns = self._receipt_ns = None
        self._clear()

    def _clear(self):
        self._samples = self._intervals = self._latencies = 0
        self._sum = self._squares = self._longest = self._latency_sum = self._latency_max = 0.0

    def sample(self, now_ns, receipt_ns=None):
        """Count an output at ``now_ns``; ``receipt_ns``: its trigger's receipt [ns], or None."""
        self._samples += 1
        if self._last_ns is not None:
            interval = (now_ns - self._last_ns) / _NS_PER_S
            self._intervals += 1
            self._sum += interval
            self._squares += interval * interval
            self._longest = max(self._longest, interval)
        self._last_ns = now_ns
        if receipt_ns is not None and receipt_ns != self._receipt_ns:
            # Each trigger message counts once: at the first output computed with it.
            self._receipt_ns = receipt_ns
            latency = (now_ns - receipt_ns) / _NS_PER_S
            self._latencies += 1
            self._latency_sum += latency
            self._latency_max = max(self._latency_max, latency)

    def items(self, now_ns):
        """Return the window's figures as diagnostic key/values and start a new window."""
        window = (now_ns - self._start_ns) / _NS_PER_S
        count = self._intervals
        mean = self._sum / count if count else math.nan
        spread = math.sqrt(max(self._squares / count - mean * mean, 0.0)) if count else math.nan
        items = {'achieved rate [Hz]': self._samples / window if window > 0.0 else math.nan,
                 'jitter [s]': spread,
                 'longest interval [s]': self._longest if count else math.nan,
                 'latency mean [s]': (self._latency_sum / self._latencies if self._latencies
                                      else math.nan),
                 'latency max [s]': self._latency_max if self._latencies else math.nan}
        self._start_ns = now_ns
        self._clear()
        return items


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
            collect_at_idle()

    def destroy(self):
        """Stop the loop: destroy its timer."""
        self._node.destroy_timer(self._timer)
