"""
Oscillation and saturation of a feedback loop, judged per sample over a sliding window.

:class:`LoopFaultDetector` sees each sample's error in volts and whether the drive sat at a
limit; docs/safety.md states the rules and why they judge the error, not the drive.
"""

import math

__all__ = ['LoopFaultDetector']

_LIMIT, _OUTSIDE, _CROSSING, _REVERSAL = 1, 2, 4, 8


class LoopFaultDetector:
    """
    Find a limit cycle, a drive held at a limit, or chatter near the Nyquist rate.

    Over the last ``window`` samples it is a fault when the drive sat at a limit for
    ``fraction`` of them, once the loop has closed (from the first error within the band);
    when the error left the band ``[-band, band]`` for ``fraction`` of them and crossed from
    one side of it to the other as often as a cycle of ``period`` samples would, four times
    at least (a limit cycle, at the rails or not); or when the error's sample-to-sample
    change reversed, by more than ``chatter_step`` both ways, in ``fraction`` of them (a
    period of two to four samples). docs/safety.md says why.

    Parameters
    ----------
    window : int
        Samples of the sliding window, >= 1.
    band : float
        Error the loop may keep without judging it off its setpoint, > 0 [V].
    period : float
        Longest period of a limit cycle [samples]; 0 = no limit-cycle rule.
    fraction : float
        Share of the window, in (0, 1].
    chatter_step : float
        Smallest change that counts in a reversal, > 0 [V].

    """

    def __init__(self, window, band, period, fraction, chatter_step):
        if window < 1 or period < 0.0 or not 0.0 < fraction <= 1.0:
            raise ValueError(f'need window >= 1, period >= 0 and fraction in (0, 1], got '
                             f'{window!r}, {period!r}, {fraction!r}')
        if not band > 0.0 or not chatter_step > 0.0:
            raise ValueError(f'band and chatter_step must be > 0 V, got {band!r}, '
                             f'{chatter_step!r}')
        self.window, self.band = int(window), band
        self.crossings = max(4, math.ceil(2 * self.window / period)) if period > 0.0 else 0
        self.chatter_step = chatter_step
        self._needed = math.ceil(fraction * self.window)
        self.reset()

    def reset(self):
        """Forget the window and any fault found."""
        self._ring = [0] * self.window
        self._counts = dict.fromkeys((_LIMIT, _OUTSIDE, _CROSSING, _REVERSAL), 0)
        self._side = 0
        self._closed = False
        self._last = self._change = math.nan
        self.samples = 0
        self.fault = self.onset = self.found_at = None

    def step(self, error, at_limit):
        """
        Judge one sample.

        Parameters
        ----------
        error : float
            The loop's error [V]; NaN when there is none this sample (it breaks the chains).
        at_limit : bool
            Whether the drive sat at a voltage limit.

        Returns
        -------
        str or None
            The fault's description at the sample that finds it, else None; after that the
            fault stays in :attr:`fault` (with the samples :attr:`onset` and
            :attr:`found_at`) until :meth:`reset`.

        """
        if self.fault is not None:
            return None
        flags = 0
        if math.isfinite(error):
            side = 1 if error > self.band else -1 if error < -self.band else 0
            self._closed = self._closed or not side
            if side:
                flags |= _OUTSIDE
                if side == -self._side:
                    flags |= _CROSSING
                self._side = side
            change, last = error - self._last, self._change
            if (abs(change) > self.chatter_step and abs(last) > self.chatter_step
                    and change * last < 0.0):
                flags |= _REVERSAL
            self._last, self._change = error, change
        else:
            self._last = self._change = math.nan
        if at_limit and self._closed:
            flags |= _LIMIT
        position = self.samples % self.window
        old, self._ring[position] = self._ring[position], flags
        counts = self._counts
        for bit in counts:
            counts[bit] += bool(flags & bit) - bool(old & bit)
        self.samples += 1
        return self._judge()

    def _judge(self):
        counts, needed, window = self._counts, self._needed, self.window
        if counts[_LIMIT] >= needed:
            found = _LIMIT, f'drive at a voltage limit in {counts[_LIMIT]} of {window} samples'
        elif self.crossings and counts[_CROSSING] >= self.crossings and \
                counts[_OUTSIDE] >= needed:
            found = _CROSSING, (f'limit cycle: error beyond +-{self.band:g} V in '
                                f'{counts[_OUTSIDE]} of {window} samples, '
                                f'{counts[_CROSSING]} crossings')
        elif counts[_REVERSAL] >= needed:
            found = _REVERSAL, (f'oscillation near the Nyquist rate: {counts[_REVERSAL]} '
                                f'reversals in {window} samples')
        else:
            return None
        bit, self.fault = found
        self.found_at = self.samples - 1
        start = max(0, self.samples - window)
        self.onset = next(k for k in range(start, self.samples)
                          if self._ring[k % window] & (_OUTSIDE if bit == _CROSSING else bit))
        return self.fault
