"""The recorder's ROS-free bookkeeping: pending messages, clock stamps, writing."""

from hvi_ros.bags.recording import CLOCK_MARGIN_NS, ClockHistory, TopicBuffer, write_ready
import numpy as np
import pytest


class _Bag:
    """Keeps what write_ready writes, by topic."""

    def __init__(self):
        self.rows = {}

    def write_many(self, topic, stamps, values):
        self.rows.setdefault(topic, []).extend(zip(np.asarray(stamps).tolist(),
                                                   np.asarray(values).tolist()))


def _decode(payloads):
    return np.array([float(payload) for payload in payloads])


def test_buffer_takes_up_to_a_time_and_keeps_the_rest_in_order():
    buffer = TopicBuffer('/a')
    for time_ns in (5, 1, 9, 3):
        buffer.add(str(time_ns).encode(), time_ns)
    times, payloads = buffer.take(4)
    assert times.tolist() == [1, 3] and payloads == [b'1', b'3']
    assert buffer.times == [5, 9] and buffer.payloads == [b'5', b'9']
    times, payloads = buffer.take()
    assert times.tolist() == [5, 9] and buffer.times == [] and buffer.received == 4


def test_buffer_is_full_at_its_limit_only():
    limited, unlimited = TopicBuffer('/a', limit=2), TopicBuffer('/b')
    for buffer in (limited, unlimited):
        buffer.add(b'1', 1)
        assert not buffer.full
        buffer.add(b'2', 2)
    assert limited.full and not unlimited.full


def test_clock_stamps_each_message_with_the_latest_clock_published_before_it():
    clock = ClockHistory()
    assert clock.latest_published_ns is None
    np.testing.assert_array_equal(clock.stamps([10, 20]), [0, 0])
    for published, value in ((100, 0), (200, 1000), (300, 2000)):
        clock.add(published, value)
    stamps = clock.stamps([50, 100, 150, 299, 300, 10_000])
    np.testing.assert_array_equal(stamps, [0, 0, 0, 1000, 2000, 2000])
    assert clock.latest_published_ns == 300


def test_clock_trim_keeps_what_a_waiting_message_needs():
    clock = ClockHistory()
    step = CLOCK_MARGIN_NS // 4
    for k in range(20):
        clock.add(k * step, k)
    oldest_waiting = 15 * step
    needed = [11 * step, oldest_waiting, 19 * step]
    before = clock.stamps(needed)
    clock.trim(oldest_waiting)
    np.testing.assert_array_equal(clock.stamps(needed), before)
    # Clocks more than the margin before the waiting message are forgotten.
    assert clock.stamps([10 * step])[0] == 0


@pytest.mark.parametrize('final', [False, True])
def test_write_ready_in_simulated_time_holds_messages_after_the_last_clock(final):
    buffers = [TopicBuffer('/a'), TopicBuffer('/b')]
    clock = ClockHistory()
    clock.add(100, 7_000)
    buffers[0].add(b'1.5', 90)
    buffers[0].add(b'2.5', 150)
    buffers[1].add(b'3.5', 120)
    bag = _Bag()
    write_ready(bag, buffers, _decode, clock, final=final)
    if final:
        assert bag.rows == {'/a': [(0, 1.5), (7000, 2.5)], '/b': [(7000, 3.5)]}
        assert buffers[0].written == 2 and buffers[0].times == []
    else:
        assert bag.rows == {'/a': [(0, 1.5)]}
        assert buffers[0].times == [150] and buffers[1].times == [120]


def test_write_ready_without_a_clock_writes_everything_with_its_own_time():
    buffer = TopicBuffer('/a')
    buffer.add(b'1.0', 42)
    bag = _Bag()
    write_ready(bag, [buffer], _decode)
    assert bag.rows == {'/a': [(42, 1.0)]} and buffer.written == 1


def test_write_ready_waits_for_the_first_clock():
    buffer = TopicBuffer('/a')
    buffer.add(b'1.0', 42)
    bag = _Bag()
    write_ready(bag, [buffer], _decode, ClockHistory())
    assert bag.rows == {} and buffer.times == [42]
