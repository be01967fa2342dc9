"""
The recorder's ROS-free bookkeeping: pending messages, clock stamps, bag names.

Times are integer nanoseconds: publication times on the host clock, clock
values in simulated time.
"""

import bisect
import time

import numpy as np

__all__ = ['CLOCK_MARGIN_NS', 'ClockHistory', 'TopicBuffer', 'default_output', 'write_ready']

CLOCK_MARGIN_NS = 2_000_000_000
"""Clock history kept behind the oldest message still waiting to be stamped [ns]."""


def default_output(now=None):
    """Return ``hvi_bag_YYYY_MM_DD-HH_MM_SS`` of local time ``now``, as ``ros2 bag record``."""
    return time.strftime('hvi_bag_%Y_%m_%d-%H_%M_%S', time.localtime(now))


class TopicBuffer:
    """The messages of one recorded ``topic`` waiting to be written; ``limit`` 0 = no limit."""

    def __init__(self, topic, limit=0):
        self.topic = topic
        self.limit = limit
        self.times = []
        self.payloads = []
        self.received = 0
        self.written = 0

    @property
    def full(self):
        """Whether the limit is reached."""
        return self.limit > 0 and self.received >= self.limit

    def add(self, payload, time_ns):
        """Add one message: its serialized bytes and its time [ns]."""
        self.payloads.append(payload)
        self.times.append(time_ns)
        self.received += 1

    def take(self, limit_ns=None):
        """Remove and return ``(times, payloads)`` at or before ``limit_ns``; None takes all."""
        times = np.asarray(self.times, dtype=np.int64)
        if limit_ns is None or times.size == 0 or times.max() <= limit_ns:
            payloads = self.payloads
            self.times, self.payloads = [], []
            return times, payloads
        ready = times <= limit_ns
        payloads = [self.payloads[k] for k in np.flatnonzero(ready)]
        self.payloads = [self.payloads[k] for k in np.flatnonzero(~ready)]
        self.times = times[~ready].tolist()
        return times[ready], payloads


class ClockHistory:
    """The ``/clock`` messages received, by publication time."""

    def __init__(self):
        self._published = []
        self._values = []

    def add(self, published_ns, clock_ns):
        """Add one clock message: its publication time on the host clock and its value [ns]."""
        self._published.append(published_ns)
        self._values.append(clock_ns)

    @property
    def latest_published_ns(self):
        """Publication time of the last clock received [ns], None before the first."""
        return self._published[-1] if self._published else None

    def stamps(self, times):
        """Return per message the latest clock published at or before it, else 0 [ns]."""
        times = np.asarray(times, dtype=np.int64)
        values = np.asarray(self._values, dtype=np.int64)
        if values.size == 0:
            return np.zeros_like(times)
        index = np.searchsorted(np.asarray(self._published, dtype=np.int64), times,
                                side='right') - 1
        return np.where(index >= 0, values[np.maximum(index, 0)], 0)

    def trim(self, oldest_waiting_ns):
        """Forget the clocks that no message published at or after ``oldest_waiting_ns`` needs."""
        if len(self._published) < 2:
            return
        latest = self._published[-1]
        oldest = latest if oldest_waiting_ns is None else min(oldest_waiting_ns, latest)
        horizon = oldest - CLOCK_MARGIN_NS
        # Keep the last clock before the horizon: it stamps what follows it.
        cut = bisect.bisect_right(self._published, horizon) - 1
        if cut > 0:
            del self._published[:cut], self._values[:cut]


def write_ready(bag, buffers, decode, clock=None, final=False):
    """
    Write the pending messages that can be stamped now.

    Parameters
    ----------
    bag : Float64BagWriter
        The open bag.
    buffers : sequence of TopicBuffer
        The recorded topics.
    decode : callable
        ``decode(payloads) -> numpy.ndarray`` of the values.
    clock : ClockHistory, optional
        Stamps the messages in simulated time; None keeps their own times.
    final : bool, optional
        Write everything; otherwise messages after the last clock wait for theirs.

    """
    limit = None
    if clock is not None and not final:
        limit = clock.latest_published_ns
        if limit is None:
            return
    for buffer in buffers:
        times, payloads = buffer.take(limit)
        if payloads:
            stamps = times if clock is None else clock.stamps(times)
            bag.write_many(buffer.topic, stamps, decode(payloads))
            buffer.written += len(payloads)
    if clock is not None:
        waiting = [buffer.times[0] for buffer in buffers if buffer.times]
        clock.trim(min(waiting) if waiting else None)
