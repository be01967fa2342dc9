"""
Run a module under cProfile with the calling thread's CPU time as its clock.

``python bench/benchlib/cpu_profile.py OUT -m MODULE [ARGUMENTS]`` runs the
module as ``python -m`` would and writes the profile to ``OUT`` when it
ends (after SIGINT too, once the module returns). Measured in CPU time of
the main thread, the profile leaves out the time a process spends waiting
and that other threads spend (the middleware's), unlike ``-m cProfile``'s
wall clock: what it shows is the cost of each part on the thread that runs
the callbacks.
"""

import cProfile
import runpy
import sys
import time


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
