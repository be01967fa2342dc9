"""
Bag recorder node: record std_msgs/Float64 topics to a rosbag2 bag.

Subscriptions are raw and drained in batches by a timer, not by the executor,
so a message costs about 10 us. Stamps are receive times, or with
``use_sim_time`` the latest ``/clock`` published before the message (its
publication time when /clock has no publisher: a real-time loop). A killed
recorder keeps what it flushed, without ``metadata.yaml``. Exit status 0
after a clean stop (SIGINT, SIGTERM, ``stop_after_messages``), 1 with one
error line when the parameters are refused or the bag cannot be written.
"""

from functools import partial
import sys
import time

from hvi_ros.bags import BagError, Float64BagWriter
from hvi_ros.bags.reader import decode_float64
from hvi_ros.bags.recording import ClockHistory, default_output, TopicBuffer, write_ready
from hvi_ros.bags.writer import offered_qos, STORAGES
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import ParameterError, ParamSpec
from hvi_ros.ros.qos import observer_qos
from hvi_ros.ros.shutdown import STOP
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import CLOCK_TOPIC, steady_clock
from hvi_ros.ros.usage import FLOAT64, TopicSpec
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy,
)
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

__all__ = [
    'DEFAULT_TOPICS', 'NODE_NAME', 'PARAMETERS', 'QOS_CHOICES', 'RECORD_DEPTH', 'TOPICS',
    'BagRecorder', 'main',
]

NODE_NAME = 'bag_recorder'

DEFAULT_TOPICS = ('displacement_setpoint', 'feedforward_voltage', 'drive_voltage',
                  'displacement', 'measured_displacement')
"""The topics of the loop, recorded by default."""

RECORD_DEPTH = 10000
"""History depth of the subscriptions, far deeper than the loop's: taken in batches [messages]."""

# The subscriptions' reliability and durability by qos choice; the parameter's
# description says what each matches.
_RELIABILITY_AND_DURABILITY = {
    'loop': (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    'reliable': (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
    'best_effort': (qos_profile_sensor_data.reliability, qos_profile_sensor_data.durability),
}

QOS_CHOICES = tuple(_RELIABILITY_AND_DURABILITY)
"""Accepted values of the ``qos`` parameter."""

PARAMETERS = (
    ParamSpec('topics', DEFAULT_TOPICS, 'Float64 topics to record; relative names resolve in '
              'the node namespace [-]', read_only=True),
    ParamSpec('output', '', 'Bag directory to create, must not exist; empty = '
              'hvi_bag_<date>-<time> in the working directory [-]', read_only=True),
    ParamSpec('storage', 'mcap', 'Storage format of the bag [-]', read_only=True,
              choices=tuple(STORAGES)),
    ParamSpec('qos', 'loop', 'Subscriptions: loop = reliable, subscribed once the topic has '
              'a publisher, transient local if every publisher is (lockstep: receives what '
              'they published before it matched), else volatile (real time); reliable = '
              'reliable, volatile (any reliable publisher); best_effort = matches any '
              'publisher, may drop messages [-]', read_only=True, choices=QOS_CHOICES),
    ParamSpec('stop_after_messages', 0, 'Stop by itself after recording this many messages '
              'of stop_topic; 0 = never [-]', low=0, read_only=True),
    ParamSpec('stop_topic', '', 'Topic counted by stop_after_messages, one of topics; '
              'empty = the first of topics [-]', read_only=True),
    ParamSpec('subscribe_last', '', 'One of topics to subscribe only once every other '
              'recorded topic (and /clock with use_sim_time) has a publisher, e.g. '
              'displacement: a lockstep plant that waits for its displacement subscribers '
              'then starts when the recorder hears the whole loop; empty = all at once [-]',
              read_only=True),
    ParamSpec('flush_period_s', 0.5, 'Period of writing received messages to the bag and '
              'flushing it to disk; what a killed recorder can lose [s]', low=0.001,
              read_only=True),
)
"""Parameters of the node."""

TOPICS = (
    TopicSpec('subscribes', 'each of topics', FLOAT64,
              'Recorded, with the QoS of the qos parameter, 10000 deep [unit of the topic]'),
    TopicSpec('subscribes', CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock',
              'With use_sim_time: the simulated time that stamps the messages [s]'),
)
"""Topics of the node, for its help text."""

_NS_PER_S = 1_000_000_000
_DRAIN_PERIOD_S = 0.05
# Longest wait at a stop for the publishers to go, a parking ramp included [s].
_LINGER_S = 2.0


class _TakenByTheNode(CallbackGroup):
    """
    A callback group whose entities the executor never waits on nor runs.

    rclpy 7.1.6's executors skip an entity whose group cannot execute, so its
    messages stay queued for :meth:`BagRecorder._drain`.
    """

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


def _never_called(message):
    """Stand for the callback of a subscription that the node drains itself."""


def _values(payloads):
    """Decode Float64 payloads in bulk; odd layouts go through rclpy."""
    values, fallback = decode_float64(payloads)
    for index in np.flatnonzero(fallback):
        values[index] = deserialize_message(payloads[index], Float64).data
    return values


def _rcl_reason(error):
    """Return an rcl error message without its source location."""
    return str(error).split(', at ')[0]


class BagRecorder(ParameterNode):
    """
    The bag recorder; ``exit_code`` is 1 if the bag could not be written completely.

    A bag that cannot be created is refused as the parameters are, with a ``ParameterError``.
    """

    def __init__(self, **kwargs):
        # Every parameter is read-only: nothing changes while recording.
        super().__init__(NODE_NAME, PARAMETERS, dict, **kwargs)
        self.finished = False
        self._bag = None
        values = self._node_parameters.values
        topics = values['topics']
        if not topics:
            raise ParameterError('topics is empty: give at least one topic to record',
                                 self.get_logger().name)
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._stamp_key = 'source_timestamp' if self._sim_time else 'received_timestamp'
        try:
            names = list(dict.fromkeys(self.resolve_topic_name(topic) for topic in topics))
            stop_topic = self.resolve_topic_name(values['stop_topic'] or topics[0])
            last_topic = (self.resolve_topic_name(values['subscribe_last'])
                          if values['subscribe_last'] else None)
        except RuntimeError as error:
            raise ParameterError(f'invalid topic name: {_rcl_reason(error)}',
                                 self.get_logger().name) from None
        for name, used in (('stop_topic', stop_topic if values['stop_after_messages'] else None),
                           ('subscribe_last', last_topic)):
            if used is not None and used not in names:
                raise ParameterError(f'{name} {used} is not one of the recorded topics '
                                     f'{", ".join(names)}', self.get_logger().name)
        self._streams = [
            TopicBuffer(name, values['stop_after_messages'] if name == stop_topic else 0)
            for name in names]
        self._subscriptions_by_topic = {}
        self._unpublished = []  # qos loop: streams waiting for a publisher to adapt to
        self._qos_recorded = set()
        self._lost = {}
        output = values['output'] or default_output()
        try:
            self._bag = Float64BagWriter(output, names, values['storage'])
        except (BagError, OSError, ValueError) as error:
            raise ParameterError(f'cannot create bag {output}: {error}',
                                 self.get_logger().name) from None
        reliability, durability = _RELIABILITY_AND_DURABILITY[values['qos']]
        self._qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
                               reliability=reliability, durability=durability)
        self._drained = _TakenByTheNode()
        self._held = None
        for stream in self._streams:
            if stream.topic == last_topic:
                self._held = stream
            else:
                self._subscribe(stream)
        self._clock_history = ClockHistory() if self._sim_time else None
        self._chosen = False
        self._clock_subscription = None
        if self._sim_time:
            self._stop_following_clock()
            self._clock_subscription = self.create_subscription(
                Clock, CLOCK_TOPIC, _never_called, self._qos, callback_group=self._drained)
        self.add_on_set_parameters_callback(self._keep_time_mode)
        self._started = time.monotonic()
        self.create_timer(_DRAIN_PERIOD_S, self._drain, clock=steady_clock())
        self.create_timer(values['flush_period_s'], self._flush, clock=steady_clock())
        self.get_logger().info(
            f'recording {", ".join(names)} to {output} ({values["storage"]}, '
            f'{"simulated time" if self._sim_time else "ROS time"} stamps)')

    def _now_ns(self):
        return self.get_clock().now().nanoseconds

    def _stop_following_clock(self):
        """Drop rclpy's /clock subscription: it wakes the executor for every clock message."""
        clock_topic = self.resolve_topic_name(CLOCK_TOPIC)
        for subscription in list(self.subscriptions):
            if subscription.topic_name == clock_topic:
                self.destroy_subscription(subscription)

    def _keep_time_mode(self, parameters):
        for parameter in parameters:
            if parameter.name == 'use_sim_time' and parameter.value != self._sim_time:
                return SetParametersResult(
                    successful=False, reason='the recorder chooses its time stamps at start: '
                    'restart it to change use_sim_time')
        return SetParametersResult(successful=True)

    def _subscribe(self, stream):
        qos = self._qos
        if self._node_parameters.values['qos'] == 'loop':
            qos = observer_qos(self, stream.topic, self._qos)
            if qos is None:
                self._unpublished.append(stream)
                return
        self._subscriptions_by_topic[stream.topic] = self.create_subscription(
            Float64, stream.topic, _never_called, qos, callback_group=self._drained,
            raw=True, event_callbacks=SubscriptionEventCallbacks(
                message_lost=partial(self._on_lost, stream.topic)))

    def _on_lost(self, topic, info):
        """Count messages that DDS dropped before the recorder took them (a gap in the bag)."""
        if topic not in self._lost:
            self.get_logger().warning(
                f'{topic}: {info.total_count_change} message(s) lost on the way (the '
                'publishers sent them faster than this process received them): the bag has a '
                'gap; the count is in the final summary')
        self._lost[topic] = info.total_count

    def _subscribe_held(self):
        subscriptions = list(self._subscriptions_by_topic.values()) + (
            [self._clock_subscription] if self._clock_subscription is not None else [])
        if not self._unpublished and all(subscription.get_publisher_count()
                                         for subscription in subscriptions):
            self.get_logger().info(f'every other topic has a publisher: subscribing '
                                   f'{self._held.topic}')
            self._subscribe(self._held)
            self._held = None

    def _drain(self):
        """Take every queued message; the clock last, so that it covers the messages."""
        waiting, self._unpublished = self._unpublished, []
        for stream in waiting:
            self._subscribe(stream)
        if self._held is not None:
            self._subscribe_held()
        key = self._stamp_key
        for stream in self._streams:
            subscription = self._subscriptions_by_topic.get(stream.topic)
            if subscription is None:
                continue
            if self._bag is not None and stream.topic not in self._qos_recorded:
                self._record_offered_qos(stream.topic, now=False)
            # rclpy internals (checked with rclpy 7.1.6): the C subscription
            # handle's take_message(type, raw) returns (message or CDR bytes,
            # message info dict with 'source_timestamp' and
            # 'received_timestamp' in ns) or None when the queue is empty.
            handle = subscription.handle
            with handle:
                while not stream.full:
                    taken = handle.take_message(Float64, True)
                    if taken is None:
                        break
                    payload, info = taken
                    if self._clock_history is not None and not self._chosen:
                        self._choose_stamps()
                    stream.add(payload, info[key] or self._now_ns())
        if self._clock_subscription is not None:
            handle = self._clock_subscription.handle
            with handle:
                while True:
                    taken = handle.take_message(Clock, False)
                    if taken is None:
                        break
                    message, info = taken
                    self._clock_history.add(
                        info['source_timestamp'],
                        message.clock.sec * _NS_PER_S + message.clock.nanosec)
        if not self.finished and any(stream.full for stream in self._streams):
            stream = next(stream for stream in self._streams if stream.full)
            self.get_logger().info(f'{stream.received} messages of {stream.topic}: stopping')
            self._finish()

    def _choose_stamps(self):
        """At the first message: simulated time if /clock has a publisher, else the system's."""
        self._chosen = True
        if (self._clock_subscription.get_publisher_count()
                or self._clock_history.latest_published_ns is not None):
            return
        self.destroy_subscription(self._clock_subscription)
        self._clock_subscription = self._clock_history = None
        self.get_logger().info('no /clock publisher: stamping with the system clock at '
                               'publication (a real-time loop)')

    def _flush(self):
        self._drain()
        try:
            self._write_pending(final=False)
            self._bag.flush()
        except (BagError, OSError, ValueError) as error:
            self._fail(error)

    def _fail(self, error):
        self.get_logger().error(f'cannot write bag {self._bag.path}: {error}')
        self.exit_code = 1
        self._finish()

    def _finish(self):
        self.finished = True
        STOP.request(f'{self.get_name()} is done')

    def _record_offered_qos(self, topic, now=True):
        """
        Record the QoS profiles of the topic's publishers, once the graph knows one.

        The graph learns of a publisher a little after the subscription matches it;
        with ``now`` the profiles known are recorded, even none.
        """
        profiles = [offered_qos(info.qos_profile)
                    for info in self.get_publishers_info_by_topic(topic)]
        if profiles or now:
            self._bag.set_offered_qos(topic, profiles)
            self._qos_recorded.add(topic)
            self.get_logger().info(f'{topic}: offered QoS of {len(profiles)} publisher(s)')

    def _write_pending(self, final):
        for stream in self._streams:
            if stream.topic not in self._qos_recorded and (stream.times or final):
                self._record_offered_qos(stream.topic)
        write_ready(self._bag, self._streams, _values, self._clock_history, final)

    def close(self):
        """Take what is still queued, write it and close the bag; closing twice is harmless."""
        if self._bag is None:
            return
        try:
            self._drain()
            self._write_pending(final=True)
            self._bag.close()
        except (BagError, OSError, ValueError) as error:
            self._fail(error)
        else:
            self._log_summary()
        self._bag = None

    def at_stop(self):
        """After a stop from outside, record until no topic has a publisher: the parked drives."""
        deadline = time.monotonic() + _LINGER_S
        while (not self.finished and self._bag is not None and time.monotonic() < deadline
               and any(subscription.get_publisher_count()
                       for subscription in self._subscriptions_by_topic.values())):
            self._drain()
            time.sleep(0.01)

    def destroy_node(self):
        """Close the bag, then destroy the node."""
        self.close()
        super().destroy_node()

    def _log_summary(self):
        elapsed = time.monotonic() - self._started
        total = sum(stream.written for stream in self._streams)
        counts = ', '.join(f'{stream.topic}: {stream.written}' for stream in self._streams)
        self.get_logger().info(
            f'wrote {total} messages in {elapsed:.1f} s ({counts}) and closed the bag')
        if self._lost:
            lost = ', '.join(f'{topic}: {count}' for topic, count in sorted(self._lost.items()))
            self.get_logger().warning(f'messages lost before they reached the recorder: {lost}')


# The single-threaded executor: the EventsExecutor ignores callback
# groups and would dispatch the drained subscriptions.
main = node_main(BagRecorder, NODE_NAME, __doc__, PARAMETERS, TOPICS,
                 executor_factory=SingleThreadedExecutor)


if __name__ == '__main__':
    sys.exit(main())
