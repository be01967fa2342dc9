"""
Optional OS scheduling of a node process: CPU affinity and SCHED_FIFO priority.

Set at start on every thread of the process (threads started later inherit
them); a refusal of the OS is logged and the node runs on without it.
"""

import os

__all__ = ['MAX_PRIORITY', 'apply_scheduling', 'parse_cpu_list', 'schedule_node']

MAX_PRIORITY = 99
"""Highest SCHED_FIFO priority."""


def parse_cpu_list(text):
    """
    Return the CPU ids of a list in the kernel's format, e.g. ``'0,2-3'``, as a frozenset.

    Raises ``ValueError`` if ``text`` is not such a list.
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

    ``cpu_affinity`` is a list for :func:`parse_cpu_list` (empty: unchanged),
    ``realtime_priority`` 1 to 99 (0: unchanged); ``logger`` gets one line per
    setting. Raises ``ValueError`` if either is malformed.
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
    """Give ``node``'s process the ``cpu_affinity`` and ``realtime_priority`` of ``values``."""
    apply_scheduling(node.get_logger(), values['cpu_affinity'], values['realtime_priority'])
