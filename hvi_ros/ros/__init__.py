"""ROS support shared by the nodes of hvi_ros: everything rclpy that is not a node."""
