"""ROS-free core of hvi_ros (no rclpy, no rosbags): models, compensators, control; SI units."""
