"""
Several nodes of the loop in one process, on one executor.

rclpy has no component containers; this executable stands for one: the same classes, names,
parameters and topics as their own executables, built in one process and spun on one
executor, which saves the transport between them (docs/ros.md).
"""

import sys

from hvi_ros.ros.arguments import take_option
from hvi_ros.ros.executors import EXECUTOR_USAGE
from hvi_ros.ros.registry import LOOP_NODES, stage_class
from hvi_ros.ros.spin import run_nodes
from hvi_ros.ros.usage import format_usage
from rclpy.logging import get_logger

__all__ = ['NODES_OPTION', 'PARAMETERS', 'TOPICS', 'main', 'node_classes']

NODES_OPTION = '--nodes'
"""Command-line option with the comma-separated node names, before ``--ros-args``."""

PARAMETERS = ()
"""Parameters of its own: none; each node declares its own."""

TOPICS = ()
"""Topics of its own: none; each node has its own."""

_OPTIONS = (
    (f'{NODES_OPTION} NAME,NAME,...',
     f'the nodes to run, among {", ".join(LOOP_NODES)}; default all of them'),
    EXECUTOR_USAGE,
)
_NOTES = (
    'Each node takes its parameters and has its topics as in its own executable: '
    '<node> --help lists them. The ROS arguments apply to every node of the process; rename '
    'one node with -r <node>:__node:=<new>.',
)


def node_classes(text):
    """
    Return the node classes a ``--nodes`` value names.

    Parameters
    ----------
    text : str or None
        Comma-separated executable names; None for the whole loop.

    Returns
    -------
    list of type
        The classes, in the order given.

    Raises
    ------
    ValueError
        If a name is unknown or repeated, or none is given.

    """
    if text is None:
        return [stage_class(name) for name in LOOP_NODES]
    names = [name.strip() for name in text.split(',') if name.strip()]
    unknown = [name for name in names if name not in LOOP_NODES]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(f'{NODES_OPTION} takes distinct names among {", ".join(LOOP_NODES)}, '
                         f'got {text!r}')
    return [stage_class(name) for name in names]


def main(args=None):
    """
    Run the chosen nodes in this process until shutdown.

    Parameters
    ----------
    args : list of str, optional
        The command line, program name first; defaults to ``sys.argv``.

    Returns
    -------
    int
        Process exit code, as :func:`hvi_ros.ros.spin.run_node`.

    """
    try:
        chosen, rest = take_option(sys.argv if args is None else args, NODES_OPTION)
        classes = node_classes(chosen)
    except ValueError as error:
        get_logger('hvi_ros').error(f'invalid command line: {error}')
        return 1
    return run_nodes(classes, rest, usage=format_usage('one_process', __doc__, PARAMETERS,
                                                       TOPICS, _NOTES, _OPTIONS))


if __name__ == '__main__':
    sys.exit(main())
