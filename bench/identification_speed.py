"""
Speed of identification from a bag: write, read and identify per method.

A recording of the paper's test drive (60 Hz, 15 V to 105 V, open loop) at
10 kHz through the simulated plant and sensor is written with the package's
writer (``hvi_ros.bags.Float64BagWriter``) as a bag with two Float64 topics,
``drive_voltage`` and ``measured_displacement``: 20 000 messages per second
of recording. Then, best of a few repeats of wall time:

* reading both topics with the package's reader (``read_float64_topics``),
  against a plain rosbags loop (``AnyReader`` and ``deserialize_cdr`` per
  message) reading the same bag;
* identifying from the bag, read included, with the function the CLI uses
  (``identify_bag``) for the methods ``paper`` and ``nls``, and the
  identification alone (``identify``) on the aligned samples.

Writing is timed too, against a plain rosbags writer loop
(``serialize_cdr`` and ``write`` per message). Bags of 10 s, 30 s and 60 s,
and (not with ``--quick``) 200 s: 2 million samples per topic.

Peak memory: each bag is identified once more in a process of its own, as
``hvi-identify`` runs (import, first kernel load, ``identify_bag``), which
reports its peak resident set size (``VmHWM`` on Linux), the same after the
imports and a warm-up identification on 3000 samples (the fixed part), and
the CPU time of ``identify_bag``. With ``--compare DIR`` (a checkout of
another version of the package, e.g. ``git worktree add ../before
COMMIT``) the same process runs that version's ``identify_bag`` on the same
bag, alternating with this one, so that both are measured in one run.

Run ``python bench/identification_speed.py [--quick] [--storage mcap|sqlite3]
[--compare DIR] [--json PATH]``.
"""

import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

from benchlib.report import format_ratio, print_table, ratio, run_benchmark
from hvi_ros.bags import Float64BagWriter, read_float64_topics
from hvi_ros.bags.identify_bag import identify_bag
from hvi_ros.bags.writer import STORAGES
from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.identification import align_zero_order_hold, identify
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST,
)
import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Writer
from rosbags.typesys import get_typestore, Stores

TARGET_SECONDS = 10.0
"""Target: identification of the 60 s bag, read included [s]."""

TARGET_PEAK_MB = 300.0
"""Target: peak memory of identifying 2 million samples per topic [MB]."""

TARGET_BAG_S = 60.0
MEMORY_BAG_S = 200.0
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
SAMPLE_RATE_HZ = 10000.0
START_NS = 1_700_000_000_000_000_000
TOPICS = ('drive_voltage', 'measured_displacement')
FLOAT64 = 'std_msgs/msg/Float64'
METHODS = ('paper', 'nls')

SIZES = {
    False: {'durations': (10.0, 60.0, MEMORY_BAG_S), 'repeats': 1, 'process_repeats': 2},
    True: {'durations': (2.0, 5.0), 'repeats': 1, 'process_repeats': 1},
}

# Run in a process of its own: identify a bag as hvi-identify does and
# print the peak memory, the memory after the imports and a warm-up, and
# the best CPU and wall time of identify_bag.
_PROCESS = """
import json, sys, time
import numpy as np
from hvi_ros.bags.identify_bag import identify_bag
from hvi_ros.core.bouc_wen import simulate_output
from hvi_ros.core.identification import identify
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
def peak_mb():
    # VmHWM starts anew with the process's image (ru_maxrss carries the
    # parent's over an exec).
    with open('/proc/self/status') as status:
        line = next(line for line in status if line.startswith('VmHWM:'))
    return int(line.split()[1]) / 1024.0
v = 60.0 - 45.0 * np.cos(2.0 * np.pi * 60.0 * np.arange(3000) / 1e4)
identify(v, simulate_output(v, CALIBRATED_HYSTERESIS))
fixed = peak_mb()
best = None
for _ in range(int(sys.argv[2])):
    cpu, wall = time.process_time(), time.perf_counter()
    found = identify_bag(sys.argv[1])
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    best = (cpu, wall) if best is None else min(best, (cpu, wall))
print(json.dumps({'peak_mb': peak_mb(), 'fixed_mb': fixed, 'cpu_s': best[0],
                  'wall_s': best[1], 'samples': found.n_samples,
                  'k_v': found.report.result.params.k_v}))
"""


def timed(function, repeats):
    """
    Call a function several times; keep the fastest call.

    Parameters
    ----------
    function : callable
        Called with no argument.
    repeats : int
        Number of calls.

    Returns
    -------
    wall : float
        Wall time of the fastest call [s].
    cpu : float
        CPU time of this process during that call [s].
    result : object
        What that call returned.

    """
    best = (math.inf, math.nan, None)
    for _ in range(max(1, repeats)):
        wall, cpu = time.perf_counter(), time.process_time()
        result = function()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        if wall < best[0]:
            best = (wall, cpu, result)
    return best


def recording(seconds):
    """
    Simulate an open-loop recording of the paper's test drive.

    The drive ``v[k]`` is stamped at ``k / 10 kHz``; the sensor's reading of
    the plant's response to it half a period later, as a recorder receives
    it after the plant and the sensor have run.

    Parameters
    ----------
    seconds : float
        Length of the recording [s].

    Returns
    -------
    dict
        ``t_v``, ``v``, ``t_y``, ``y``: stamps [ns] and values [V, m].

    """
    count = int(round(seconds * SAMPLE_RATE_HZ))
    t = np.arange(count + 1) / SAMPLE_RATE_HZ
    v = PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude'] * np.cos(
        2.0 * math.pi * PAPER_TEST['frequency_hz'] * t)
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                      'none', 'open_loop', v_start=float(v[0]))
    run = run_closed_loop(loop, CALIBRATED_HYSTERESIS.k_v * v + CALIBRATED_HYSTERESIS.y0,
                          1.0 / SAMPLE_RATE_HZ)
    period_ns = int(round(1e9 / SAMPLE_RATE_HZ))
    stamps = START_NS + np.arange(count, dtype=np.int64) * period_ns
    # y_m[k + 1] is the reading of the output after v[k].
    return {'t_v': stamps, 'v': run.v[:count], 't_y': stamps + period_ns // 2,
            'y': run.y_m[1:count + 1]}


def write_package(path, record, storage):
    """
    Write the recording with the package's writer.

    Parameters
    ----------
    path : pathlib.Path
        Bag directory to create.
    record : dict
        From :func:`recording`.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.

    """
    with Float64BagWriter(path, TOPICS, storage=storage) as writer:
        writer.write_many(TOPICS[0], record['t_v'], record['v'])
        writer.write_many(TOPICS[1], record['t_y'], record['y'])


def write_plain(path, record, storage):
    """Write the recording as :func:`write_package` does, with a plain rosbags loop (baseline)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    message = typestore.types[FLOAT64]
    with Writer(path, version=9, storage_plugin=STORAGES[storage]) as writer:
        for topic, stamps, values in ((TOPICS[0], record['t_v'], record['v']),
                                      (TOPICS[1], record['t_y'], record['y'])):
            connection = writer.add_connection('/' + topic, FLOAT64, typestore=typestore)
            for stamp, value in zip(stamps.tolist(), values.tolist()):
                writer.write(connection, stamp,
                             typestore.serialize_cdr(message(data=value), FLOAT64))


def read_package(path):
    """Read both topics of a bag directory with the package's reader: ``TopicSeries`` by topic."""
    return read_float64_topics(path, TOPICS)


def read_plain(path):
    """Read the bag with a plain rosbags loop, the baseline: ``(stamps [ns], values)`` by topic."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    stamps, values = {}, {}
    with AnyReader([path], default_typestore=typestore) as reader:
        for connection, stamp, raw in reader.messages():
            stamps.setdefault(connection.topic, []).append(stamp)
            values.setdefault(connection.topic, []).append(
                typestore.deserialize_cdr(raw, connection.msgtype).data)
    return {topic: (np.array(stamps[topic], dtype=np.int64), np.array(values[topic]))
            for topic in stamps}


def split_identify_bag(path, method):
    """
    Run ``identify_bag`` and note when its reading ends.

    Parameters
    ----------
    path : pathlib.Path
        Bag directory.
    method : str
        Identification method.

    Returns
    -------
    result : BagIdentification
        What ``identify_bag`` returned.
    read_seconds : float
        Wall time from the call to the start of the identification (its
        progress line ``identifying ...``): reading and alignment [s]; NaN
        if no such line came.

    """
    start = time.perf_counter()
    marks = []

    def progress(text):
        if text.startswith('identifying') and not marks:
            marks.append(time.perf_counter())

    result = identify_bag(path, method=method, progress=progress)
    return result, (marks[0] - start) if marks else math.nan


def in_process(bag, repeats, tree=PACKAGE_ROOT):
    """
    Identify a bag in a process of its own and return what it measured.

    Parameters
    ----------
    bag : pathlib.Path
        Bag directory.
    repeats : int
        Timed calls of ``identify_bag`` in that process.
    tree : pathlib.Path, optional
        Checkout of the package whose ``identify_bag`` runs.

    Returns
    -------
    dict
        ``peak_mb`` and ``fixed_mb`` (resident set sizes at the end and
        after the imports and a warm-up [MB]), ``cpu_s`` and ``wall_s``
        (best call), ``samples`` and the identified ``k_v``.

    """
    env = dict(os.environ, PYTHONPATH=str(tree))
    # Run from the bag's folder: with -c the working directory comes first
    # on the import path, and it must not hold another checkout.
    done = subprocess.run([sys.executable, '-c', _PROCESS, str(bag), str(repeats)],
                          env=env, capture_output=True, text=True, check=True, cwd=bag.parent)
    return json.loads(done.stdout.splitlines()[-1])


def bag_size(path):
    """Return the size of a bag directory: the bytes of all its files."""
    return sum(file.stat().st_size for file in path.rglob('*') if file.is_file())


def time_in_this_process(path, record, storage, repeats, folder):
    """
    Write a recording as a bag and time reading and identifying it here.

    Parameters
    ----------
    path, record, storage
        The bag to write, as :func:`write_package` takes them.
    repeats : int
        Timed repeats of each read and identification.
    folder : str
        Directory for the baseline writer's bag.

    Returns
    -------
    dict
        ``seconds``: wall (and CPU) seconds by operation; ``results``: the
        identification of each method.

    Raises
    ------
    RuntimeError
        If the two readers disagree.

    """
    seconds = {}
    seconds['write'] = timed(lambda: write_package(path, record, storage), 1)[:2]
    plain_path = Path(folder) / f'plain_{path.name}'
    seconds['write_plain'] = timed(lambda: write_plain(plain_path, record, storage), 1)[:2]
    shutil.rmtree(plain_path)
    wall, cpu, series = timed(lambda: read_package(path), repeats)
    seconds['read'] = (wall, cpu)
    wall, cpu, plain = timed(lambda: read_plain(path), repeats)
    seconds['read_plain'] = (wall, cpu)
    for topic in TOPICS:
        if not np.array_equal(plain['/' + topic][1], series[topic].values):
            raise RuntimeError(f'the readers disagree on {topic}')
    voltage, displacement = series[TOPICS[0]], series[TOPICS[1]]
    _, v, y = align_zero_order_hold(voltage.t_ns, voltage.values, displacement.t_ns,
                                    displacement.values)
    results = {}
    for method in METHODS:
        seconds[f'identify_{method}'] = timed(lambda: identify(v, y, method=method),
                                              repeats)[:2]
        wall, cpu, (done, split) = timed(lambda: split_identify_bag(path, method), repeats)
        seconds[f'bag_{method}'] = (wall, cpu)
        seconds[f'bag_{method}_read'] = (split, math.nan)
        result = done.report.result
        results[method] = {
            'chosen': done.report.chosen, 'reason': done.report.reason,
            'rms_error_m': result.rms_error_m,
            'k_v_error': result.params.k_v / CALIBRATED_HYSTERESIS.k_v - 1.0,
            'n': result.params.n}
    return {'seconds': seconds, 'results': results}


def measure(duration, storage, repeats, folder, process_repeats=1, compare=None,
            in_this_process=True):
    """
    Write one bag and measure everything done with it.

    Parameters
    ----------
    duration : float
        Recording length [s].
    storage : str
        Storage format.
    repeats : int
        Timed repeats of each read and identification in this process.
    folder : str
        Directory for the bags.
    process_repeats : int, optional
        Timed calls in the process of its own (:func:`in_process`).
    compare : pathlib.Path, optional
        Another checkout of the package, measured the same way.
    in_this_process : bool, optional
        False: only write the bag and measure it in processes of its own.

    Returns
    -------
    dict
        Message count, bag size, ``process`` (and ``compare``): what
        :func:`in_process` measured, and with ``in_this_process`` what
        :func:`time_in_this_process` returns.

    """
    record = recording(duration)
    path = Path(folder) / f'bag_{duration:g}s'
    run = {'duration_s': duration, 'messages': 2 * record['v'].size}
    if in_this_process:
        run.update(time_in_this_process(path, record, storage, repeats, folder))
    else:
        write_package(path, record, storage)
    del record
    processes = {'process': [], 'compare': []}
    # The largest bag is there for its peak memory: one call is enough.
    process_repeats = process_repeats if in_this_process else 1
    # Alternating, so that both versions see the same load on the machine.
    for _ in range(2 if compare else 1):
        processes['process'].append(in_process(path, process_repeats))
        if compare:
            processes['compare'].append(in_process(path, process_repeats, compare))
    run.update({key: min(runs, key=lambda done: done['cpu_s'])
                for key, runs in processes.items() if runs})
    run['bytes'] = bag_size(path)
    shutil.rmtree(path)
    return run


def print_memory_table(runs, compare):
    """
    Print the table of peak memory and CPU time, one process per bag.

    Parameters
    ----------
    runs : list of dict
        From :func:`measure`.
    compare : pathlib.Path or None
        The other checkout, if one was measured.

    """
    rows = []
    for run in runs:
        versions = [('this', run['process'])] + ([('compared', run['compare'])]
                                                 if compare else [])
        for label, process in versions:
            working = process['peak_mb'] - process['fixed_mb']
            row = [f'{run["duration_s"]:g} s', label, f'{process["samples"]:,}',
                   f'{process["peak_mb"]:.0f} MB', f'{process["fixed_mb"]:.0f} MB',
                   f'{working * 2 ** 20 / process["samples"]:.0f} B',
                   f'{process["cpu_s"]:.2f} s', f'{process["wall_s"]:.2f} s']
            if compare:
                row.append(format_ratio(ratio(process['cpu_s'], run['compare']['cpu_s'])))
            rows.append(row)
    print_table('Peak memory and CPU time of identify_bag, each bag in a process of its own '
                '(peak and fixed: resident set size at the end and after the imports and a '
                'warm-up)' + (f'; compared with {compare}' if compare else ''),
                ['recording', 'version', 'samples kept', 'peak', 'fixed',
                 '(peak - fixed) per sample', 'CPU', 'wall']
                + (['CPU vs compared'] if compare else []), rows)


def warm_up():
    """Compile (or load from the cache) every kernel before timing."""
    record = recording(1.0)
    _, v, y = align_zero_order_hold(record['t_v'], record['v'], record['t_y'], record['y'])
    for method in METHODS:
        identify(v, y, method=method)


def print_tables(runs, storage):
    """
    Print the I/O table, the identification table and the growth table.

    Parameters
    ----------
    runs : list of dict
        From :func:`measure`, by increasing duration.
    storage : str
        Storage format of the bags.

    """
    rows = []
    for run in runs:
        s = {key: value[0] for key, value in run['seconds'].items()}
        rows.append([f'{run["duration_s"]:g} s', f'{run["messages"]:,}',
                     f'{run["bytes"] / 1e6:.1f} MB',
                     f'{s["write"]:.2f} s', f'{s["write_plain"]:.2f} s',
                     format_ratio(ratio(s['write_plain'], s['write'])),
                     f'{s["read"]:.2f} s', f'{s["read_plain"]:.2f} s',
                     format_ratio(ratio(s['read_plain'], s['read'])),
                     f'{run["messages"] / s["read"]:.3g}'])
    print_table(f'Bag I/O, {storage} storage (wall time; baselines: plain rosbags loops with '
                'serialize_cdr / deserialize_cdr per message)',
                ['recording', 'messages', 'bag size', 'write (package)', 'write (plain)',
                 'package speed-up', 'read (package)', 'read (plain)', 'package speed-up',
                 'read messages/s'], rows)
    rows = []
    for run in runs:
        s = run['seconds']
        for method in METHODS:
            result = run['results'][method]
            wall, cpu = s[f'bag_{method}']
            rows.append([f'{run["duration_s"]:g} s', method, f'{wall:.2f} s', f'{cpu:.2f} s',
                         f'{s[f"bag_{method}_read"][0]:.2f} s',
                         f'{s[f"identify_{method}"][0]:.2f} s',
                         format_ratio(ratio(wall, s['read_plain'][0])),
                         f'{result["chosen"]}', f'{result["rms_error_m"] * 1e9:.2f} nm',
                         f'{result["k_v_error"]:+.2%}'])
    print_table('Identification from the bag with identify_bag (read included; ratio to the '
                'plain rosbags read of the same bag)',
                ['recording', 'method', 'identify_bag wall', 'CPU', 'of which read + align',
                 'identify alone (separate call)', 'vs plain read', 'chosen', 'output RMS error',
                 'k_v vs plant'], rows)
    first = runs[0]
    rows = []
    for run in runs:
        row = [f'{run["duration_s"]:g} s']
        for key in ('read', 'bag_paper', 'bag_nls'):
            per_message = run['seconds'][key][0] / run['messages']
            base = first['seconds'][key][0] / first['messages']
            row += [f'{per_message * 1e6:.2f} us', format_ratio(ratio(per_message, base))]
        rows.append(row)
    print_table(f'Cost per message against bag length (ratio to the '
                f'{first["duration_s"]:g} s bag)',
                ['recording', 'read', 'ratio', 'identify_bag paper', 'ratio',
                 'identify_bag nls', 'ratio'], rows)


def _options(parser):
    parser.add_argument('--storage', choices=tuple(STORAGES), default='mcap',
                        help='storage format of the bags (default: mcap)')
    parser.add_argument('--compare', metavar='DIR', type=Path, default=None,
                        help='another checkout of the package to measure alongside')


def _measure(args):
    """Time writing, reading and identifying the bags; print the tables."""
    sizes = SIZES[args.quick]
    warm_up()
    with tempfile.TemporaryDirectory() as folder:
        runs = [measure(duration, args.storage, sizes['repeats'], folder,
                        sizes['process_repeats'], args.compare,
                        in_this_process=duration != MEMORY_BAG_S)
                for duration in sizes['durations']]
    print_tables([run for run in runs if run['duration_s'] != MEMORY_BAG_S], args.storage)
    print_memory_table(runs, args.compare)
    target = {'seconds': TARGET_SECONDS, 'bag_s': TARGET_BAG_S, 'peak_mb': TARGET_PEAK_MB}
    full = [run for run in runs if run['duration_s'] == TARGET_BAG_S]
    if full:
        for method in METHODS:
            wall = full[0]['seconds'][f'bag_{method}'][0]
            target[method] = wall < TARGET_SECONDS
            print(f'Target: identification of the {TARGET_BAG_S:g} s bag, read included, '
                  f'< {TARGET_SECONDS:g} s ({method}): '
                  f'{"MET" if target[method] else "NOT MET"} ({wall:.2f} s)')
    else:
        print(f'Target: not evaluated (no {TARGET_BAG_S:g} s bag in this run)')
    largest = [run for run in runs if run['duration_s'] == MEMORY_BAG_S]
    if largest:
        peak = largest[0]['process']['peak_mb']
        target['memory'] = peak <= TARGET_PEAK_MB
        print(f'Target: peak memory for {largest[0]["process"]["samples"]:,} samples per topic '
              f'<= {TARGET_PEAK_MB:g} MB: {"MET" if target["memory"] else "NOT MET"} '
              f'({peak:.0f} MB)')
    return {'benchmark': 'identification_speed', 'quick': args.quick,
            'storage': args.storage, 'runs': runs, 'target': target}


if __name__ == '__main__':
    sys.exit(run_benchmark(__doc__, _measure, _options))
