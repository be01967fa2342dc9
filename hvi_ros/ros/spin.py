"""
Entry-point plumbing shared by the node executables: help, start, spin, stop.

Each outcome has one exit status (docs/safety.md), a params-file key the node does not
declare in its own section among the refusals. A node's kernels run as Python: numba would
double its memory and start-up for microseconds per message.
"""

import faulthandler
import random
import re
import sys
import time
import traceback

from hvi_ros.core._jit import use_python_kernels
from hvi_ros.ros.config_file import ALLOW_UNDECLARED, check_parameter_files
from hvi_ros.ros.executors import (
    DEFAULT_EXECUTOR, EXECUTOR_USAGE, make_executor, spin_until_shutdown, take_executor_option,
)
from hvi_ros.ros.parameters import ParameterError
from hvi_ros.ros.sample_loop import settle_garbage
from hvi_ros.ros.shutdown import (
    ignore_stop_signals, install_stop_handlers, STOP, StopInterrupt,
)
from hvi_ros.ros.usage import format_usage
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.logging import get_logger
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

__all__ = ['HELP_FLAGS', 'TEARDOWN_LIMIT_S', 'node_main', 'run_node', 'run_nodes']

HELP_FLAGS = ('-h', '--help')
"""Arguments that ask for the help text."""

TEARDOWN_LIMIT_S = 10.0
"""Longest teardown before the process dumps its stacks and exits with status 1 [s]."""

_LOGGER = 'hvi_ros'


def _one_line(error):
    # rcl appends the C source locations (', at file.c:123'): not for users.
    return re.sub(r'\s*,? at \S+:\d+', '', ' '.join(str(error).split()))


class _Run:
    """What one run has built so far, for its teardown."""

    def __init__(self):
        self.nodes = []
        self.executor = None

    def tear_down(self):
        """Park the drives, shut the executor and the nodes down, then rclpy; True if clean."""
        clean = True
        for node in reversed(self.nodes):  # a chain goes down from its controller
            try:
                getattr(node, 'at_stop', lambda: None)()
            except Exception:  # As below: the teardown goes on.
                clean = _report_teardown_error()
        try:
            if self.executor is not None:
                self.executor.shutdown()
        except Exception:  # Reported as the error it is; the nodes still go.
            clean = _report_teardown_error()
        for index, node in enumerate(self.nodes):
            try:
                if index == len(self.nodes) - 1:  # its destruction ends the DDS participant
                    _wait_for_a_quiet_graph(node)
                node.destroy_node()
            except Exception:  # As above, and the other nodes still go.
                clean = _report_teardown_error()
        rclpy.try_shutdown()
        return clean

    @property
    def exit_code(self):
        """Return the first non-zero ``exit_code`` a node set, else 0."""
        return next((code for code in (getattr(node, 'exit_code', 0) for node in self.nodes)
                     if code), 0)


def _wait_for_a_quiet_graph(node, limit_s=2.0):
    """
    Wait until the graph ``node`` sees has not changed for 0.2 s to 0.4 s, ``limit_s`` at most.

    Fast DDS 2.14 livelocks when the participant is destroyed while a discovery callback
    runs (docs/ros.md); peers that leave with this process cause them. The random quiet
    time keeps processes stopped together from leaving at the same instant.
    """
    def graph():
        topics = [name for name, _ in node.get_topic_names_and_types()]
        return (sorted(node.get_node_names_and_namespaces()),
                [(node.count_publishers(name), node.count_subscribers(name)) for name in topics])

    quiet_s = random.uniform(0.2, 0.4)
    end = time.monotonic() + limit_s
    seen, since = graph(), time.monotonic()
    while time.monotonic() < min(end, since + quiet_s):
        time.sleep(0.02)
        now = graph()
        if now != seen:
            seen, since = now, time.monotonic()


def _report_teardown_error():
    if not STOP.interrupted:  # else it is the interrupted start-up's
        traceback.print_exc()
    return False


def run_node(factory, args=None, usage=None, executor_factory=None):
    """Run the node that ``factory`` builds, as :func:`run_nodes` does; return the exit code."""
    return run_nodes([factory], args, usage, executor_factory)


def run_nodes(factories, args=None, usage=None, executor_factory=None):
    """
    Run nodes in this process, on one executor, until a stop is asked.

    Parameters
    ----------
    factories : sequence of callable
        Each builds one node, in order; a node's ``exit_code`` is returned after a stop.
    args : list of str, optional
        The command line, program name first; defaults to ``sys.argv``.
    usage : str, optional
        Help text for ``-h`` / ``--help``.
    executor_factory : callable, optional
        Returns the executor, instead of the one ``--executor`` chooses.

    Returns
    -------
    int
        The exit status (docs/safety.md).

    """
    run = _Run()
    try:
        try:
            code = _start_and_spin(run, factories, args, usage, executor_factory)
        finally:
            STOP.interrupts = False
    except StopInterrupt:  # a signal during the start-up
        code = 0
    # The process is going: later stop signals are ignored, so none lands in
    # a middleware thread (EINTR) while the DDS participant is destroyed; a
    # destruction once hung in rclpy's destroy_node under a signal storm.
    ignore_stop_signals()
    # faulthandler's watchdog is a C thread: it fires even when the main
    # thread is stuck in native code holding the GIL.
    faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S, exit=True)
    try:
        if not run.tear_down() and not STOP.interrupted:
            code = 1
    finally:
        faulthandler.cancel_dump_traceback_later()
    return code or run.exit_code


def _start_and_spin(run, factories, args, usage, executor_factory):
    stop = install_stop_handlers()
    try:
        args = sys.argv if args is None else args
        # --executor is an option only where it chooses something.
        executor_name, args = (take_executor_option(args) if executor_factory is None
                               else (DEFAULT_EXECUTOR, args))
        own_args = remove_ros_args(args)[1:]
    except ValueError as error:
        get_logger(_LOGGER).error(f'invalid command line: {error}')
        return 1
    except rclpy_implementation.RCLError as error:
        get_logger(_LOGGER).error(f'invalid command line: {_one_line(error)}')
        return 1
    if usage is not None and any(arg in HELP_FLAGS for arg in own_args):
        sys.stdout.write(usage)
        return 0
    if own_args:
        get_logger(_LOGGER).error(
            f'unrecognized arguments: {" ".join(own_args)} (ROS arguments go after '
            '--ros-args; -h for help)')
        return 2
    if stop.requested:
        return 0
    # rclpy's signal handlers would shut the context down under the nodes
    # and raise KeyboardInterrupt during the teardown: the stop request
    # stands in for them.
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy_implementation.RCLError as error:
        get_logger(_LOGGER).error(f'cannot initialise ROS: {_one_line(error)}')
        return 1
    use_python_kernels()
    try:
        for factory in factories:
            run.nodes.append(factory())
            check_parameter_files(run.nodes[-1], args)
        run.executor = (executor_factory or (lambda: make_executor(executor_name)))()
        for node in run.nodes:
            run.executor.add_node(node)
        finalized = _ends_when_finalized(run.nodes)
        settle_garbage()
        # From here on a signal only sets the request, which the spin checks.
        stop.interrupts = False
        spin_until_shutdown(run.executor, rclpy.get_default_context(),
                            lambda: stop.requested or finalized())
    except ExternalShutdownException:
        pass  # the context was shut down from outside: a stop like any other
    except Exception as error:
        if stop.interrupted:
            return 0  # the error of the start-up code that a stop signal interrupted
        if isinstance(error, ParameterError):
            get_logger(error.logger_name).error(f'invalid parameters: {error}')
        else:  # a real failure: its traceback, and a failed exit
            traceback.print_exc()
        return 1
    return 0


def _ends_when_finalized(nodes, linger_s=1.0):
    """Return ``finalized()``: true a moment after every node went through shutdown."""
    since = []

    def finalized():
        if not all(getattr(node, 'lifecycle_state', None) == 'finalized' for node in nodes):
            return False
        if not since:
            since.append(time.monotonic())
            get_logger(_LOGGER).info('every node of the process is finalized: it ends')
        # The shutdown's answer goes out before the participant does; a loaded machine may
        # need DDS's retransmission of it (0.3 s lost one in a full suite).
        return time.monotonic() - since[0] >= linger_s

    return finalized


def node_main(factory, executable, docstring, parameters, topics, executor_factory=None):
    """
    Return the ``main(args=None)`` of a node executable, with its help text.

    Parameters
    ----------
    factory : callable
        Builds the node.
    executable : str
        Its name, e.g. ``'hybrid_controller'``.
    docstring : str
        Its module's docstring, whose first paragraph says what it does.
    parameters, topics : sequence
        Its ParamSpec and TopicSpec tables, for the help text.
    executor_factory : callable, optional
        Returns the executor, instead of the one ``--executor`` chooses.

    Returns
    -------
    callable
        ``main(args=None)``, with the help text of ``format_usage`` (``--executor``
        without ``executor_factory``), returning the exit code.

    """
    def main(args=None):
        usage = format_usage(executable, docstring, (*parameters, ALLOW_UNDECLARED), topics,
                             options=() if executor_factory else (EXECUTOR_USAGE,))
        return run_node(factory, args, usage=usage, executor_factory=executor_factory)

    main.__doc__ = (f'Run the {executable} executable with the command line ``args`` '
                    '(``sys.argv`` by default) and return its exit code.')
    return main
