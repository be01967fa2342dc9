"""
Wall time of ``make demo``: the experiment through the ROS graph, start to end.

``hvi-experiment`` (what ``make demo`` runs) is timed as a whole, from the
start of its process to its exit, output into a temporary folder: with the
five nodes of each run in one process (the default) and with one process
per node (``--processes``). With ``--compare DIR`` the experiment of
another checkout of the package (for instance an earlier commit, ``git
worktree add DIR <commit>``) is timed in the same run, as that checkout
runs it, so the two can be set side by side. The runs take turns; each is
repeated (twice, once with ``--quick``) and the best is kept: the first run
of a checkout may compile numba's cache.

Run ``python bench/demo_time.py [--quick] [--compare DIR] [--json PATH]``;
the ROS domain is ``HVI_BENCH_DOMAIN_ID`` (see ``benchlib.ros``).
"""

import os
import subprocess
import sys
import tempfile
import time

from benchlib.report import format_ratio, print_table, ratio, run_benchmark
from benchlib.ros import bench_environment

REPEATS = {False: 2, True: 1}
_TIMEOUT_S = 1800.0


def _command(checkout):
    """Return how a checkout runs its experiment (its layout decides the module)."""
    layout = os.path.join(checkout, 'hvi_ros', 'experiment', 'cli.py')
    module = 'hvi_ros.experiment.cli' if os.path.exists(layout) else 'hvi_ros.experiment'
    return [sys.executable, '-m', module]


def time_demo(command, env):
    """
    Run one experiment and return its wall time.

    Parameters
    ----------
    command : list of str
        The command, without ``--output``.
    env : mapping
        Its environment.

    Returns
    -------
    float
        Wall time from the start of the process to its exit [s].

    Raises
    ------
    RuntimeError
        If the experiment fails.

    """
    with tempfile.TemporaryDirectory() as folder:
        started = time.monotonic()
        result = subprocess.run([*command, '--output', folder, '--quiet'], env=dict(env),
                                capture_output=True, text=True, timeout=_TIMEOUT_S)
        elapsed = time.monotonic() - started
    if result.returncode != 0:
        raise RuntimeError(f'{" ".join(command)} failed ({result.returncode}):\n'
                           f'{result.stderr[-3000:]}')
    return elapsed


def _options(parser):
    parser.add_argument('--compare', metavar='DIR', default=None,
                        help='another checkout of hvi_ros to time in the same run')


def _measure(args):
    """Time the experiment of each checkout and layout; print the table."""
    env = bench_environment()
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    runs = {'this checkout': (_command(here), env),
            'this checkout, --processes': ([*_command(here), '--processes'], env)}
    if args.compare is not None:
        checkout = os.path.abspath(args.compare)
        other = dict(env, PYTHONPATH=os.pathsep.join(
            [checkout] + [path for path in env.get('PYTHONPATH', '').split(os.pathsep)
                          if path]))
        runs[f'{checkout}'] = (_command(checkout), other)
    times = {name: [] for name in runs}
    for _ in range(REPEATS[args.quick]):
        for name, (command, run_env) in runs.items():
            times[name].append(time_demo(command, run_env))
    best = {name: min(values) for name, values in times.items()}
    reference = best[f'{os.path.abspath(args.compare)}'] if args.compare else None
    print_table('Wall time of the experiment through the ROS graph (make demo), best of '
                f'{REPEATS[args.quick]} runs',
                ['experiment', 'wall time', 'runs', 'vs --compare'],
                [[name, f'{seconds:.1f} s', ', '.join(f'{value:.1f} s' for value in times[name]),
                  format_ratio(ratio(seconds, reference)) if reference else '-']
                 for name, seconds in best.items()])
    if reference is not None:
        fraction = ratio(best['this checkout'], reference)
        print("Target: make demo within a third of the compared checkout's wall time: "
              + ('MET' if fraction <= 1.0 / 3.0 else 'NOT MET') + f' ({fraction:.2f})')
    return {'benchmark': 'demo_time', 'quick': args.quick, 'times': times,
            'best': best, 'compare': args.compare}


if __name__ == '__main__':
    sys.exit(run_benchmark(__doc__, _measure, _options))
