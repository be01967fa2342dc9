"""
Hysteresis linearization of a piezoelectric hybrid vibration isolator.

``hvi_ros.core`` holds the ROS-free mathematics; ``hvi_ros.nodes`` the rclpy
nodes that wrap it; ``hvi_ros.bags`` the rosbag2 input and output.
"""

__version__ = '0.1.0'
