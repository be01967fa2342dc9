"""
The stop request of a node process: SIGINT, SIGTERM, or the node itself.

A terminal's Ctrl-C sends SIGINT to the whole process group, and ``ros2
launch`` then forwards a second SIGINT to each node (and SIGTERM after a
timeout), so a node takes signals at any moment: while Python imports its
modules, while it spins and while it tears down. rclpy's own handler shuts
the context down from a thread of its own and chains to Python's, which
raises ``KeyboardInterrupt`` wherever the main thread happens to be, for
the second SIGINT typically inside ``destroy_node``.

:func:`install_stop_handlers` replaces both: SIGINT and SIGTERM set
:data:`STOP` and leave the context alone, so the node is torn down in order
however many signals follow. A node that is done by itself (a recorder that
has its messages, a player at the end of its bag) calls ``STOP.request()``
from any thread. :func:`hvi_ros.ros.spin.run_nodes` spins in slices of
:data:`hvi_ros.ros.executors.SPIN_SLICE_S` until the request, so Python
runs its signal handler (only ever between two bytecodes of the main
thread) within a slice.

Start-up. Importing a node and compiling its kernels can take seconds on a
loaded machine, longer than ``ros2 launch`` waits before it escalates to
SIGTERM and SIGKILL. While :attr:`StopRequest.interrupts` is set (from the
installation of the handlers until ``run_nodes`` starts to spin) the first
stop signal therefore also raises :class:`StopInterrupt` in the main
thread, which the entry point and ``run_nodes`` take as a requested stop,
together with any exception that follows it (:attr:`StopRequest.interrupted`:
a C extension being imported turns it into ImportError); later signals
never raise. Where Python cannot raise it (a weakref callback of the import
machinery), ``sys.unraisablehook`` takes it silently and the next signal
interrupts instead. This module imports nothing but the standard library, so that
an executable installs the handlers before its heavy imports.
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
    """
    A stop signal during the start-up, raised where the main thread was.

    A BaseException, as KeyboardInterrupt is, so that no ``except
    Exception`` on the way takes it for an error.
    """


class StopRequest:
    """
    Whether the process has been asked to stop, and why.

    Attributes
    ----------
    reason : str or None
        What asked first: a signal name (``'SIGINT'``) or the reason given
        to :meth:`request`; None while nothing has.
    interrupts : bool
        While True, the next stop signal raises :class:`StopInterrupt` in
        the main thread (and clears this flag).
    interrupted : bool
        True once a :class:`StopInterrupt` has been raised: any exception
        after it counts as part of the requested stop.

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
        """
        Ask the process to stop; safe from any thread, repeatable.

        Parameters
        ----------
        reason : str, optional
            What asks, kept if it is the first request.

        """
        with self._lock:
            if self.reason is None:
                self.reason = reason
            self._requested = True

    def takes_unraisable(self, unraisable):
        """
        Take what Python reports of a stop signal instead of raising it.

        Python reports an exception of a weakref callback or of a
        ``__del__`` (the import machinery has both) through
        ``sys.unraisablehook`` and goes on; for a :class:`StopInterrupt`
        the start-up then goes on too, so the next stop signal should
        interrupt it again. Python also reports there a stop signal that
        came just as :func:`ignore_stop_signals` set it to be ignored
        (after Python last ran its handlers): ``OSError: Signal 2 ignored
        due to race condition``. It is ignored, as asked, so it is taken
        without a word.

        Parameters
        ----------
        unraisable : object
            What ``sys.unraisablehook`` gets (``exc_value``, ...).

        Returns
        -------
        bool
            True if it was a StopInterrupt or an ignored stop signal, now
            taken; False for anything else, which the previous hook should
            report.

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
    Make SIGINT and SIGTERM request a stop of the process; idempotent.

    Call it from the main thread, as early as possible (before importing
    numpy or rclpy). Signals ignored at start are taken as well: ``ros2
    launch`` stops its nodes with SIGINT even when it was itself started
    with SIGINT ignored. The first installation starts the start-up phase
    (:attr:`StopRequest.interrupts`).

    Returns
    -------
    StopRequest
        :data:`STOP`.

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

    Python's finalization puts the default action (terminate) back for
    every signal that has a Python handler, so a last SIGINT of a storm
    would end a process that stopped cleanly with status -2; an ignored
    signal stays ignored.
    """
    STOP.interrupts = False
    for number in STOP_SIGNALS:
        signal.signal(number, signal.SIG_IGN)
