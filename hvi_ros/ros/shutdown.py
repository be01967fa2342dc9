"""
The stop request of a node process: SIGINT, SIGTERM, or the node itself.

rclpy's handler raises ``KeyboardInterrupt`` wherever the main thread is,
e.g. in ``destroy_node`` at a forwarded second SIGINT; here a signal only
sets :data:`STOP`, so the teardown runs in order (docs/safety.md). Standard
library only, so an executable installs the handlers before heavy imports.
"""

import signal
import sys
import threading

__all__ = [
    'STOP', 'STOP_SIGNALS', 'StopInterrupt', 'StopRequest', 'ignore_stop_signals',
    'install_stop_handlers',
]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""Signals that ask a node process to stop."""

# CPython's report of a signal whose handler became SIG_IGN while it was pending.
_IGNORED_IN_A_RACE = {f'Signal {int(number)} ignored due to race condition'
                      for number in STOP_SIGNALS}


class StopInterrupt(BaseException):
    """A stop signal during the start-up; a BaseException, so ``except Exception`` passes it."""


class StopRequest:
    """
    Whether the process has been asked to stop, and why (:attr:`reason`).

    While :attr:`interrupts` is set (the start-up) the next stop signal raises
    :class:`StopInterrupt`; :attr:`interrupted` then makes any later exception
    part of the stop.
    """

    def __init__(self):
        self.reason = None
        self.interrupts = False
        self.interrupted = False
        # A plain flag: a signal handler may interrupt the main thread
        # anywhere, also inside a lock that an Event would take again.
        self._requested = False
        self._lock = threading.Lock()

    @property
    def requested(self):
        """Whether a stop has been requested."""
        return self._requested

    def request(self, reason='requested'):
        """Ask the process to stop, for ``reason`` if it is the first; any thread."""
        with self._lock:
            if self.reason is None:
                self.reason = reason
            self._requested = True

    def takes_unraisable(self, unraisable):
        """
        Tell whether ``sys.unraisablehook``'s ``unraisable`` is a stop signal, and take it.

        A :class:`StopInterrupt` in a weakref callback of the import machinery lands
        there, and so does CPython's ``Signal 2 ignored due to race condition``.
        """
        error = unraisable.exc_value
        if isinstance(error, OSError):
            return str(error) in _IGNORED_IN_A_RACE
        if not isinstance(error, StopInterrupt):
            return False
        self.interrupts = True
        return True

    def _on_signal(self, number, frame):
        # Runs in the main thread between any two bytecodes, maybe inside
        # request() or another handler: no lock; setting attributes is safe.
        if self.reason is None:
            self.reason = signal.Signals(number).name
        self._requested = True
        if self.interrupts:
            self.interrupts = False
            self.interrupted = True
            raise StopInterrupt(self.reason)


STOP = StopRequest()
"""The stop request of this process."""

_installed = False


def install_stop_handlers():
    """
    Make SIGINT and SIGTERM request a stop; return :data:`STOP`. Idempotent.

    Call it from the main thread before importing numpy or rclpy. Signals
    ignored at start are taken too: ``ros2 launch`` stops its nodes with SIGINT
    even when itself started with SIGINT ignored.
    """
    global _installed
    if not _installed:
        previous = sys.unraisablehook

        def unraisable(report):
            if not STOP.takes_unraisable(report):
                previous(report)

        sys.unraisablehook = unraisable
        for number in STOP_SIGNALS:
            signal.signal(number, STOP._on_signal)
        _installed = True
        STOP.interrupts = not STOP.requested
    return STOP


def ignore_stop_signals():
    """
    Ignore SIGINT and SIGTERM from now on: the process is about to exit.

    Python's finalization restores the terminating default of signals with a
    Python handler, so a late SIGINT would turn a clean stop into status -2.
    """
    STOP.interrupts = False
    for number in STOP_SIGNALS:
        signal.signal(number, signal.SIG_IGN)
