"""
rclpy nodes of hvi_ros: thin wrappers around the step objects of the core.

``plant_simulator``, ``displacement_sensor``, ``reference_generator``,
``feedforward_compensator`` and ``hybrid_controller`` form the simulated
loop; each module has a ``main(args=None)`` console entry point.
"""
