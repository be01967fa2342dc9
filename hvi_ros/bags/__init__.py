"""
rosbag2 input and output of Float64 topics, through rosbags (never rclpy).

``read_float64_topics`` reads topics into numpy arrays and
``Float64BagWriter`` writes bags that ``ros2 bag`` plays.
:mod:`hvi_ros.bags.identify_bag` identifies the Bouc-Wen parameters from a
recorded drive (shared by ``hvi-identify`` and the identification node); it
is not imported here, so that the recorder and the player start without
loading the numerics.
"""

from hvi_ros.bags.reader import (
    bag_topics, BagError, FLOAT64_TYPE, read_float64_topics, resolve_topic, TopicSeries,
)
from hvi_ros.bags.writer import Float64BagWriter, serialize_float64

__all__ = [
    'BagError', 'FLOAT64_TYPE', 'Float64BagWriter', 'TopicSeries', 'bag_topics',
    'read_float64_topics', 'resolve_topic', 'serialize_float64',
]
