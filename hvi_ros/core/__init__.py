"""
ROS-free core of hvi_ros: models, compensators, control, identification.

Nothing in this package imports rclpy or rosbags. All quantities are SI:
metres, volts, seconds.
"""
