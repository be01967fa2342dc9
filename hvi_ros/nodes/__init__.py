"""
rclpy nodes of hvi_ros: thin wrappers around the step objects of the core.

The simulated loop is ``plant_simulator``, ``displacement_sensor``,
``reference_generator``, ``feedforward_compensator`` and
``hybrid_controller``; the identification and bag nodes work on its topics.
Each node module is one executable, with a ``main(args=None)`` (made by
:func:`hvi_ros.ros.spin.node_main`, except ``one_process``'s) that
:mod:`hvi_ros.nodes.entry_points` calls as its console script. What the
nodes share lives in :mod:`hvi_ros.ros`.
"""
