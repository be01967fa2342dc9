"""
Real-time hygiene: garbage collection, allocations, CPU affinity and priority of the loop.

The whole loop (the five loop nodes) runs in one process, in
``time_mode: realtime`` at ``--rate`` (the compensator triggered), on the
EventsExecutor, as ``one_process`` runs it. The benchmark starts it once per
setting and interleaves the settings over ``--rounds`` rounds, so every
setting sees the same noisy machine:

* ``gc default``: CPython's automatic collection, as before the runtime kept it out of the
  samples;
* ``gc at idle``: what every node process does now
  (:func:`hvi_ros.ros.sample_loop.settle_garbage` after start-up, then
  :func:`~hvi_ros.ros.sample_loop.collect_at_idle` after each sample);
* ``+ cpu_affinity``: the same, pinned to one CPU (``--cpu``);
* ``+ realtime_priority``: pinned and SCHED_FIFO (``--priority``), if the OS allows it.

Figures, for the hybrid controller's clocked sample: the interval between
wake-ups (jitter = abs(interval - period): p99, p99.9, max; late: over 1.5
periods), the duration of its sample path (``Stage._run``: the law and the
publication), and every garbage collection of the process: how many, how
long, and how many ran inside a sample path. Then, per setting, the
controller's sample path is called ``--calls`` times outside the executor:
``sys.getallocatedblocks()`` gives the memory blocks it leaves behind per
sample, and ``tracemalloc`` the peak of what one sample allocates.

Run ``python bench/rt_hygiene.py [--quick] [--rate 1000] [--rounds 2]
[--duration 15] [--json PATH]``; the ROS domain is ``HVI_BENCH_DOMAIN_ID``
(see ``benchlib.ros``).
"""

import gc
import json
import os
import subprocess
import sys
import time
import tracemalloc

from benchlib.report import print_table, run_benchmark
from benchlib.ros import bench_environment, percentile, skipped

SETTINGS = {
    'gc default': {'gc': 'default', 'pin': False, 'fifo': False},
    'gc at idle': {'gc': 'idle', 'pin': False, 'fifo': False},
    '+ cpu_affinity': {'gc': 'idle', 'pin': True, 'fifo': False},
    '+ realtime_priority': {'gc': 'idle', 'pin': True, 'fifo': True},
}
"""The settings, in the order each round runs them."""

SIZES = {False: {'duration': 15.0, 'warmup': 2.0, 'calls': 2000},
         True: {'duration': 4.0, 'warmup': 1.0, 'calls': 500}}


def _child(options):
    """Run the loop in this process with one setting; print the figures as JSON."""
    from hvi_ros.core._jit import use_python_kernels
    from hvi_ros.ros import sample_loop, stage
    from hvi_ros.ros.executors import make_executor
    from hvi_ros.ros.registry import LOOP_NODES, stage_class
    import rclpy
    from rclpy.parameter import Parameter

    if options['gc'] == 'default':  # as before: no collection of the runtime's own
        sample_loop.collect_at_idle = stage.collect_at_idle = lambda: None

    rclpy.init()
    use_python_kernels()
    rate = options['rate']
    shared = {'time_mode': 'realtime', 'sample_rate_hz': rate, 'diagnostics_period_s': 1.0,
              'cpu_affinity': options['cpu'] if options['pin'] else '',
              'realtime_priority': options['priority'] if options['fifo'] else 0}
    record = {'wakes': [], 'runs': [], 'gc': [], 'in_run': False, 'on': True}
    controller_class = stage_class('hybrid_controller')

    class Timed(controller_class):
        """The controller, with its wake-ups and sample paths timed."""

        def _on_sample(self, index, now_ns):
            record['wakes'].append(time.perf_counter_ns())
            super()._on_sample(index, now_ns)

        def _run(self, x):
            if not record['on']:
                return super()._run(x)
            record['in_run'] = True
            start = time.perf_counter_ns()
            super()._run(x)
            record['runs'].append(time.perf_counter_ns() - start)
            record['in_run'] = False

    gc_start = []

    def on_gc(phase, info):
        if phase == 'start':
            gc_start[:] = [time.perf_counter_ns(), record['in_run']]
        elif gc_start:
            record['gc'].append((info['generation'], time.perf_counter_ns() - gc_start[0],
                                 gc_start[1]))

    nodes = []
    for name in LOOP_NODES:
        values = dict(shared, **({'time_mode': 'triggered'}
                                 if name == 'feedforward_compensator' else {}))
        cls = Timed if name == 'hybrid_controller' else stage_class(name)
        nodes.append(cls(parameter_overrides=[Parameter(key, value=value)
                                              for key, value in values.items()]))
    executor = make_executor('events')
    for node in nodes:
        executor.add_node(node)
    if options['gc'] == 'idle':
        sample_loop.settle_garbage()

    def spin(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)

    spin(options['warmup'])
    for key in ('wakes', 'runs', 'gc'):
        record[key] = []
    collections = [stats['collections'] for stats in gc.get_stats()]
    gc.callbacks.append(on_gc)
    spin(options['duration'])
    gc.callbacks.remove(on_gc)
    # CPython's own counts, a check of the callback's.
    collections = [stats['collections'] - count
                   for stats, count in zip(gc.get_stats(), collections)]
    record['on'] = False
    controller = nodes[-1]
    executor.remove_node(controller)  # its clock stops waking it: the calls are the samples
    result = {'wakes': record['wakes'], 'runs': record['runs'], 'gc': record['gc'],
              'collections': collections, 'forced': _forced_collections(),
              'scheduler': os.sched_getscheduler(0), 'cpus': sorted(os.sched_getaffinity(0)),
              'allocations': _allocations(controller, options['calls'])}
    for node in nodes:
        if node is not controller:
            executor.remove_node(node)
        node.destroy_node()
    rclpy.try_shutdown()
    print(json.dumps(result))


def _forced_collections():
    """Time a young and a full collection, as one that did come would pause [s]."""
    times = []
    for generation in (0, 2):
        start = time.perf_counter()
        gc.collect(generation)
        times.append(time.perf_counter() - start)
    return times


def _allocations(controller, calls):
    """Call the controller's sample path ``calls`` times; what it allocates and keeps."""
    def sample(index):
        controller._run(controller._sample_now(index, time.monotonic_ns()))

    for index in range(100):  # warm caches, as the loop had
        sample(index)
    gc.collect()
    before = sys.getallocatedblocks()
    for index in range(calls):
        sample(index)
    kept = (sys.getallocatedblocks() - before) / calls
    tracemalloc.start()
    peaks = []
    for index in range(calls):
        tracemalloc.reset_peak()
        current = tracemalloc.get_traced_memory()[0]
        sample(index)
        peaks.append(tracemalloc.get_traced_memory()[1] - current)
    tracemalloc.stop()
    return {'blocks_kept_per_sample': kept, 'peak_bytes_median': percentile(peaks, 50.0),
            'peak_bytes_max': max(peaks)}


def _run_setting(env, setting, args, sizes):
    options = {**SETTINGS[setting], 'rate': args.rate, 'cpu': args.cpu,
               'priority': args.priority, **sizes}
    process = subprocess.run([sys.executable, os.path.abspath(__file__), '--child',
                              json.dumps(options)], env=dict(env), capture_output=True,
                             text=True, timeout=sizes['duration'] * 4 + 120)
    lines = [line for line in process.stdout.splitlines() if line.startswith('{')]
    if process.returncode != 0 or not lines:
        raise RuntimeError(f'{setting}: the loop failed\n{process.stderr[-3000:]}')
    return json.loads(lines[-1])


def _summary(runs, rate):
    period_s = 1.0 / rate
    intervals = [(b - a) * 1e-9 for run in runs for a, b in zip(run['wakes'], run['wakes'][1:])]
    jitter = [abs(interval - period_s) for interval in intervals]
    paths = [ns * 1e-9 for run in runs for ns in run['runs']]
    pauses = [(generation, ns * 1e-9, inside) for run in runs for generation, ns, inside
              in run['gc']]
    inside = [seconds for _, seconds, within in pauses if within]
    seconds = sum(len(run['wakes']) for run in runs) / rate
    return {
        'samples': len(intervals) + len(runs), 'jitter_p99': percentile(jitter, 99.0),
        'jitter_p999': percentile(jitter, 99.9), 'jitter_max': max(jitter),
        'late': sum(1 for interval in intervals if interval > 1.5 * period_s),
        'path_median': percentile(paths, 50.0), 'path_p999': percentile(paths, 99.9),
        'path_max': max(paths), 'gc_per_s': len(pauses) / seconds,
        'gc_median': percentile([s for _, s, _ in pauses] or [0.0], 50.0),
        'gc_max': max([s for _, s, _ in pauses], default=0.0),
        'gc_in_path': len(inside), 'gc_in_path_max': max(inside, default=0.0),
        'gc_by_generation': [sum(1 for g, _, _ in pauses if g == k) for k in range(3)],
        'gc_counted_by_cpython': [sum(run['collections'][k] for run in runs) for k in range(3)],
        'forced_young': percentile([run['forced'][0] for run in runs], 50.0),
        'forced_full': percentile([run['forced'][1] for run in runs], 50.0),
        'fifo': all(run['scheduler'] == os.SCHED_FIFO for run in runs),
        'cpus': runs[0]['cpus'], 'allocations': runs[-1]['allocations'],
    }


def _ms(seconds):
    return f'{seconds * 1e3:.3f} ms'


def _measure(args):
    skip = skipped('rt_hygiene')
    if skip:
        return skip
    sizes = dict(SIZES[args.quick])
    sizes['duration'] = args.duration or sizes['duration']
    env = bench_environment()
    runs = {setting: [] for setting in SETTINGS}
    load = [os.getloadavg()]
    for _ in range(args.rounds):
        for setting in SETTINGS:
            runs[setting].append(_run_setting(env, setting, args, sizes))
    load.append(os.getloadavg())
    results = {setting: _summary(value, args.rate) for setting, value in runs.items()}
    print(f'load average (1, 5, 15 min) before {load[0]}, after {load[1]}')
    print_table(
        f"The controller's clocked samples at {args.rate:g} Hz, whole loop in one process, "
        f'{args.rounds} rounds of {sizes["duration"]:g} s per setting',
        ['setting', 'samples', 'p99 jitter', 'p99.9 jitter', 'max jitter', 'late',
         'sample path median', 'p99.9', 'max', 'FIFO', 'CPUs'],
        [[setting, r['samples'], _ms(r['jitter_p99']), _ms(r['jitter_p999']),
          _ms(r['jitter_max']), r['late'], _ms(r['path_median']), _ms(r['path_p999']),
          _ms(r['path_max']), 'yes' if r['fifo'] else 'no', ','.join(map(str, r['cpus']))]
         for setting, r in results.items()])
    print_table(
        'Garbage collections of the loop process',
        ['setting', 'per second', 'by generation 0/1/2', 'CPython counted',
         'median pause', 'longest pause', 'inside a sample path', 'longest inside',
         'a young one, forced', 'a full one, forced'],
        [[setting, f'{r["gc_per_s"]:.2f}', '/'.join(map(str, r['gc_by_generation'])),
          '/'.join(map(str, r['gc_counted_by_cpython'])),
          _ms(r['gc_median']), _ms(r['gc_max']), r['gc_in_path'], _ms(r['gc_in_path_max']),
          _ms(r['forced_young']), _ms(r['forced_full'])]
         for setting, r in results.items()])
    print_table(
        f"Allocations of the controller's sample path, {sizes['calls']} calls",
        ['setting', 'blocks kept per sample', 'peak bytes of a sample, median', 'max'],
        [[setting, f'{r["allocations"]["blocks_kept_per_sample"]:.3f}',
          f'{r["allocations"]["peak_bytes_median"]:.0f}',
          r['allocations']['peak_bytes_max']] for setting, r in results.items()])
    return {'benchmark': 'rt_hygiene', 'quick': args.quick, 'rate_hz': args.rate,
            'rounds': args.rounds, 'sizes': sizes, 'load_average': load, 'results': results}


def _options(parser):
    parser.add_argument('--rate', type=float, default=1000.0, help='sample rate [Hz]')
    parser.add_argument('--rounds', type=int, default=2, help='rounds over the settings')
    parser.add_argument('--duration', type=float, default=None,
                        help='recording time per setting and round [s]')
    parser.add_argument('--cpu', default='1', help='cpu_affinity of the pinned settings')
    parser.add_argument('--priority', type=int, default=80,
                        help='realtime_priority of the FIFO setting')


if __name__ == '__main__':
    if len(sys.argv) == 3 and sys.argv[1] == '--child':
        sys.exit(_child(json.loads(sys.argv[2])))
    sys.exit(run_benchmark(__doc__, _measure, _options))
