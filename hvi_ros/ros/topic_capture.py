"""
Capture Float64 topics in a test or benchmark process, and spin until a condition holds.

The recorder subscribes with :data:`hvi_ros.ros.qos.OBSERVER_QOS`, so it
misses nothing however far it falls behind a fast lockstep run.
"""

import time

from hvi_ros.ros.qos import OBSERVER_QOS
from rclpy.node import Node
from std_msgs.msg import Float64

__all__ = ['TopicRecorder', 'spin_until']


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

    def record(self, topic):
        """Start recording ``topic``; return the list that receives its values."""
        values = self.values.setdefault(topic, [])
        self._subscriptions_by_topic[topic] = self.create_subscription(
            Float64, topic, lambda msg: values.append(msg.data), OBSERVER_QOS)
        return values

    def publisher_count(self, topic):
        """Return how many publishers the subscription of ``topic`` has matched."""
        return self._subscriptions_by_topic[topic].get_publisher_count()
