"""
Bag player node: replay the std_msgs/Float64 topics of a bag.

Publishes each topic under its recorded name made relative, so a namespace and
remapping apply, with the loop's publisher QoS and the recorded timing scaled by
``rate``; ``publish_clock`` publishes the bag time on ``/clock``. Exit status 0
at the end or on SIGINT/SIGTERM, 1 with one error line when the bag cannot be
read or the parameters are refused.
"""

import sys
import threading
import time

from hvi_ros.bags import bag_topics, BagError, FLOAT64_TYPE, read_float64_topics
from hvi_ros.bags.writer import serialize_float64
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import ParameterError, ParamSpec
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS
from hvi_ros.ros.shutdown import STOP
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import CLOCK_TOPIC
from hvi_ros.ros.usage import FLOAT64, TopicSpec
import numpy as np
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

__all__ = ['BagPlayer', 'NODE_NAME', 'PARAMETERS', 'Playlist', 'TOPICS', 'load_playlist', 'main']

NODE_NAME = 'bag_player'

PARAMETERS = (
    ParamSpec('topics', (), 'Topics of the bag to play; empty = every Float64 topic [-]',
              read_only=True),
    ParamSpec('bag_path', '', 'Bag to play: rosbag2 directory, .mcap, .db3 or ROS 1 .bag [-]',
              read_only=True),
    ParamSpec('rate', 1.0, 'Playback speed as a multiple of the recorded one, > 0 [-]',
              low=0.0),
    ParamSpec('loop', False, 'Play again from the start after the end [-]'),
    ParamSpec('publish_clock', False, 'Publish the bag time on /clock [-]', read_only=True),
    ParamSpec('clock_rate_hz', 0.0, 'Rate of /clock in wall time; 0 = one clock per new '
              'message time stamp, just before the message [Hz]', low=0.0, read_only=True),
    ParamSpec('wait_for_subscribers', 0, 'Start once the played topics have this many '
              'matched subscriptions in all (/clock not counted), e.g. 1 = once anything '
              'listens; 0 = start at once [-]', low=0, read_only=True),
    ParamSpec('play_drive_voltage', False, 'Play a topic that resolves to a drive_voltage; '
              'false refuses it, as a second publisher of a live drive (docs/safety.md) [-]',
              read_only=True),
    ParamSpec('start_delay_s', 0.0, 'Wait this long before the first message, after the '
              'subscribers if waited for, as ros2 bag play --delay [s]', low=0.0,
              read_only=True),
)
"""Parameters of the node."""

TOPICS = (
    TopicSpec('publishes', 'each played topic', FLOAT64,
              'The recorded messages, under their recorded names made relative [unit of '
              'the topic]'),
    TopicSpec('publishes', CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock',
              'With publish_clock: the time of the bag [s]'),
)
"""Topics of the node, for its help text."""

_NS_PER_S = 1_000_000_000
_DRIVE_TOPIC = 'drive_voltage'
_PAYLOAD_SIZE = 12
_WAIT_POLL_S = 0.01
_ACK_TIMEOUT = Duration(seconds=5)


class Playlist:
    """
    The messages of a bag in the order of their time stamps.

    Parameters
    ----------
    topics : list of str
        Bag topic names, by index.
    t_ns : numpy.ndarray
        Time stamps, sorted [ns].
    topic_index : numpy.ndarray
        Index into ``topics`` of each message.
    payloads : bytes
        The messages' CDR payloads, 12 bytes each, in time order.

    """

    def __init__(self, topics, t_ns, topic_index, payloads):
        self.topics = topics
        self.t_ns = t_ns
        self.topic_index = topic_index
        self.payloads = payloads

    def __len__(self):
        """Return the number of messages."""
        return int(self.t_ns.size)

    def payload(self, index):
        """Return the CDR payload of the message at position ``index`` in time order."""
        return self.payloads[_PAYLOAD_SIZE * index:_PAYLOAD_SIZE * (index + 1)]

    @property
    def duration_ns(self):
        """Time from the first to the last message [ns]."""
        return int(self.t_ns[-1] - self.t_ns[0])


def load_playlist(path, topics=()):
    """
    Read the Float64 topics of a bag into one time-ordered playlist.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory or storage file.
    topics : sequence of str, optional
        Topics to play; empty = every Float64 topic of the bag.

    Returns
    -------
    Playlist
        The messages; equal time stamps keep the order of ``topics``.

    Raises
    ------
    hvi_ros.bags.BagError
        If the bag cannot be read, a topic is missing or not Float64, or nothing is left.

    """
    if not topics:
        topics = sorted(name for name, kind in bag_topics(path).items()
                        if kind == FLOAT64_TYPE)
        if not topics:
            raise BagError(f'bag {path} has no {FLOAT64_TYPE} topic')
    series = read_float64_topics(path, topics)
    names = list(dict.fromkeys(item.topic for item in series.values()))
    chosen = {item.topic: item for item in series.values()}
    t_ns = np.concatenate([chosen[name].t_ns for name in names])
    index = np.concatenate([np.full(len(chosen[name]), k) for k, name in enumerate(names)])
    values = np.concatenate([chosen[name].values for name in names])
    order = np.argsort(t_ns, kind='stable')
    return Playlist(names, t_ns[order], index[order], serialize_float64(values[order]))


class BagPlayer(ParameterNode):
    """
    The bag player; ``exit_code`` is 1 if playback failed.

    A bag that cannot be read is refused as the parameters are, with a ``ParameterError``.
    """

    def __init__(self):
        super().__init__(NODE_NAME, PARAMETERS, _check)
        values = self._node_parameters.values
        if not values['bag_path']:
            raise ParameterError('bag_path is empty: give the bag to play',
                                 self.get_logger().name)
        try:
            self._playlist = load_playlist(values['bag_path'], list(values['topics']))
        except BagError as error:
            raise ParameterError(error, self.get_logger().name) from None
        resolved = [self.resolve_topic_name(name.lstrip('/')) for name in self._playlist.topics]
        drives = [name for name in resolved if name.rsplit('/', 1)[-1] == _DRIVE_TOPIC]
        if drives and not values['play_drive_voltage']:
            raise ParameterError(
                f'refusing to play {", ".join(drives)}: a second publisher of a drive; leave '
                'it out with topics, remap it (-r drive_voltage:=played_drive_voltage) or set '
                'play_drive_voltage', self.get_logger().name)
        self._topic_publishers = [
            self.create_publisher(Float64, name.lstrip('/'), LOOP_PUBLISHER_QOS)
            for name in self._playlist.topics]
        self._clock_publisher = None
        if values['publish_clock']:
            self._clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC,
                                                          LOOP_PUBLISHER_QOS)
        rate_hz = values['clock_rate_hz']
        self._tick_ns = round(_NS_PER_S / rate_hz) if values['publish_clock'] and rate_hz else 0
        self._clock_per_message = values['publish_clock'] and not rate_hz
        self._clock_message = Clock()
        self._lock = threading.Lock()
        self._rate = values['rate']
        self._anchor = (0, 0)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='playback', daemon=True)
        self._thread.start()

    def _apply(self, values, changed):
        if 'rate' in changed:
            with self._lock:
                now = time.monotonic_ns()
                self._anchor = (self._bag_time(now), now)
                self._rate = values['rate']

    def _bag_time(self, wall_ns):
        """Return the bag time at a wall time (monotonic) [ns]; hold the lock."""
        bag_ns, anchor_ns = self._anchor
        return bag_ns + round((wall_ns - anchor_ns) * self._rate)

    def _wall_time(self, bag_ns):
        """Return the wall time (monotonic) at which a bag time is due [ns]; hold the lock."""
        anchor_bag, anchor_ns = self._anchor
        return anchor_ns + round((bag_ns - anchor_bag) / self._rate)

    def _run(self):
        try:
            if self._wait_for_subscribers():
                self._play()
        except Exception as error:  # The thread's last word: the process ends with it.
            self.get_logger().error(f'playback failed: {error}')
            self.exit_code = 1
        STOP.request(f'{self.get_name()} is done')

    def _all_publishers(self):
        clock = [] if self._clock_publisher is None else [self._clock_publisher]
        return self._topic_publishers + clock

    def _wait_for_subscribers(self):
        count = self._node_parameters.values['wait_for_subscribers']
        publishers = self._topic_publishers
        if count:
            self.get_logger().info(f'waiting for {count} subscription(s) in all on ' + ', '.join(
                publisher.topic_name for publisher in publishers))
        while count and sum(publisher.get_subscription_count()
                            for publisher in publishers) < count:
            if self._stop.wait(_WAIT_POLL_S):
                return False
        return not self._stop.wait(self._node_parameters.values['start_delay_s'])

    def _play(self):
        playlist = self._playlist
        self.get_logger().info(
            f'playing {len(playlist)} messages of {", ".join(playlist.topics)} over '
            f'{playlist.duration_ns / _NS_PER_S:.3f} s at rate {self._rate:g}')
        started = time.monotonic()
        passes = 0
        while not self._stop.is_set():
            self._play_once()
            passes += 1
            if self._stop.is_set() or not self._node_parameters.values['loop']:
                break
        if self._stop.is_set():
            return
        for publisher in self._all_publishers():
            publisher.wait_for_all_acked(_ACK_TIMEOUT)
        self.get_logger().info(f'played {passes} pass(es) of {len(playlist)} messages in '
                               f'{time.monotonic() - started:.3f} s')

    def _play_once(self):
        t_ns = self._playlist.t_ns
        count = t_ns.size
        with self._lock:
            self._anchor = (int(t_ns[0]), time.monotonic_ns())
            next_tick = self._anchor[1]
        last_clock = None
        position = 0
        while position < count and not self._stop.is_set():
            now = time.monotonic_ns()
            ticks = []
            with self._lock:
                due = int(np.searchsorted(t_ns, self._bag_time(now), side='right'))
                while self._tick_ns and next_tick <= now:
                    ticks.append(self._bag_time(next_tick))
                    next_tick += self._tick_ns
                wake = self._wall_time(int(t_ns[due])) if due < count else now
                if self._tick_ns:
                    wake = min(wake, next_tick)
            last_clock = self._publish(position, due, ticks, last_clock)
            position = due
            delay = wake - time.monotonic_ns()
            if delay > 0:
                self._stop.wait(delay / _NS_PER_S)

    def _publish(self, start, stop, ticks, last_clock):
        """Publish messages ``start:stop`` and clock ticks in bag-time order."""
        playlist = self._playlist
        pending = iter(ticks)
        tick = next(pending, None)
        for index in range(start, stop):
            stamp = int(playlist.t_ns[index])
            while tick is not None and tick <= stamp:
                self._publish_clock(tick)
                tick = next(pending, None)
            if self._clock_per_message and stamp != last_clock:
                self._publish_clock(stamp)
                last_clock = stamp
            self._topic_publishers[playlist.topic_index[index]].publish(playlist.payload(index))
        while tick is not None:
            self._publish_clock(tick)
            tick = next(pending, None)
        return last_clock

    def _publish_clock(self, bag_ns):
        stamp = self._clock_message.clock
        stamp.sec, stamp.nanosec = divmod(max(bag_ns, 0), _NS_PER_S)
        self._clock_publisher.publish(self._clock_message)

    def destroy_node(self):
        """Stop the playback thread, then destroy the node."""
        self._stop.set()
        self._thread.join()
        super().destroy_node()


def _check(values):
    if not values['rate'] > 0.0:
        raise ValueError(f'rate must be > 0, got {values["rate"]!r}')
    return values


main = node_main(BagPlayer, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
