"""
Checks of the values arriving on a node's input topics (ROS-free bookkeeping).

What is rejected, clamped or passed, and what is logged, is in docs/safety.md.
"""

import math

from hvi_ros.core.choices import require_choice

__all__ = ['InputGuard', 'OUT_OF_RANGE_ACTIONS']

OUT_OF_RANGE_ACTIONS = ('reject', 'clamp', 'pass')
"""What an :class:`InputGuard` does with a finite sample outside its range."""


class InputGuard:
    """
    Accept, clamp or reject the samples of input ``name``; count and report.

    A finite sample outside ``[low, high]`` is handled as ``out_of_range`` says
    (one of :data:`OUT_OF_RANGE_ACTIONS`, else ``ValueError``); ``initial`` is
    used until a good sample arrives (NaN: none); ``logger`` has ``warning`` and
    ``info``. ``name`` also starts the diagnostic keys.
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
        """Change the range to ``[low, high]``, e.g. after a parameter change."""
        self.low, self.high = low, high

    def check(self, value):
        """Return the value to use for sample ``value``: it, clamped, or the last good one."""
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
        """Return the counters as diagnostic key/values."""
        return {f'{self.name} rejected': self.rejected,
                f'{self.name} out of range': self.out_of_range}
