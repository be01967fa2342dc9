"""
rosbag2 input and output of Float64 topics, through rosbags (never rclpy).

``read_float64_topics`` reads topics into numpy arrays, ``Float64BagWriter``
writes bags that ``ros2 bag`` plays, and ``identify_bag`` identifies the
Bouc-Wen parameters from a recorded drive (shared by ``hvi-identify`` and
the identification node).
"""

from hvi_ros.bags.identify_bag import BagIdentification, identify_bag
from hvi_ros.bags.reader import (
    bag_topics, BagError, FLOAT64_TYPE, read_float64_topics, resolve_topic, TopicSeries,
)
from hvi_ros.bags.writer import Float64BagWriter, serialize_float64

__all__ = [
    'BagError', 'BagIdentification', 'FLOAT64_TYPE', 'Float64BagWriter', 'TopicSeries',
    'bag_topics', 'identify_bag', 'read_float64_topics', 'resolve_topic', 'serialize_float64',
]
