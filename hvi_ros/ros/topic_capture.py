"""
Capture Float64 topics in a test or benchmark process, and spin until a condition holds.

:class:`TopicRecorder` is a node that stores every value of some
std_msgs/Float64 topics, subscribed with the observer QoS
(:data:`hvi_ros.ros.qos.OBSERVER_QOS`) so that it misses nothing however far
it falls behind a fast lockstep run; :func:`spin_until` spins an executor
until a condition holds or a timeout passes.
"""

import time

from hvi_ros.ros.qos import OBSERVER_QOS
from rclpy.node import Node
from std_msgs.msg import Float64

__all__ = ['TopicRecorder', 'spin_until']


def spin_until(executor, condition, timeout):
    """
    Spin an executor until a condition holds or time runs out.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Executor of the nodes to spin.
    condition : callable
        Returns True when done.
    timeout : float
        Longest wait [s].

    Returns
    -------
    bool
        Whether the condition holds.

    """
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.02)
    return True


class TopicRecorder(Node):
    """
    A node that keeps every value received on some Float64 topics.

    Parameters
    ----------
    name : str, optional
        Node name.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ...).

    Attributes
    ----------
    values : dict
        List of received values by topic name as given to :meth:`record`.

    """

    def __init__(self, name='hvi_topic_recorder', **kwargs):
        super().__init__(name, **kwargs)
        self.values = {}
        self._subscriptions_by_topic = {}

    def record(self, topic):
        """
        Start recording a topic.

        Parameters
        ----------
        topic : str
            Topic name, relative to the recorder's namespace or absolute.

        Returns
        -------
        list
            The list that receives the values.

        """
        values = self.values.setdefault(topic, [])
        self._subscriptions_by_topic[topic] = self.create_subscription(
            Float64, topic, lambda msg: values.append(msg.data), OBSERVER_QOS)
        return values

    def publisher_count(self, topic):
        """
        Return how many publishers a recorded topic's subscription has matched.

        Parameters
        ----------
        topic : str
            A topic given to :meth:`record`.

        Returns
        -------
        int
            Matched publishers.

        """
        return self._subscriptions_by_topic[topic].get_publisher_count()
