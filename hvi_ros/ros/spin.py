"""
Entry-point plumbing shared by the nodes: initialise, spin, shut down.

A node's ``main`` returns an exit code: 0 after Ctrl-C (SIGINT), SIGTERM or
an external shutdown, with no traceback; 1 with one error line when the
parameters given at start-up are refused, or when the command line is (an
unknown ``--executor``, or rcl cannot parse it: a parameter file that is
missing or not valid YAML).

The nodes spin on the executor that ``--executor`` chooses
(:mod:`hvi_ros.ros.executors`), and their kernels run as Python: numba
would double a node's memory and start-up time for a few microseconds per
message (:mod:`hvi_ros.core._jit`).
"""

import re
import sys

from hvi_ros.core._jit import use_python_kernels
from hvi_ros.ros.executors import make_executor, spin_until_shutdown, take_executor_option
from hvi_ros.ros.parameters import ParameterError
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.logging import get_logger

__all__ = ['run_node', 'run_nodes']


def run_node(factory, args=None):
    """
    Run one node until shutdown and return the process exit code.

    Parameters
    ----------
    factory : callable
        Builds the node, with no arguments; may raise
        :class:`ParameterError`.
    args : list of str, optional
        The command line, program name first; defaults to ``sys.argv``.

    Returns
    -------
    int
        0 on a clean shutdown, 1 if the command line or the start-up
        parameters were refused.

    """
    return run_nodes([factory], args)


def run_nodes(factories, args=None):
    """
    Run nodes in this process, on one executor, until shutdown.

    Parameters
    ----------
    factories : sequence of callable
        Each builds one node, with no arguments; may raise
        :class:`ParameterError`. The nodes are built in order.
    args : list of str, optional
        The command line, program name first; defaults to ``sys.argv``.

    Returns
    -------
    int
        As :func:`run_node`.

    """
    try:
        executor_name, args = take_executor_option(sys.argv if args is None else args)
        rclpy.init(args=args)
    except ValueError as error:
        get_logger('hvi_ros').error(f'invalid command line: {error}')
        return 1
    except rclpy_implementation.RCLError as error:
        # rcl appends the C source locations (', at file.c:123'): not for users.
        reason = re.sub(r'\s*,? at \S+:\d+', '', ' '.join(str(error).split()))
        get_logger('hvi_ros').error(f'invalid command line: {reason}')
        return 1
    use_python_kernels()
    nodes = []
    executor = None
    try:
        for factory in factories:
            nodes.append(factory())
        executor = make_executor(executor_name)
        for node in nodes:
            executor.add_node(node)
        spin_until_shutdown(executor, rclpy.get_default_context())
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
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
