"""
Console entry points of the node executables: stop handlers first, then the node.

``ros2 run hvi_ros <node>`` (and ``ros2 launch``) runs the function
``hvi_ros.nodes.entry_points.<node>``, one for each of
:data:`NODE_EXECUTABLES`. Each installs the stop handlers of
:mod:`hvi_ros.ros.shutdown` before it imports its node's module (numpy,
rclpy and the compiled kernels take a second or more to load), so that a
Ctrl-C during the start-up ends the process at once and as cleanly as one
while it spins. ``python -m
hvi_ros.nodes.entry_points <node> [arguments]`` does the same; the test
harness starts its node processes that way.
"""

import faulthandler
import importlib
import sys

from hvi_ros.ros.registry import NODE_EXECUTABLES
from hvi_ros.ros.shutdown import ignore_stop_signals, install_stop_handlers, STOP


__all__ = ['NODE_EXECUTABLES', 'run', *NODE_EXECUTABLES]


def run(node, args=None):
    """
    Run one node executable and return its exit code.

    Parameters
    ----------
    node : str
        One of :data:`NODE_EXECUTABLES`.
    args : list of str, optional
        The command line, program name first; defaults to ``sys.argv``.

    Returns
    -------
    int
        The node's exit code (:func:`hvi_ros.ros.spin.run_node`).

    """
    # A crash or SIGABRT in native code (DDS) then shows the Python stacks.
    faulthandler.enable()
    try:
        install_stop_handlers()
        return importlib.import_module(f'hvi_ros.nodes.{node}').main(args)
    except BaseException:
        # A stop signal during the imports or before the node's main starts
        # to spin (its help text, say), as such or as the error of the code
        # it interrupted: a clean stop.
        if not STOP.interrupted:
            raise
        ignore_stop_signals()
        return 0


def __getattr__(name):
    # The console script of each executable (setup.py points at
    # entry_points:<node>), made when it is looked up.
    if name not in NODE_EXECUTABLES:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')

    def main():
        return run(name)

    main.__name__ = main.__qualname__ = name
    main.__doc__ = f'Run the {name} node; the console script of that name.'
    return main


if __name__ == '__main__':
    if len(sys.argv) < 2 or sys.argv[1] not in NODE_EXECUTABLES:
        sys.exit(f'usage: python -m hvi_ros.nodes.entry_points {{{",".join(NODE_EXECUTABLES)}}} '
                 '[arguments]')
    sys.exit(run(sys.argv[1], [sys.argv[0]] + sys.argv[2:]))
