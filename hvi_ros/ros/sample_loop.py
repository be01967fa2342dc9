"""
The sample clock of a real-time node: absolute deadlines on the monotonic clock.

The deadlines are ``start_ns + j * period_ns`` of
:func:`time.monotonic_ns`, ``j = 1, 2, ...``, with the period in whole
nanoseconds, so they neither drift nor depend on the ROS clock (a jump of system time,
a looped bag or an NTP step leaves them alone). :class:`SampleGrid` keeps
that grid and counts, ROS-free; :class:`SampleLoop` wakes a node on it with
an rclpy timer on the steady clock, which works on every executor (rcl's
timers are absolute as well: a timer more than a period late moves on to
its next deadline).

Sample 0 is the first wake-up's (however long the node took to start
spinning), and sample ``k`` is due ``k`` periods after it. At each wake-up
the latest deadline passed is the sample that runs, once:

* a deadline passed without its sample is a **missed** deadline, counted
  and never made up, so outputs do not come in bursts of stale samples;
* a wake-up before the next deadline (or a second one for the same
  deadline) runs nothing, so two samples never share a period;
* a sample run more than half a period after its deadline is **late**.

The node's step gets the sample index, so a signal computed from it (the
reference's ``t = k / sample_rate_hz``) keeps its phase however late the
wake-up, and the monotonic time of the wake-up, to judge the age of its
inputs on the same clock.
"""

import time

from hvi_ros.ros.timing import steady_clock

__all__ = ['SampleGrid', 'SampleLoop']

_NS_PER_S = 1_000_000_000


class SampleGrid:
    """
    Absolute deadlines of a periodic loop, and what became of them.

    Parameters
    ----------
    sample_rate_hz : float
        Samples per second [Hz].
    start_ns : int
        Monotonic time of the start [ns]; the first deadline is one period
        later.

    Attributes
    ----------
    period_ns : int
        Period [ns].
    samples : int
        Samples run.
    missed : int
        Deadlines that passed without their sample.
    late : int
        Samples run more than half a period after their deadline.
    max_lateness_ns : int
        Longest time from a deadline to its sample [ns].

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

    def deadline_ns(self, index):
        """
        Return the deadline of a sample.

        Parameters
        ----------
        index : int
            Sample index, from 0.

        Returns
        -------
        int
            Monotonic time [ns].

        """
        return self._first_ns + index * self.period_ns

    def due(self, now_ns):
        """
        Return the sample to run at a wake-up, and count it.

        Parameters
        ----------
        now_ns : int
            Monotonic time of the wake-up [ns].

        Returns
        -------
        int or None
            Index of the latest sample whose deadline has passed, or None
            if it ran already (or none is due yet).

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

    def items(self):
        """
        Return the counts as diagnostic key/values.

        Returns
        -------
        dict
            Missed deadlines, late samples and the longest lateness [s].

        """
        return {'missed deadlines': self.missed, 'late samples': self.late,
                'longest lateness [s]': self.max_lateness_ns / _NS_PER_S}


class SampleLoop:
    """
    Call a node's step once per deadline of a :class:`SampleGrid`.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; the loop's timer belongs to it.
    sample_rate_hz : float
        Samples per second [Hz].
    step : callable
        ``step(index, now_ns)``: the sample index and the monotonic time of
        the wake-up [ns].

    Attributes
    ----------
    grid : SampleGrid
        The deadlines and their counts.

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
