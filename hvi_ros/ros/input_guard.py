"""
Checks of the values arriving on a node's input topics.

ROS-free bookkeeping used by every node of the graph (see
:mod:`hvi_ros.ros.health` for how it is published). :class:`InputGuard`
checks one input's samples. A non-finite sample is rejected: the node goes on
with the last good value. A sample outside the input's range is, depending on
the input, rejected, clamped into the range or passed on; either way it is
counted. Rejections are logged once per burst: one warning when a burst
starts, one info line with the count when good data resumes. It does a
comparison and an increment per sample, so it costs the loop next to nothing.
"""

import math

from hvi_ros.core.choices import require_choice

__all__ = ['InputGuard', 'OUT_OF_RANGE_ACTIONS']

OUT_OF_RANGE_ACTIONS = ('reject', 'clamp', 'pass')
"""What an :class:`InputGuard` does with a finite sample outside its range."""


class InputGuard:
    """
    Accept, clamp or reject the samples of one input; count and report.

    Parameters
    ----------
    name : str
        Input name, used in the log lines and diagnostic keys.
    logger : object
        Has ``warning(str)`` and ``info(str)`` (an rclpy logger).
    initial : float, optional
        Value used until a good sample arrives (NaN: none).
    low, high : float, optional
        Range of the input [unit of the input].
    out_of_range : str, optional
        One of :data:`OUT_OF_RANGE_ACTIONS`.

    Attributes
    ----------
    last_good : float
        Last accepted value.
    rejected : int
        Samples rejected since the start.
    out_of_range : int
        Finite samples outside the range since the start (clamped, passed or
        rejected).
    in_burst : bool
        True while the latest sample was rejected.

    Raises
    ------
    ValueError
        If ``out_of_range`` is unknown.

    """

    def __init__(self, name, logger, initial=math.nan, low=-math.inf, high=math.inf,
                 out_of_range='reject'):
        self.name = name
        self._logger = logger
        self._action = require_choice('out_of_range', out_of_range, OUT_OF_RANGE_ACTIONS)
        self.last_good = initial
        self.low, self.high = low, high
        self.rejected = 0
        self.out_of_range = 0
        self.in_burst = False
        self._burst = 0

    def set_range(self, low, high):
        """
        Change the range, e.g. after a parameter change.

        Parameters
        ----------
        low, high : float
            New range [unit of the input].

        """
        self.low, self.high = low, high

    def check(self, value):
        """
        Return the value the node should use for one sample.

        Parameters
        ----------
        value : float
            The sample as it arrived.

        Returns
        -------
        float
            ``value``, clamped into the range where this input clamps, or
            :attr:`last_good` if the sample is rejected.

        """
        if not math.isfinite(value):
            return self._reject(value)
        if not self.low <= value <= self.high:
            self.out_of_range += 1
            if self._action == 'reject':
                return self._reject(value)
            if self._action == 'clamp':
                value = min(max(value, self.low), self.high)
        if self.in_burst:
            self.in_burst = False
            self._logger.info(f'{self.name}: good data again after {self._burst} rejected '
                              f'sample(s), {self.rejected} in all')
        self.last_good = value
        return value

    def _reject(self, value):
        self.rejected += 1
        if not self.in_burst:
            self.in_burst = True
            self._burst = 0
            self._logger.warning(f'{self.name}: rejecting {value!r} (outside '
                                 f'[{self.low!r}, {self.high!r}] or not finite), '
                                 f'holding {self.last_good!r}')
        self._burst += 1
        return self.last_good

    def items(self):
        """
        Return the counters as diagnostic key/values.

        Returns
        -------
        dict
            ``{'<name> rejected': int, '<name> out of range': int}``.

        """
        return {f'{self.name} rejected': self.rejected,
                f'{self.name} out of range': self.out_of_range}
