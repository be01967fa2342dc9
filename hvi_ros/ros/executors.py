"""
The executor a node process spins on, and how it spins.

:data:`EXECUTORS` names the choices, given to a node executable as
``--executor NAME`` before ``--ros-args``:

* ``'events'`` (default): ``rclpy.experimental.EventsExecutor`` (rclpy 7.1.4
  and later). It dispatches from C++ callbacks instead of rebuilding a wait
  set per callback, and takes about half the CPU per message of the
  single-threaded executor (``bench/realtime.py``, ``bench/ros_loop.py``).
* ``'single_threaded'``: ``rclpy.executors.SingleThreadedExecutor``, the
  fallback.

What the EventsExecutor of rclpy 7.1.6 does not do, checked one case per
process: it raises ``RuntimeError('Guard conditions not supported')`` for a
node with a guard condition; it never runs an ``async def`` subscription
callback and fails on an ``async def`` service callback (``async`` timer
callbacks work); it ignores callback groups, so an entity whose group
refuses to execute (the bag recorder's drained subscriptions) is dispatched
anyway; and it has no threads to run callbacks in parallel. No loop node
needs any of these. Its ``spin()`` and untimed ``spin_once()`` busy-wait (a
fifth of a core for an idle node) and do not return when the context shuts
down, so :func:`spin_until_shutdown` spins in slices of
:data:`SPIN_SLICE_S`; a timed spin returns at once when the context shuts
down or a task is created from another thread, but only once its queue is
empty: under callbacks that never stop coming it does not return at all, so
a timer ends it. Timers
(one-shot by cancel or destroy included), transient-local subscriptions,
parameter services, ``/clock`` time sources, several nodes on one executor,
``spin_once`` and ``spin_until_future_complete`` behave as in the
single-threaded executor.
"""

from hvi_ros.core.choices import require_choice
from hvi_ros.ros.arguments import take_option
from hvi_ros.ros.timing import steady_clock
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.task import Future

__all__ = [
    'DEFAULT_EXECUTOR', 'EXECUTOR_OPTION', 'EXECUTOR_USAGE', 'EXECUTORS', 'SPIN_SLICE_S',
    'make_executor', 'spin_until_shutdown', 'take_executor_option',
]

EXECUTORS = ('events', 'single_threaded')
"""Accepted executor names."""

DEFAULT_EXECUTOR = 'events'
"""The executor of a node process unless ``--executor`` says otherwise."""

EXECUTOR_OPTION = '--executor'
"""Command-line option that chooses the executor, before ``--ros-args``."""

EXECUTOR_USAGE = (
    f'{EXECUTOR_OPTION} {{{",".join(EXECUTORS)}}}',
    f'the executor the nodes spin on; default {DEFAULT_EXECUTOR} (EventsExecutor), '
    'single_threaded: SingleThreadedExecutor')
"""The option in a help text: synopsis and description (:func:`hvi_ros.ros.usage.format_usage`)."""

SPIN_SLICE_S = 0.1
"""Longest single wait of :func:`spin_until_shutdown` [s]."""

_CLASSES = {'events': EventsExecutor, 'single_threaded': SingleThreadedExecutor}


def make_executor(name=DEFAULT_EXECUTOR, context=None):
    """
    Return a new executor.

    Parameters
    ----------
    name : str, optional
        One of :data:`EXECUTORS`.
    context : rclpy.Context, optional
        Context of the executor; defaults to rclpy's default context.

    Returns
    -------
    rclpy.executors.Executor
        The executor.

    Raises
    ------
    ValueError
        If the name is unknown.

    """
    require_choice('executor', name, EXECUTORS)
    return _CLASSES[name](context=context)


def take_executor_option(args):
    """
    Split ``--executor NAME`` (or ``--executor=NAME``) off a command line.

    Parameters
    ----------
    args : list of str
        The command line, program name first; only the arguments before
        ``--ros-args`` are looked at.

    Returns
    -------
    name : str
        The executor asked for, :data:`DEFAULT_EXECUTOR` if none.
    rest : list of str
        The command line without the option.

    Raises
    ------
    ValueError
        If the option has no value or an unknown one.

    """
    try:
        name, rest = take_option(args, EXECUTOR_OPTION)
    except ValueError:
        name, rest = '', args
    name = DEFAULT_EXECUTOR if name is None else name
    require_choice(EXECUTOR_OPTION, name, EXECUTORS)
    return name, rest


def spin_until_shutdown(executor, context, stop=None):
    """
    Run the executor's callbacks until the context shuts down or a stop is asked.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        The executor, with its nodes added.
    context : rclpy.Context
        The context whose shutdown ends the spin.
    stop : callable, optional
        Returns True when the spin should end, checked after every slice
        (:data:`hvi_ros.ros.shutdown.STOP`'s ``requested``, for instance).

    Raises
    ------
    rclpy.executors.ExternalShutdownException
        If the context shuts down during a wait (the executors raise it
        then; a shutdown between two waits just ends the loop).

    """
    def ended():
        return not context.ok() or (stop is not None and stop())

    done = Future()

    def check():
        if ended() and not done.done():
            done.set_result(None)

    # A timed spin of the EventsExecutor returns only once its queue is
    # empty, never while callbacks keep coming (a lockstep graph in one
    # process): a timer of the first node completes the spin's future.
    nodes = list(executor.get_nodes())
    timer = nodes[0].create_timer(SPIN_SLICE_S, check, clock=steady_clock()) if nodes else None
    try:
        while not ended():
            executor.spin_until_future_complete(done, timeout_sec=SPIN_SLICE_S)
    finally:
        if timer is not None:
            nodes[0].destroy_timer(timer)
