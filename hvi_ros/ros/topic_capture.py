"""
Capture Float64 topics in a test or benchmark process, and spin until a condition holds.

The recorder subscribes with :data:`hvi_ros.ros.qos.OBSERVER_QOS`, so it
misses nothing however far it falls behind a fast lockstep run, and with the durability
the topic's publishers offer (:func:`hvi_ros.ros.qos.observer_qos`), so that it matches
the volatile publishers of real time too.
"""

import time

from hvi_ros.ros.qos import observer_qos
from hvi_ros.ros.timing import steady_clock
from rclpy.node import Node
from std_msgs.msg import Float64

__all__ = ['TopicRecorder', 'spin_until']

_DISCOVERY_POLL_S = 0.01


def spin_until(executor, condition, timeout):
    """
    Spin ``executor`` until ``condition()`` holds or ``timeout`` [s] passes.

    Return whether it holds.
    """
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.02)
    return True


class TopicRecorder(Node):
    """A node ``name`` that keeps the values of some Float64 topics, in :attr:`values`."""

    def __init__(self, name='hvi_topic_recorder', **kwargs):
        super().__init__(name, **kwargs)
        self.values = {}
        self._subscriptions_by_topic = {}
        self._pending = {}
        self.create_timer(_DISCOVERY_POLL_S, self._subscribe_pending, clock=steady_clock())

    def record(self, topic):
        """Start recording ``topic``; return the list that receives its values."""
        values = self.values.setdefault(topic, [])
        self.observe(topic, lambda msg: values.append(msg.data))
        return values

    def observe(self, topic, callback):
        """Call ``callback(msg)`` with every Float64 of ``topic``, once it has a publisher."""
        self._pending[topic] = callback
        self._subscribe_pending()

    def _subscribe_pending(self):
        for topic, callback in list(self._pending.items()):
            qos = observer_qos(self, topic)
            if qos is not None:
                del self._pending[topic]
                self._subscriptions_by_topic[topic] = self.create_subscription(
                    Float64, topic, callback, qos)

    def publisher_count(self, topic):
        """Return how many publishers the subscription of ``topic`` has matched."""
        subscription = self._subscriptions_by_topic.get(topic)
        return 0 if subscription is None else subscription.get_publisher_count()
