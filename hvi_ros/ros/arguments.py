"""
Options of the node executables, given before ``--ros-args``.

Everything after ``--ros-args`` is rcl's; an option of ours (``--executor``,
``--nodes``) comes before it and is taken off the command line before rcl
sees it.
"""

__all__ = ['ROS_ARGS', 'take_option']

ROS_ARGS = '--ros-args'
"""Start of the arguments that rcl reads."""


def take_option(args, option):
    """
    Split ``OPTION VALUE`` (or ``OPTION=VALUE``) off a command line.

    Only arguments before :data:`ROS_ARGS` are looked at; the first
    occurrence counts.

    Parameters
    ----------
    args : list of str
        The command line, program name first.
    option : str
        The option, e.g. ``'--executor'``.

    Returns
    -------
    value : str or None
        Its value, None if the option is not there.
    rest : list of str
        The command line without the option.

    Raises
    ------
    ValueError
        If the option has no value.

    """
    args = list(args)
    end = args.index(ROS_ARGS) if ROS_ARGS in args else len(args)
    for index in range(1, end):
        argument = args[index]
        if argument == option:
            if index + 1 >= end:
                raise ValueError(f'{option} needs a value')
            value = args[index + 1]
            del args[index:index + 2]
            return value, args
        if argument.startswith(option + '='):
            del args[index]
            return argument.partition('=')[2], args
    return None, args
