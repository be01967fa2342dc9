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
(``serialize_cdr`` and ``write`` per message). Bags of 10 s, 30 s and 60 s.

Run ``python bench/identification_speed.py [--quick] [--storage mcap|sqlite3]
[--json PATH]``.
"""

import math
from pathlib import Path
import sys
import tempfile
import time

from benchlib.report import format_ratio, parse_args, print_table, ratio, write_json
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

TARGET_BAG_S = 60.0
SAMPLE_RATE_HZ = 10000.0
START_NS = 1_700_000_000_000_000_000
TOPICS = ('drive_voltage', 'measured_displacement')
FLOAT64 = 'std_msgs/msg/Float64'
METHODS = ('paper', 'nls')

SIZES = {
    False: {'durations': (10.0, 30.0, 60.0), 'repeats': 2},
    True: {'durations': (2.0, 5.0), 'repeats': 1},
}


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
    """
    Write the recording with a plain rosbags loop: the baseline writer.

    Parameters
    ----------
    path : pathlib.Path
        Bag directory to create.
    record : dict
        From :func:`recording`.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.

    """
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
    """
    Read both topics with the package's reader.

    Parameters
    ----------
    path : pathlib.Path
        Bag directory.

    Returns
    -------
    dict
        ``TopicSeries`` by topic.

    """
    return read_float64_topics(path, TOPICS)


def read_plain(path):
    """
    Read both topics with a plain rosbags loop: the baseline reader.

    Parameters
    ----------
    path : pathlib.Path
        Bag directory.

    Returns
    -------
    dict
        ``(stamps [ns], values)`` arrays by topic name in the bag.

    """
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


def bag_size(path):
    """
    Return the size of a bag directory.

    Parameters
    ----------
    path : pathlib.Path
        Bag directory.

    Returns
    -------
    int
        Bytes of all its files.

    """
    return sum(file.stat().st_size for file in path.rglob('*') if file.is_file())


def measure(duration, storage, repeats, folder):
    """
    Write one bag and time everything done with it.

    Parameters
    ----------
    duration : float
        Recording length [s].
    storage : str
        Storage format.
    repeats : int
        Timed repeats of each read and identification.
    folder : str
        Directory for the bags.

    Returns
    -------
    dict
        Wall (and CPU) seconds by operation, message count, bag size, and
        the identification results.

    Raises
    ------
    RuntimeError
        If the two readers disagree.

    """
    record = recording(duration)
    path = Path(folder) / f'bag_{duration:g}s'
    plain_path = Path(folder) / f'plain_{duration:g}s'
    seconds = {}
    seconds['write'] = timed(lambda: write_package(path, record, storage), 1)[:2]
    seconds['write_plain'] = timed(lambda: write_plain(plain_path, record, storage), 1)[:2]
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
    return {'duration_s': duration, 'messages': 2 * record['v'].size,
            'bytes': bag_size(path), 'seconds': seconds, 'results': results}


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


def main(argv=None):
    """
    Run the benchmark and print its tables.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        Exit status.

    """
    def extra(parser):
        parser.add_argument('--storage', choices=tuple(STORAGES), default='mcap',
                            help='storage format of the bags (default: mcap)')

    args = parse_args(__doc__.strip().splitlines()[0], extra, argv)
    sizes = SIZES[args.quick]
    warm_up()
    with tempfile.TemporaryDirectory() as folder:
        runs = [measure(duration, args.storage, sizes['repeats'], folder)
                for duration in sizes['durations']]
    print_tables(runs, args.storage)
    target = {'seconds': TARGET_SECONDS, 'bag_s': TARGET_BAG_S}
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
    write_json(args.json, {'benchmark': 'identification_speed', 'quick': args.quick,
                           'storage': args.storage, 'runs': runs, 'target': target})
    return 0


if __name__ == '__main__':
    sys.exit(main())
