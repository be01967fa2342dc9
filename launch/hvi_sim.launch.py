"""
Launch the simulated hvi_ros loop: plant, sensor, reference, feedforward, controller.

It takes two launch arguments:

* ``params_file``: parameter file for every node; defaults to the package's
  ``config/hvi_sim.yaml`` (the built-in defaults: lockstep, the paper's test
  on the calibrated plant, inverse feedforward, hybrid control). Its keys
  are ``/**/<node>``, so they match in any namespace.
* ``namespace``: namespace of the whole graph; empty by default.

In lockstep the plant simulator publishes the simulated time. Every node's
``/clock`` is remapped to the relative name ``clock``, which stays ``/clock``
without a namespace and becomes ``<namespace>/clock`` with one, so that two
graphs in one ROS domain (``namespace:=a`` and ``namespace:=b``) do not mix
their clocks. A tool that should follow the simulated time of a namespaced
graph needs the same remapping (``-r /clock:=<namespace>/clock``).

Example: ``ros2 launch hvi_ros hvi_sim.launch.py namespace:=a``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

NODES = ('plant_simulator', 'displacement_sensor', 'reference_generator',
         'feedforward_compensator', 'hybrid_controller')


def generate_launch_description():
    """
    Return the launch description of the simulated loop.

    Returns
    -------
    launch.LaunchDescription
        The two arguments and the five nodes.

    """
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    arguments = [
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution(
                [FindPackageShare('hvi_ros'), 'config', 'hvi_sim.yaml']),
            description='Parameter file for every node of the loop'),
        DeclareLaunchArgument(
            'namespace', default_value='',
            description='Namespace of the graph; the lockstep clock moves into it'),
    ]
    nodes = [
        Node(package='hvi_ros', executable=name, name=name, namespace=namespace,
             parameters=[params_file], remappings=[('/clock', 'clock')], output='screen',
             emulate_tty=True)
        for name in NODES
    ]
    return LaunchDescription(arguments + nodes)
