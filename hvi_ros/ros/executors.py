"""
The executor a node process spins on (``--executor``), and how it spins.

rclpy 7.1.6's EventsExecutor busy-waits in ``spin()`` and does not return on
a context shutdown, hence :func:`spin_until_shutdown`; docs/ros.md lists its limits.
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
    Return a new executor ``name`` (one of :data:`EXECUTORS`) in ``context``.

    Raises ``ValueError`` if the name is unknown.
    """
    require_choice('executor', name, EXECUTORS)
    return _CLASSES[name](context=context)


def take_executor_option(args):
    """
    Split ``--executor NAME`` (or ``=NAME``) off command line ``args``; return ``(name, rest)``.

    Only what precedes ``--ros-args`` counts; ``name`` is :data:`DEFAULT_EXECUTOR`
    if absent. Raises ``ValueError`` for a missing or unknown name.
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
    Spin ``executor`` until ``context`` shuts down or ``stop()`` returns True.

    Raises ``ExternalShutdownException`` if the context shuts down during a wait.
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
