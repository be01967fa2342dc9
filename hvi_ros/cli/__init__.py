"""Command-line tools of hvi_ros that work on files, without a ROS graph."""
