"""
The launch arguments of the package's launch files, declared from tables.

Each launch file of ``launch/`` has one argument that names its
configuration file, by default a file of the package's ``config/``
folder, and further arguments with a default, a description and maybe a
list of choices. :func:`declare_arguments` turns the two into the
``DeclareLaunchArgument`` actions.
"""

__all__ = ['declare_arguments']


def declare_arguments(file_argument, arguments):
    """
    Return the declarations of a launch file's arguments.

    Parameters
    ----------
    file_argument : tuple of str
        ``(name, file, description)`` of the argument that names the
        configuration file; its default is ``file`` in the installed
        package's ``config/`` folder.
    arguments : sequence of tuple
        ``(name, default, description)`` or ``(name, default, description,
        choices)`` of each further argument, in order.

    Returns
    -------
    list of launch.actions.DeclareLaunchArgument
        The file argument first, then ``arguments``.

    """
    # Imported here: launch is there where the launch files run, and the
    # rest of the package does without it.
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import PathJoinSubstitution
    from launch_ros.substitutions import FindPackageShare

    name, config_file, description = file_argument
    declared = [DeclareLaunchArgument(
        name, default_value=PathJoinSubstitution([FindPackageShare('hvi_ros'), 'config',
                                                  config_file]),
        description=description)]
    for name, default, description, *choices in arguments:
        declared.append(DeclareLaunchArgument(
            name, default_value=default, description=description,
            **({'choices': list(choices[0])} if choices else {})))
    return declared
