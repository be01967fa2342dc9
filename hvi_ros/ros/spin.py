"""
Entry-point plumbing shared by the nodes: initialise, spin, shut down.

A node's ``main`` returns an exit code: 0 after Ctrl-C (SIGINT), SIGTERM or
an external shutdown, with no traceback; 1 with one error line when the
parameters given at start-up are refused, or when rcl cannot parse the
command line (a parameter file that is missing or not valid YAML).
"""

import re

from hvi_ros.ros.parameters import ParameterError
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.logging import get_logger

__all__ = ['run_node']


def run_node(factory, args=None):
    """
    Run one node until shutdown and return the process exit code.

    Parameters
    ----------
    factory : callable
        Builds the node, with no arguments; may raise
        :class:`ParameterError`.
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.

    Returns
    -------
    int
        0 on a clean shutdown, 1 if the command line or the start-up
        parameters were refused.

    """
    try:
        rclpy.init(args=args)
    except rclpy_implementation.RCLError as error:
        # rcl appends the C source locations (', at file.c:123'): not for users.
        reason = re.sub(r'\s*,? at \S+:\d+', '', ' '.join(str(error).split()))
        get_logger('hvi_ros').error(f'invalid command line: {reason}')
        return 1
    node = None
    try:
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except ParameterError as error:
        get_logger(error.logger_name).error(f'invalid parameters: {error}')
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal during start-up shuts the context down under the
        # constructor, whose next ROS call then fails: that is a clean exit.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
