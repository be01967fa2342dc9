"""The stop request: the first reason is kept; a request from another thread is seen."""

import threading
from types import SimpleNamespace

from hvi_ros.ros.shutdown import StopInterrupt, StopRequest


def _report(error):
    """Return what ``sys.unraisablehook`` gets for an error."""
    return SimpleNamespace(exc_value=error)


def test_request_keeps_the_first_reason():
    stop = StopRequest()
    assert not stop.requested and stop.reason is None
    stop.request('done')
    stop.request('SIGINT')
    assert stop.requested and stop.reason == 'done'


def test_a_request_from_another_thread_is_seen_by_this_one():
    stop = StopRequest()
    thread = threading.Thread(target=stop.request, args=('playback done',))
    thread.start()
    thread.join()
    assert stop.requested and stop.reason == 'playback done'


def test_a_stop_interrupt_python_could_not_raise_is_taken_and_the_next_signal_interrupts():
    stop = StopRequest()

    assert stop.takes_unraisable(_report(StopInterrupt('SIGINT')))
    assert stop.interrupts
    stop.interrupts = False
    assert not stop.takes_unraisable(_report(ValueError('not ours')))
    assert not stop.interrupts


def test_a_stop_signal_reported_as_ignored_in_a_race_is_taken_silently():
    """What Python writes of a stop signal pending as it became SIG_IGN; nothing else."""
    stop = StopRequest()

    assert stop.takes_unraisable(_report(OSError('Signal 2 ignored due to race condition')))
    assert stop.takes_unraisable(_report(OSError('Signal 15 ignored due to race condition')))
    assert not stop.interrupts
    assert not stop.takes_unraisable(_report(OSError('Signal 10 ignored due to race condition')))
    assert not stop.takes_unraisable(_report(OSError('No space left on device')))
