"""
Command line, timing, tables and JSON output of the benchmark scripts.

Every figure a benchmark prints is measured in the same run as the baseline
it is compared with, and printed as a ratio to it: the machine may be busy
with other work, so absolute figures from different runs do not compare.
"""

import argparse
import json
import math
import os
import platform
import time

__all__ = [
    'best_time', 'cpu_time', 'format_count', 'format_ratio', 'format_seconds', 'machine',
    'parse_args', 'print_table', 'ratio', 'run_benchmark', 'write_json',
]


def parse_args(description, add_arguments=None, argv=None):
    """
    Parse the options every benchmark script has, plus its own.

    Parameters
    ----------
    description : str
        Text of ``--help``.
    add_arguments : callable, optional
        Called with the ``argparse.ArgumentParser`` to add more options.
    argv : list of str, optional
        Arguments; defaults to ``sys.argv[1:]``.

    Returns
    -------
    argparse.Namespace
        ``quick`` (bool), ``json`` (path or None) and the script's options.

    """
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument('--quick', action='store_true',
                        help='short run with smaller sizes and fewer repeats')
    parser.add_argument('--json', metavar='PATH', default=None,
                        help='also write the results to this JSON file')
    if add_arguments is not None:
        add_arguments(parser)
    return parser.parse_args(argv)


def run_benchmark(docstring, measure, add_arguments=None, argv=None):
    """
    Run a benchmark script from the command line.

    Parameters
    ----------
    docstring : str
        The script's docstring; its first line is the text of ``--help``.
    measure : callable
        Called with the options (:func:`parse_args`); prints the tables and
        returns the results, a JSON-ready dict, that ``--json`` writes
        (None: nothing to write).
    add_arguments : callable, optional
        Adds the script's own options, as for :func:`parse_args`.
    argv : list of str, optional
        Arguments; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status, 0: a failed measurement raises.

    """
    args = parse_args(docstring.strip().splitlines()[0], add_arguments, argv)
    results = measure(args)
    if results is not None:
        write_json(args.json, results)
    return 0


def best_time(function, repeats, setup=None, clock=time.perf_counter, budget=0.0,
              max_repeats=100):
    """
    Return the shortest duration of several calls of a function.

    The minimum is the figure least disturbed by other work on the machine.

    Parameters
    ----------
    function : callable
        Called with the value ``setup`` returns, or with no argument.
    repeats : int
        Fewest timed calls, >= 1.
    setup : callable, optional
        Called before each timed call, outside the timing.
    clock : callable, optional
        Clock in seconds: ``time.perf_counter`` for wall time,
        ``time.thread_time`` for the CPU time of this thread, which leaves
        out the time the CPU spent on other processes.
    budget : float, optional
        Keep calling until the timed calls add up to this many seconds.
    max_repeats : int, optional
        Most timed calls when ``budget`` asks for more.

    Returns
    -------
    float
        Shortest duration [s].

    """
    best, total, calls = math.inf, 0.0, 0
    while calls < max(1, int(repeats)) or (total < budget and calls < max_repeats):
        args = () if setup is None else (setup(),)
        start = clock()
        function(*args)
        elapsed = clock() - start
        best, total, calls = min(best, elapsed), total + elapsed, calls + 1
    return best


def cpu_time(function, repeats, setup=None, budget=0.0):
    """
    Return the least CPU time of this thread over several calls.

    CPU time leaves out the time the machine gave to other processes, so a
    single-threaded kernel's figure is its cost on one core.

    Parameters
    ----------
    function : callable
        Timed call.
    repeats : int
        Fewest calls.
    setup : callable, optional
        Called before each timed call, outside the timing; its result is
        passed to ``function``.
    budget : float, optional
        Keep calling until the timed calls add up to this many seconds.

    Returns
    -------
    float
        Least CPU time of one call [s].

    """
    return best_time(function, repeats, setup, clock=time.thread_time, budget=budget)


def ratio(value, baseline):
    """
    Return ``value / baseline``, NaN when either is missing or zero.

    Parameters
    ----------
    value, baseline : float or None
        The figure and its baseline, in the same unit.

    Returns
    -------
    float
        The ratio.

    """
    if value is None or baseline is None or baseline == 0.0:
        return math.nan
    return float(value) / float(baseline)


class _Figure:
    """A formatter of a figure that gives ``'-'`` when the figure is missing (None, NaN)."""

    def __init__(self, render):
        self._render = render

    def __call__(self, value):
        if value is None or not math.isfinite(value):
            return '-'
        return self._render(float(value))


def _seconds(value):
    for scale, unit in ((1.0, 's'), (1e-3, 'ms'), (1e-6, 'us')):
        if abs(value) >= scale:
            return f'{value / scale:.3g} {unit}'
    return f'{value / 1e-9:.3g} ns'


format_count = _Figure(lambda value: f'{value:.3g}' if abs(value) < 1e4 else f'{value:.3e}')
"""Format a rate or a count with three significant digits: ``'1.23e+06'``."""

format_ratio = _Figure(lambda value: f'{value:.3g}x')
"""Format a ratio to its baseline: ``'12.3x'``."""

format_seconds = _Figure(_seconds)
"""Format a duration [s] in the unit that suits it: ``'12.3 us'``."""


def print_table(title, headers, rows):
    """
    Print a table as Markdown, so that it can go into the docs as it is.

    Parameters
    ----------
    title : str
        Printed above the table.
    headers : sequence of str
        Column names.
    rows : sequence of sequence
        Cells, converted with ``str``.

    """
    cells = [[str(cell) for cell in row] for row in rows]
    widths = [max([len(header)] + [len(row[i]) for row in cells])
              for i, header in enumerate(headers)]

    def line(values):
        return '| ' + ' | '.join(value.ljust(width)
                                 for value, width in zip(values, widths)) + ' |'

    print(f'\n{title}\n')
    print(line(headers))
    print('| ' + ' | '.join('-' * width for width in widths) + ' |')
    for row in cells:
        print(line(row))
    print(flush=True)


def machine():
    """
    Describe the machine without naming it.

    Returns
    -------
    dict
        ``cpus`` (usable by this process), ``cpu_model``, ``memory_gib``,
        ``python`` and ``load_average`` (1, 5, 15 min) where known.

    """
    model = platform.processor() or None
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as cpuinfo:
            for entry in cpuinfo:
                if entry.startswith('model name'):
                    model = entry.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    memory = None
    try:
        memory = os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2 ** 30
    except (ValueError, OSError, AttributeError):
        pass
    try:
        load = list(os.getloadavg())
    except OSError:
        load = None
    return {'cpus': len(os.sched_getaffinity(0)), 'cpu_model': model,
            'memory_gib': None if memory is None else round(memory, 1),
            'python': platform.python_version(), 'load_average': load}


def write_json(path, results):
    """
    Write a benchmark's results, with the machine description, as JSON.

    Parameters
    ----------
    path : str or None
        Output file; nothing is written when None.
    results : dict
        JSON-ready results.

    """
    if path is None:
        return
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    with open(path, 'w', encoding='utf-8') as output:
        json.dump({'machine': machine(), **results}, output, indent=2, allow_nan=True)
        output.write('\n')
