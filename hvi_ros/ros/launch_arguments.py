"""
The launch arguments of the package's launch files, declared from tables.

Each launch file of ``launch/`` has one argument that names its
configuration file, by default a file of the package's ``config/``
folder, and further arguments with a default, a description and maybe a
list of choices. :func:`declare_arguments` turns the two into the
``DeclareLaunchArgument`` actions.

Values that a launch file sets on some nodes go to a params file of their
own, after the configuration files (:func:`overrides_text`), under keys
that come later on the command line, so they win. :func:`temporary_params_file`
writes it where the node processes can read it, and :func:`remove_on_shutdown`
removes it when the launch shuts down, so no launch leaves a file behind.
(``launch_ros`` writes a ``Node``'s ``parameters`` dict to a temporary
file of its own that it never removes: the launch files give none.)
"""

import os
import tempfile

from hvi_ros.ros.graph_processes import format_value

__all__ = [
    'declare_arguments', 'overrides_text', 'remove_files', 'remove_on_shutdown',
    'temporary_params_file',
]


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


def overrides_text(sections):
    """
    Return a params file that sets some values on some nodes.

    Parameters
    ----------
    sections : mapping
        ``{node_key: {name: value}}``, e.g. ``{'/**/plant_simulator':
        {'steps': 200}}``; a key with no values gets no section.

    Returns
    -------
    str
        The YAML text, one section per key, in order, each value as ``-p``
        would give it (:func:`hvi_ros.ros.graph_processes.format_value`);
        empty if there is nothing to set.

    """
    return ''.join(
        f'{key}:\n  ros__parameters:\n'
        + ''.join(f'    {name}: {format_value(value)}\n' for name, value in values.items())
        for key, values in sections.items() if values)


def temporary_params_file(text, prefix):
    """
    Write a params file to a new file in the temporary folder.

    Parameters
    ----------
    text : str
        Its content.
    prefix : str
        Start of its name, e.g. ``'hvi_sim_'``.

    Returns
    -------
    str
        Its path; the caller removes it (:func:`remove_on_shutdown`).

    """
    with tempfile.NamedTemporaryFile('w', prefix=prefix, suffix='.yaml',
                                     delete=False) as stream:
        stream.write(text)
    return stream.name


def remove_on_shutdown(paths):
    """
    Return the launch action that removes some files when the launch shuts down.

    Parameters
    ----------
    paths : sequence of str
        The files; one already gone is skipped.

    Returns
    -------
    launch.actions.RegisterEventHandler
        An ``OnShutdown`` handler.

    """
    from launch.actions import RegisterEventHandler
    from launch.event_handlers import OnShutdown

    paths = list(paths)
    return RegisterEventHandler(OnShutdown(
        on_shutdown=lambda event, context: remove_files(paths)))


def remove_files(paths):
    """
    Remove files, skipping those already gone.

    Parameters
    ----------
    paths : sequence of str
        The files.

    """
    for path in paths:
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass
