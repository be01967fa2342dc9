"""
The bag recorder as an rclpy node: its own bookkeeping leaves rclpy's clock alone.

Without a /clock publisher, a recorder for simulated time stamps with publication times.
"""

import time

from hvi_ros.bags import read_float64_topics
from hvi_ros.nodes.bag_recorder import BagRecorder
import numpy as np
from rclpy.clock import Clock
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_test_env import module_domain_id
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)


def test_a_recorder_in_simulated_time_keeps_its_node_clock_and_takes_parameters(
        make_node, tmp_path):
    node = make_node(BagRecorder, use_sim_time=True, topics=['a'],
                     output=str(tmp_path / 'bag'))
    assert isinstance(node.get_clock(), Clock)
    node.get_clock().now()
    (result,) = node.set_parameters([Parameter('use_sim_time', value=True)])
    assert result.successful


def test_without_a_clock_a_simulated_time_recorder_stamps_publication_times_of_every_topic(
        make_node, context, tmp_path):
    """No /clock publisher at the first message: publication stamps, subscribe_last subscribed."""
    bag = tmp_path / 'bag'
    node = make_node(BagRecorder, use_sim_time=True, topics=['a', 'b'], subscribe_last='b',
                     output=str(bag))
    peer = Node('publisher', context=context)
    try:
        publishers = {topic: peer.create_publisher(Float64, topic, QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL)) for topic in ('a', 'b')}
        before = time.time_ns()
        deadline = time.monotonic() + 30.0
        sent = 0
        while node._subscriptions_by_topic.get('/b') is None or sent < 20:
            assert time.monotonic() < deadline, 'the held topic was never subscribed'
            for publisher in publishers.values():
                publisher.publish(Float64(data=float(sent)))
            sent += 1
            node._drain()
            time.sleep(0.01)
        time.sleep(0.2)
        node.close()
    finally:
        peer.destroy_node()
    recorded = read_float64_topics(bag, ['a', 'b'])
    for series in recorded.values():
        assert series.values.size > 0, series.topic
        assert before <= series.t_ns[0] and np.all(np.diff(series.t_ns) >= 0), series.topic
