"""
Wall time of ``make demo``: the experiment through the ROS graph, start to end.

``hvi-experiment`` (what ``make demo`` runs) is timed as a whole, from the
start of its process to its exit, output into a temporary folder, with the
five nodes of each run in one process (its default; ``--processes`` adds a
run with one process per node). Once more with ``--realtime`` (the paper's
test again with every node in real time, :mod:`hvi_ros.experiment.realtime`):
its hybrid row's maximum error (eq. 22, true output) against the lockstep
row of the same run, with the rate it used and the rates the plant and the
controller achieved.

Baseline, in the same run: the experiment of the package as it was before
the work on real time (commit :data:`BASELINE_REV`, checked out by ``git
worktree`` into a temporary folder; ``--compare-rev REV`` another commit,
``none`` or ``--quick`` none), or of another checkout (``--compare DIR``),
timed as that checkout runs it. The ``make demo`` runs of the two
checkouts take turns, twice (once with ``--quick``), and the best of each
is kept: a change of the machine's load during the run weighs on both, and
the first run of a fresh checkout, which compiles numba's cache of its
kernels, is not the one kept. The other runs are timed once. A run that fails (on a loaded
machine a process can be starved long enough for a recording to miss
samples) is tried once more, and its failure is printed.

Run ``python bench/demo_time.py [--quick] [--processes] [--realtime-rate HZ]
[--compare DIR | --compare-rev REV] [--json PATH]``; the ROS domain is
``HVI_BENCH_DOMAIN_ID`` (see ``benchlib.ros``).
"""

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time

from benchlib.report import format_ratio, format_seconds, print_table, ratio, run_benchmark
from benchlib.ros import bench_environment

REPEATS = {False: 2, True: 1}
"""Timed ``make demo`` runs of each checkout, by ``--quick``."""

BASELINE_REV = '9a7a348'
"""The last commit before the executor, one-process and footprint work: its ``make demo``
is the one the target is a third of."""

_TIMEOUT_S = 1800.0
REALTIME_ROW = 'hybrid'
"""Row of the real-time experiment held against the lockstep one: inverse and PI."""
REALTIME_TARGET = 3.0
"""Target: the real-time row's maximum error at most this many times the lockstep row's."""


def _command(checkout):
    """Return how a checkout runs its experiment (its layout decides the module)."""
    layout = os.path.join(checkout, 'hvi_ros', 'experiment', 'cli.py')
    module = 'hvi_ros.experiment.cli' if os.path.exists(layout) else 'hvi_ros.experiment'
    return [sys.executable, '-m', module]


def time_demo(command, env):
    """
    Run one experiment and return its wall time and its tables.

    Parameters
    ----------
    command : list of str
        The command, without ``--output``.
    env : mapping
        Its environment.

    Returns
    -------
    seconds : float
        Wall time from the start of the process to its exit [s].
    tables : dict
        The JSON tables it wrote (``table1``, and ``table1_realtime`` with
        ``--realtime``), by name.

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
            # The temporary folder is no part of what went wrong.
            log = result.stderr[-3000:].replace(folder, '<output>')
            raise RuntimeError(f'{" ".join(command)} failed ({result.returncode}):\n{log}')
        tables = {}
        for name in ('table1', 'table1_realtime'):
            path = os.path.join(folder, f'{name}.json')
            if os.path.exists(path):
                with open(path, encoding='utf-8') as table:
                    tables[name] = json.load(table)
    return elapsed, tables


def realtime_row(tables):
    """
    Set the real-time experiment's row beside the lockstep one of the same run.

    Parameters
    ----------
    tables : dict
        From :func:`time_demo` of a ``--realtime`` run.

    Returns
    -------
    dict
        ``rate_hz`` and ``frequency_hz`` of the real-time runs, the
        ``lockstep`` and ``realtime`` maximum errors of :data:`REALTIME_ROW`
        (true output, eq. 22) [m], their ``ratio``, ``met`` and the achieved
        ``plant_rate_hz`` and ``drive_rate_hz``.

    """
    def row(name):
        return next(row for row in tables[name]['rows'] if row['control'] == REALTIME_ROW)

    lockstep, realtime = row('table1'), row('table1_realtime')
    errors = (lockstep['true']['max_error_m'], realtime['true']['max_error_m'])
    fraction = ratio(errors[1], errors[0])
    return {'rate_hz': tables['table1_realtime']['rate_hz'],
            'frequency_hz': tables['table1_realtime']['frequency_hz'],
            'lockstep': errors[0], 'realtime': errors[1], 'ratio': fraction,
            'met': fraction <= REALTIME_TARGET, 'plant_rate_hz': realtime['plant_rate_hz'],
            'drive_rate_hz': realtime['drive_rate_hz']}


@contextlib.contextmanager
def baseline_checkout(args, here):
    """
    Yield the folder of the baseline checkout, or None when there is none.

    Parameters
    ----------
    args : argparse.Namespace
        ``compare`` (a folder) or ``compare_rev`` (a commit to check out for
        the run; ``'none'`` for none) and ``quick`` (no default baseline).
    here : str
        This checkout, whose git history holds the commit.

    Yields
    ------
    str or None
        The checkout to compare with.

    """
    if args.compare is not None:
        yield os.path.abspath(args.compare)
        return
    rev = args.compare_rev or (None if args.quick else BASELINE_REV)
    if rev in (None, 'none'):
        yield None
        return
    with tempfile.TemporaryDirectory() as folder:
        checkout = os.path.join(folder, rev)
        subprocess.run(['git', '-C', here, 'worktree', 'add', '--quiet', '--detach', checkout,
                        rev], check=True)
        try:
            yield checkout
        finally:
            subprocess.run(['git', '-C', here, 'worktree', 'remove', '--force', checkout],
                           check=False)


def _options(parser):
    parser.add_argument('--compare', metavar='DIR', default=None,
                        help='another checkout of hvi_ros to time in the same run')
    parser.add_argument('--compare-rev', metavar='REV', default=None,
                        help=f'commit to check out and time in the same run (default '
                             f'{BASELINE_REV}, none with --quick; "none" for none)')
    parser.add_argument('--processes', action='store_true',
                        help='also time the experiment with one process per node')
    parser.add_argument('--realtime-rate', type=float, default=None, metavar='HZ',
                        help="--realtime-rate of the real-time run (default: the experiment's)")


def _measure(args):
    """Time the experiment of each checkout and layout; print the table."""
    env = bench_environment()
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    realtime_command = [*_command(here), '--realtime']
    if args.realtime_rate is not None:
        realtime_command += ['--realtime-rate', repr(args.realtime_rate)]
    runs = {'this checkout': (_command(here), env),
            'this checkout, --realtime': (realtime_command, env)}
    if args.processes:
        runs['this checkout, --processes'] = ([*_command(here), '--processes'], env)
    times = {name: [] for name in runs}
    tables = {}
    with baseline_checkout(args, here) as checkout:
        baseline = None
        if checkout is not None:
            baseline = (f'commit {args.compare_rev or BASELINE_REV}' if args.compare is None
                        else checkout)
            other = dict(env, PYTHONPATH=os.pathsep.join(
                [checkout] + [path for path in env.get('PYTHONPATH', '').split(os.pathsep)
                              if path]))
            runs[baseline], times[baseline] = (_command(checkout), other), []
        failures = {name: [] for name in runs}
        demos = [name for name in (baseline, 'this checkout') if name is not None]
        order = demos * REPEATS[args.quick] + [name for name in runs if name not in demos]
        for name in order:
            command, run_env = runs[name]
            # A failed run (a process starved on a loaded machine) is tried once more,
            # and reported.
            for _ in range(2):
                try:
                    seconds, tables[name] = time_demo(command, run_env)
                except RuntimeError as error:
                    failures[name].append(str(error).strip().splitlines()[-1])
                    continue
                times[name].append(seconds)
                break
    best = {name: min(values) if values else None for name, values in times.items()}
    reference = best[baseline] if baseline else None
    print_table('Wall time of the experiment through the ROS graph (make demo: "this '
                'checkout"; best of the runs)',
                ['experiment', 'wall time', 'runs', 'vs baseline', 'failed runs'],
                [[name, format_seconds(seconds),
                  ', '.join(f'{value:.1f} s' for value in times[name]),
                  format_ratio(ratio(seconds, reference)), len(failures[name])]
                 for name, seconds in best.items()])
    for name, errors in failures.items():
        for error in errors:
            print(f'failed: {name}: {error}')
    if reference is not None:
        fraction = ratio(best['this checkout'], reference)
        print(f'Target: make demo within a third of the wall time of {baseline}: '
              + ('MET' if fraction <= 1.0 / 3.0 else 'NOT MET') + f' ({fraction:.2f})')
    if 'this checkout, --realtime' not in tables:
        return {'benchmark': 'demo_time', 'quick': args.quick, 'times': times, 'best': best,
                'baseline': baseline, 'failures': failures}
    realtime = realtime_row(tables['this checkout, --realtime'])
    print_table(f'The experiment in real time (every node at {realtime["rate_hz"]:g} Hz, drive '
                f'at {realtime["frequency_hz"]:g} Hz) against lockstep, same run, row '
                f'{REALTIME_ROW!r}',
                ['time mode', 'max error, true output (eq. 22)', 'vs lockstep',
                 'plant rate achieved', 'controller rate achieved'],
                [['lockstep', f'{realtime["lockstep"] * 1e6:.4f} um', '1x', '-', '-'],
                 [f'real time, {realtime["rate_hz"]:g} Hz', f'{realtime["realtime"] * 1e6:.4f} um',
                  format_ratio(realtime['ratio']), f'{realtime["plant_rate_hz"]:.0f} Hz',
                  f'{realtime["drive_rate_hz"]:.0f} Hz']])
    print(f'Target: real-time hybrid row within {REALTIME_TARGET:g}x of the max error of the '
          f'lockstep row: {"MET" if realtime["met"] else "NOT MET"} ({realtime["ratio"]:.2f}x at '
          f'{realtime["rate_hz"]:g} Hz)')
    return {'benchmark': 'demo_time', 'quick': args.quick, 'times': times,
            'best': best, 'baseline': baseline, 'failures': failures, 'realtime': realtime}


if __name__ == '__main__':
    sys.exit(run_benchmark(__doc__, _measure, _options))
