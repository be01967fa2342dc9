"""
rclpy nodes of hvi_ros: thin wrappers around the step objects of the core.

The simulated loop is ``plant_simulator``, ``displacement_sensor``,
``reference_generator``, ``feedforward_compensator`` and
``hybrid_controller``; the identification and bag nodes work on its topics.
Each node module has a ``main(args=None)`` console entry point. The shared
machinery lives in :mod:`~hvi_ros.nodes.parameters` (declared, checked and
live-updated parameters), :mod:`~hvi_ros.nodes.qos` (QoS profiles),
:mod:`~hvi_ros.nodes.timing` (lockstep and real time),
:mod:`~hvi_ros.nodes.spin` (start-up and shutdown) and
:mod:`~hvi_ros.nodes.harness` (the graph as processes, for tests and
benchmarks).
"""
