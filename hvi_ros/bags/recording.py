"""
The ROS-free bookkeeping of a recorder: pending messages, clock stamps, names.

The ``bag_recorder`` node takes raw messages from its subscriptions and
hands them here; this module decides what is written when, and with which
stamp:

* :class:`TopicBuffer` holds one topic's messages until they are written,
  and counts them against an optional limit;
* :class:`ClockHistory` holds the ``/clock`` messages of a simulated-time
  graph by their publication time, and stamps a message with the latest
  clock published before it (0 before the first clock);
* :func:`write_ready` writes what can be stamped now;
* :func:`default_output` names a bag as ``ros2 bag record`` does.

Times are integers in nanoseconds: publication times on the host clock,
clock values in simulated time.
"""

import bisect
import time

import numpy as np

__all__ = ['CLOCK_MARGIN_NS', 'ClockHistory', 'TopicBuffer', 'default_output', 'write_ready']

CLOCK_MARGIN_NS = 2_000_000_000
"""Clock history kept behind the oldest message still waiting to be stamped [ns]."""


def default_output(now=None):
    """
    Return the default bag name, after the time of day.

    Parameters
    ----------
    now : float, optional
        Seconds since the epoch; defaults to the current time.

    Returns
    -------
    str
        ``hvi_bag_YYYY_MM_DD-HH_MM_SS`` (local time), as ``ros2 bag record``
        names its bags.

    """
    return time.strftime('hvi_bag_%Y_%m_%d-%H_%M_%S', time.localtime(now))


class TopicBuffer:
    """
    The messages of one recorded topic that wait to be written.

    Parameters
    ----------
    topic : str
        Resolved topic name.
    limit : int
        Messages to record at most; 0 = no limit.

    Attributes
    ----------
    received : int
        Messages added so far.
    written : int
        Messages written so far (counted by :func:`write_ready`).
    times : list of int
        Times of the pending messages [ns].

    """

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
        """
        Add one message.

        Parameters
        ----------
        payload : bytes
            The serialized message.
        time_ns : int
            Its time [ns].

        """
        self.payloads.append(payload)
        self.times.append(time_ns)
        self.received += 1

    def take(self, limit_ns=None):
        """
        Remove and return the pending messages with times at or before a limit.

        Parameters
        ----------
        limit_ns : int, optional
            Latest time to take [ns]; None takes every pending message.

        Returns
        -------
        times : numpy.ndarray
            Their times [ns], int64, in arrival order.
        payloads : list of bytes
            The messages.

        """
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
        """
        Add one clock message.

        Parameters
        ----------
        published_ns : int
            When it was published, on the host clock [ns].
        clock_ns : int
            The simulated time it carries [ns].

        """
        self._published.append(published_ns)
        self._values.append(clock_ns)

    @property
    def latest_published_ns(self):
        """Publication time of the last clock received [ns], None before the first."""
        return self._published[-1] if self._published else None

    def stamps(self, times):
        """
        Return the simulated time shown when each message was published.

        Parameters
        ----------
        times : array_like of int
            Publication times of messages [ns].

        Returns
        -------
        numpy.ndarray
            For each message the value of the latest clock published at or
            before it, 0 before the first clock [ns], int64.

        """
        times = np.asarray(times, dtype=np.int64)
        values = np.asarray(self._values, dtype=np.int64)
        if values.size == 0:
            return np.zeros_like(times)
        index = np.searchsorted(np.asarray(self._published, dtype=np.int64), times,
                                side='right') - 1
        return np.where(index >= 0, values[np.maximum(index, 0)], 0)

    def trim(self, oldest_waiting_ns):
        """
        Forget the clocks that no pending message can need.

        Parameters
        ----------
        oldest_waiting_ns : int or None
            Publication time of the oldest message not yet stamped [ns];
            None if there is none.

        """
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
        ``decode(payloads) -> numpy.ndarray`` of the Float64 values.
    clock : ClockHistory, optional
        In simulated time, the clock that stamps the messages; None writes
        the messages' own times.
    final : bool, optional
        Write everything (at close); otherwise a message published after the
        last clock received waits, since its clock may still be on its way.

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
