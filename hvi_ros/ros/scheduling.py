"""
Optional OS scheduling of a node process: CPU affinity and SCHED_FIFO priority.

Two read-only parameters of every node of the loop
(:func:`hvi_ros.ros.parameters.loop_specs`), off by default, for a real-time
node on a machine that allows them:

* ``cpu_affinity``: the CPUs the process may run on, in the kernel's list
  format (``'1'``, ``'0,2-3'``); empty leaves it alone;
* ``realtime_priority``: 1 to 99 runs the process under ``SCHED_FIFO`` at
  that priority; 0 leaves the normal scheduler.

:func:`apply_scheduling` sets them at start on every thread of the process
(the executor's and the middleware's; threads started later inherit them
from the thread that starts them) and logs one line for each: what was set
on how many threads, or why the OS refused it (``SCHED_FIFO`` needs
``CAP_SYS_NICE`` or an ``rtprio`` limit, ``ulimit -r``, of at least the
priority). A refusal does not stop the node: it runs on, unpinned or with
the normal scheduler, as the line says.
"""

import os

__all__ = ['MAX_PRIORITY', 'apply_scheduling', 'parse_cpu_list', 'schedule_node']

MAX_PRIORITY = 99
"""Highest SCHED_FIFO priority."""


def parse_cpu_list(text):
    """
    Read a CPU list in the kernel's format.

    Parameters
    ----------
    text : str
        Comma-separated CPU ids and ranges, e.g. ``'0,2-3'``.

    Returns
    -------
    frozenset of int
        The CPU ids; empty for an empty text.

    Raises
    ------
    ValueError
        If the text is not such a list.

    """
    cpus = set()
    for item in filter(None, (part.strip() for part in text.split(','))):
        first, dash, last = item.partition('-')
        try:
            low, high = int(first), int(last if dash else first)
        except ValueError:
            raise ValueError(f"cpu_affinity must be a CPU list such as '1' or '0,2-3', "
                             f'got {text!r}') from None
        if not 0 <= low <= high:
            raise ValueError(f'cpu_affinity has an empty or negative range {item!r}')
        cpus.update(range(low, high + 1))
    return frozenset(cpus)


def _threads():
    return [int(tid) for tid in os.listdir('/proc/self/task')]


def _on_every_thread(apply):
    for tid in _threads():
        try:
            apply(tid)
        except ProcessLookupError:
            pass  # a thread that ended meanwhile
    return len(_threads())


def apply_scheduling(logger, cpu_affinity='', realtime_priority=0):
    """
    Pin the process to CPUs and give it a SCHED_FIFO priority, where asked and allowed.

    Parameters
    ----------
    logger : object
        Has ``info(str)`` and ``warning(str)`` (an rclpy logger).
    cpu_affinity : str, optional
        CPU list (:func:`parse_cpu_list`); empty leaves the affinity.
    realtime_priority : int, optional
        SCHED_FIFO priority, 1 to 99; 0 leaves the scheduler.

    Raises
    ------
    ValueError
        If the CPU list is malformed or the priority outside 0-99.

    """
    cpus = parse_cpu_list(cpu_affinity)
    if not 0 <= realtime_priority <= MAX_PRIORITY:
        raise ValueError(f'realtime_priority must be 0 to {MAX_PRIORITY}, '
                         f'got {realtime_priority!r}')
    if cpus:
        try:
            count = _on_every_thread(lambda tid: os.sched_setaffinity(tid, cpus))
            logger.info(f'real time: pinned to CPUs {cpu_affinity} ({count} threads)')
        except OSError as error:
            logger.warning(f'real time: CPU affinity {cpu_affinity} refused '
                           f'({error.strerror}); CPUs here: '
                           f'{sorted(os.sched_getaffinity(0))}; running on all of them')
    if realtime_priority:
        param = os.sched_param(realtime_priority)
        try:
            count = _on_every_thread(
                lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO, param))
            logger.info(f'real time: SCHED_FIFO priority {realtime_priority} '
                        f'({count} threads)')
        except OSError as error:
            logger.warning(f'real time: SCHED_FIFO priority {realtime_priority} refused '
                           f'({error.strerror}): it needs CAP_SYS_NICE or an rtprio limit '
                           f'(ulimit -r) of at least {realtime_priority}; running with the '
                           'normal scheduler')


def schedule_node(node, values):
    """
    Apply a node's ``cpu_affinity`` and ``realtime_priority`` to its process.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; its logger gets the lines.
    values : dict
        Its checked parameter values, with both keys.

    """
    apply_scheduling(node.get_logger(), values['cpu_affinity'], values['realtime_priority'])
