"""The stop request: the first reason is kept; a request from another thread is seen."""

import threading

from hvi_ros.ros.shutdown import StopRequest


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
