"""
ROS support shared by the nodes of hvi_ros: everything rclpy that is not a node.

:mod:`~hvi_ros.ros.parameters` (declared, checked and live-updated
parameters), :mod:`~hvi_ros.ros.qos` (QoS profiles),
:mod:`~hvi_ros.ros.timing` (lockstep and real time),
:mod:`~hvi_ros.ros.executors` (the executor a process spins on),
:mod:`~hvi_ros.ros.spin` (start-up and shutdown),
:mod:`~hvi_ros.ros.health` (``/diagnostics``),
:mod:`~hvi_ros.ros.input_guard` (checks of inputs),
:mod:`~hvi_ros.ros.sample_loop` (the real-time sample clock),
:mod:`~hvi_ros.ros.scheduling` (CPU affinity and SCHED_FIFO),
:mod:`~hvi_ros.ros.config_file` (the
generated params file), :mod:`~hvi_ros.ros.graph_processes` (nodes as child
processes) and :mod:`~hvi_ros.ros.topic_capture` (a node that keeps the values
of Float64 topics).
"""
