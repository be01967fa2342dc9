"""
Run a module under cProfile with the calling thread's CPU time as its clock.

``python bench/benchlib/cpu_profile.py OUT -m MODULE [ARGUMENTS]`` runs the
module as ``python -m`` would and writes the profile to ``OUT`` when it
ends (after SIGINT too, once the module returns). Measured in CPU time of
the main thread, the profile leaves out the time a process spends waiting
and that other threads spend (the middleware's), unlike ``-m cProfile``'s
wall clock: what it shows is the cost of each part on the thread that runs
the callbacks.

Imported, it splits such a profile of a node into the parts of its callback
path (:func:`profile_split`).
"""

import cProfile
import os
import pstats
import runpy
import sys
import time

__all__ = ['CPU_PROFILE', 'profile_split']

CPU_PROFILE = os.path.abspath(__file__)
"""This script, to give a node process as its Python options with the output path."""


def profile_split(path, node, steps):
    """
    Split one node's CPU time per step into what the executor and the node do.

    Parameters
    ----------
    path : str
        Profile of the node, taken with ``benchlib/cpu_profile.py`` (the CPU
        time of the thread that runs the callbacks).
    node : str
        Module name of the node.
    steps : int
        Steps of the run.

    Returns
    -------
    dict
        CPU seconds per step by part: the executor's own work (C++: waking,
        taking and deserialising messages, dispatching), ``publish``, the
        ROS clock reads, the node's callbacks without those, the ``/clock``
        time source callbacks.

    """
    stats = pstats.Stats(path).stats

    def total(match, column):
        return sum(value[column] for key, value in stats.items() if match(*key))

    own, cumulative = 2, 3
    spin = total(lambda f, line, name: 'spin_until_future_complete' in name, cumulative)
    executor = total(lambda f, line, name: 'spin_until_future_complete' in name, own)
    publish = total(lambda f, line, name: name.endswith('_rclpy_pybind11.publish>'), own)
    clock = total(lambda f, line, name: f.endswith('time_source.py')
                  and name == 'clock_callback', cumulative)
    now = total(lambda f, line, name: f.endswith(os.path.join('rclpy', 'clock.py'))
                and name == 'now', cumulative)
    callbacks = total(lambda f, line, name: f.endswith(f'{node}.py')
                      and name.startswith('_on_'), cumulative)
    parts = {
        'executor (C++: wake, take, deserialise, dispatch)': executor,
        'publish': publish,
        'node callbacks, without publish': callbacks - publish,
        '/clock time source callbacks': clock,
        'ROS clock reads (get_clock().now())': now,
        'rest of the spin (Python around the callbacks)':
            spin - executor - callbacks - clock,
    }
    return {name: seconds / steps for name, seconds in parts.items()}


def _main():
    out, flag, module, *arguments = sys.argv[1:]
    if flag != '-m':
        raise SystemExit('usage: cpu_profile.py OUT -m MODULE [ARGUMENTS]')
    sys.argv = [module, *arguments]
    profiler = cProfile.Profile(time.thread_time)
    profiler.enable()
    try:
        runpy.run_module(module, run_name='__main__', alter_sys=True)
    except SystemExit:
        pass
    finally:
        profiler.disable()
        profiler.dump_stats(out)


if __name__ == '__main__':
    _main()
