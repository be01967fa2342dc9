"""
Real-time loop: rate, period jitter, CPU and latency of the nodes on their sample clocks.

For each rate (1 kHz and 5 kHz) the nodes run in ``time_mode: realtime`` at
``sample_rate_hz``, on the EventsExecutor (the nodes' default):

* **period**: the hybrid controller with the plant simulator and the
  displacement sensor (a constant setpoint from this process), as three
  processes and as one (``one_process``); the full graph (reference
  generator and feedforward compensator as well), these three up to 1 kHz,
  the rate of their target; and the controller alone, fed
  ``measured_displacement`` at 1 kHz by a publisher in another process.
  A monitor in this process receives ``drive_voltage`` and keeps the arrival
  times. Figures: achieved rate, median interval, jitter (the deviation of
  an interval from the period: p99 and max), late intervals (longer than
  1.5 periods) and the deficit of messages against the elapsed periods; the
  CPU each node process uses, from ``/proc``.
* **latency**: plant simulator, displacement sensor (its output moved to
  another topic) and the controller in ``pi`` mode with ``p = 1``, ``i = 0``;
  a probe in this process publishes the setpoint once and then steps
  ``measured_displacement`` between two levels at random moments, and times
  the first ``drive_voltage`` that reflects each step: the latency from a
  sensor sample to the drive voltage as the plant receives it.

Baselines, measured in the same run: a bare rclpy timer at the same rate on
the EventsExecutor in a process of its own that publishes a Float64 per
tick (its intervals as received by the same monitor, and as stamped inside
its callback), and for the latency an EventsExecutor ping-pong round trip
(RTT) plus half a period (the mean wait for the next tick).

Run ``python bench/realtime.py [--quick] [--rates 1000,5000] [--json PATH]``;
the ROS domain is ``HVI_BENCH_DOMAIN_ID`` (see ``benchlib.ros``).
"""

import json
import math
import os
import random
import sys
import tempfile
import time

from benchlib.cpu_profile import CPU_PROFILE, profile_split
from benchlib.report import format_ratio, print_table, ratio, run_benchmark
from benchlib.ros import (
    children_cpu_seconds, enter_bench_domain, interval_stats, percentile,
    round_trip, skipped, start_role, stop_process, TIMER_TOPIC,
)
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

TARGETS = {'rate_hz': 1000.0, 'alone_rate_hz': 5000.0, 'rate_fraction': 0.99,
           'jitter_vs_timer': 1.5, 'cores_per_node': 0.1}
"""Targets: at 1 kHz, the controller with plant and sensor at >= 0.99 of the rate, with a
p99 jitter of the drive as received at most 1.5 times the bare timer's, every node at
most 0.1 cores; at 5 kHz the controller alone at >= 0.99 of the rate."""

V_START = 15.0
# Latency probe: measured levels that make the pi law (p = 1, i = 0) drive
# 50 V and 10 V for a setpoint of k_v 60 V; the threshold tells them apart.
PROBE_SETPOINT_V, PROBE_LEVELS_V, PROBE_THRESHOLD_V = 60.0, (10.0, 50.0), 30.0
PROBE_GAP_S = (0.02, 0.03)

SIZES = {
    False: {'duration': 5.0, 'warmup': 1.0, 'round_trips': 2000},
    True: {'duration': 3.0, 'warmup': 0.5, 'round_trips': 500},
}


class Bench:
    """
    What every run of this benchmark works with.

    Parameters
    ----------
    env : mapping
        Environment of the processes the runs start.
    node : rclpy.node.Node
        Node of this process for monitors, probes and inputs.
    executor : rclpy.executors.Executor
        Executor of ``node``.
    sizes : dict
        ``duration`` (recording window) and ``warmup`` [s].

    """

    def __init__(self, env, node, executor, sizes):
        self.env, self.node, self.executor, self.sizes = env, node, executor, sizes

    def spin_for(self, seconds):
        """Spin this process's node for a while [s]."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_for(self, condition, timeout, what):
        """Spin until ``condition()`` holds; raise RuntimeError naming ``what`` after timeout."""
        end = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > end:
                raise RuntimeError(f'timed out waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)


class Monitor:
    """
    Arrival times of a Float64 topic, received in this process.

    Parameters
    ----------
    node : rclpy.node.Node
        Node of this process to subscribe with.
    topic : str
        Topic name.

    """

    def __init__(self, node, topic):
        from hvi_ros.ros.qos import subscription_qos

        self.times = []
        self.count = 0
        self.recording = False
        self._node = node
        self._subscription = node.create_subscription(Float64, topic, self._on_message,
                                                      subscription_qos('realtime'))

    def close(self):
        """Remove the subscription."""
        self._node.destroy_subscription(self._subscription)

    def _on_message(self, msg):
        self.count += 1
        if self.recording:
            self.times.append(time.perf_counter())

    @property
    def publishers(self):
        """Return the number of matched publishers of the topic."""
        return self._subscription.get_publisher_count()

    def record(self, bench):
        """
        Record the arrivals over the recording window of a benchmark.

        Parameters
        ----------
        bench : Bench
            Spins the monitor's node for ``sizes['duration']``.

        Returns
        -------
        list of float
            Arrival times [s].

        """
        self.times, self.recording = [], True
        bench.spin_for(bench.sizes['duration'])
        self.recording = False
        return list(self.times)


def bare_timer(bench, rate):
    """
    Run the baseline: a bare rclpy timer in its own process.

    Parameters
    ----------
    bench : Bench
        The benchmark's environment, node and sizes.
    rate : float
        Timer rate [Hz].

    Returns
    -------
    dict
        ``received``: :func:`interval_stats` of the arrivals; ``inside``:
        the same of the callback stamps inside the timer process; ``cpu``:
        CPU cores it used over the window.

    """
    monitor = Monitor(bench.node, TIMER_TOPIC)
    total = bench.sizes['warmup'] + bench.sizes['duration'] + 0.5
    process = start_role(bench.env, 'timer', '--rate', str(rate), '--duration', str(total),
                         '--executor', 'events')
    try:
        times, cpu = _monitor_window(bench, monitor, {'timer': '--role timer'},
                                     'the bare timer')
        output, _ = process.communicate(timeout=30.0)
    finally:
        stop_process(process)
        monitor.close()
    inside = json.loads([line for line in output.splitlines() if line.startswith('{')][-1])
    return {'received': interval_stats(times, 1.0 / rate), 'inside': inside,
            'cpu': cpu['timer']}


def _check_running(processes):
    failed = {name: process for name, process in processes.items()
              if process.returncode is not None}
    if failed:
        logs = '\n'.join(f'--- {name}\n{process.stderr()[-1500:]}'
                         for name, process in failed.items())
        raise RuntimeError(f'nodes exited: {", ".join(failed)}\n{logs}')


def _common(rate):
    return {'time_mode': 'realtime', 'sample_rate_hz': float(rate)}


MINIMAL_GRAPH = ('plant_simulator', 'displacement_sensor', 'hybrid_controller')
"""Nodes of the minimal period run; this process gives the setpoint."""


def period_run(bench, rate, full, one_process=False, profiled=None):
    """
    Run the real-time graph and time the drive voltage as received.

    Parameters
    ----------
    bench : Bench
        The benchmark's environment, node (the monitor's) and sizes.
    rate : float
        Sample rate of every node [Hz].
    full : bool
        All five nodes; otherwise :data:`MINIMAL_GRAPH`, with a constant
        setpoint published once by this process (the controller then uses
        the linear voltage in place of the missing feedforward).
    one_process : bool, optional
        Whether the nodes share one process.
    profiled : str, optional
        A node (not in one process) to run under the CPU-time profiler
        (``benchlib/cpu_profile.py``) for its whole life.

    Returns
    -------
    dict
        ``received``: :func:`interval_stats` of the arrivals; ``cpu``: CPU
        cores used by each node process over the window; with ``profiled``,
        ``profile``: :func:`benchlib.cpu_profile.profile_split` per drive
        voltage received, and ``profiled``.

    """
    from hvi_ros.ros.graph_processes import GRAPH_NODES, NodeProcess, start_graph
    from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS

    names = GRAPH_NODES if full else MINIMAL_GRAPH
    common = _common(rate)
    parameters = {name: dict(common) for name in names}
    parameters['feedforward_compensator'] = {'time_mode': 'realtime',
                                             'initial_voltage': V_START}
    for name in ('plant_simulator', 'hybrid_controller'):
        parameters[name]['initial_voltage'] = V_START
    node = bench.node
    monitor = Monitor(node, 'drive_voltage')
    setpoint = None
    if not full:
        # Transient local: the controller receives it whenever it matches.
        setpoint = node.create_publisher(Float64, 'displacement_setpoint', LOOP_PUBLISHER_QOS)
        setpoint.publish(Float64(data=CALIBRATED_HYSTERESIS.k_v * PROBE_SETPOINT_V
                                 + CALIBRATED_HYSTERESIS.y0))
    folder = tempfile.TemporaryDirectory()
    profile_path = os.path.join(folder.name, 'node.prof')
    nodes = start_graph(bench.env, parameters=parameters, one_process=one_process,
                        nodes=[name for name in names if name != profiled])
    if profiled is not None:
        # SIGINT ends the node cleanly, so the profiler writes its output.
        nodes[profiled] = NodeProcess(profiled, bench.env, parameters=parameters[profiled],
                                      python_options=(CPU_PROFILE, profile_path))
    try:
        times, cpu = _monitor_window(bench, monitor, _markers(
            ['one_process'] if one_process else names), 'the hybrid controller')
        _check_running(nodes)
        count = monitor.count
    finally:
        for process in nodes.values():
            process.stop()
            process.close()
        monitor.close()
        if setpoint is not None:
            node.destroy_publisher(setpoint)
    result = {'received': interval_stats(times, 1.0 / rate), 'cpu': cpu}
    if profiled is not None:
        result.update(profiled=profiled, profile=profile_split(profile_path, profiled, count))
    folder.cleanup()
    return result


def _markers(processes):
    """Return the command-line marker of each node process, by name."""
    from hvi_ros.ros.graph_processes import node_marker

    return {name: node_marker(name) for name in processes}


def _monitor_window(bench, monitor, markers, what):
    """Record the monitored arrivals over the window; return them and each process's cores."""
    bench.wait_for(lambda: monitor.publishers >= 1, 60.0, what)
    bench.spin_for(bench.sizes['warmup'])
    cpu_start, wall_start = children_cpu_seconds(markers.values()), time.monotonic()
    times = monitor.record(bench)
    cpu_end = children_cpu_seconds(markers.values())
    wall = time.monotonic() - wall_start
    return times, {name: (cpu_end.get(marker, math.nan) - cpu_start.get(marker, math.nan))
                   / wall for name, marker in markers.items()}


FEED_RATE_HZ = 1000.0
"""Rate of the measurements that feed the controller alone [Hz]."""


def alone_run(bench, rate):
    """
    Run the controller alone, fed measurements by a publisher in another process.

    Parameters
    ----------
    bench : Bench
        The benchmark's environment, node (monitor and setpoint) and sizes.
    rate : float
        Sample rate of the controller [Hz].

    Returns
    -------
    dict
        As :func:`period_run`.

    """
    from hvi_ros.ros.graph_processes import NodeProcess
    from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS

    node, sizes = bench.node, bench.sizes
    level = CALIBRATED_HYSTERESIS.k_v * PROBE_SETPOINT_V + CALIBRATED_HYSTERESIS.y0
    monitor = Monitor(node, 'drive_voltage')
    setpoint = node.create_publisher(Float64, 'displacement_setpoint', LOOP_PUBLISHER_QOS)
    setpoint.publish(Float64(data=level))
    total = 60.0 + sizes['warmup'] + sizes['duration']
    feeder = start_role(bench.env, 'timer', '--rate', str(FEED_RATE_HZ), '--duration',
                        str(total), '--topic', 'measured_displacement', '--value', repr(level))
    controller = NodeProcess('hybrid_controller', bench.env, parameters={
        **_common(rate), 'initial_voltage': V_START})
    try:
        times, cpu = _monitor_window(bench, monitor, _markers(['hybrid_controller']),
                                     'the hybrid controller')
        _check_running({'hybrid_controller': controller})
    finally:
        controller.stop()
        controller.close()
        stop_process(feeder)
        monitor.close()
        node.destroy_publisher(setpoint)
    return {'received': interval_stats(times, 1.0 / rate), 'cpu': cpu}


class Probe:
    """
    Steps the measured displacement and times the drive's response.

    Parameters
    ----------
    node : rclpy.node.Node
        Node of this process to publish and subscribe with.

    """

    def __init__(self, node):
        from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS, subscription_qos

        self._node = node
        self._setpoint = node.create_publisher(Float64, 'displacement_setpoint',
                                               LOOP_PUBLISHER_QOS)
        self._measured = node.create_publisher(Float64, 'measured_displacement',
                                               LOOP_PUBLISHER_QOS)
        self._drive = node.create_subscription(Float64, 'drive_voltage', self._on_drive,
                                               subscription_qos('realtime'))
        self._pending = None
        self.latencies = []
        self.lost = 0

    def close(self):
        """Remove the probe's publishers and subscription."""
        self._node.destroy_publisher(self._setpoint)
        self._node.destroy_publisher(self._measured)
        self._node.destroy_subscription(self._drive)

    def connected(self):
        """Tell whether the controller has matched all three topics."""
        return (self._setpoint.get_subscription_count() >= 1
                and self._measured.get_subscription_count() >= 1
                and self._drive.get_publisher_count() >= 1)

    def _on_drive(self, msg):
        if self._pending is not None and (msg.data > PROBE_THRESHOLD_V) == self._pending[1]:
            self.latencies.append(time.perf_counter() - self._pending[0])
            self._pending = None

    def run(self, executor, duration):
        """
        Step the measurement at random moments for a while.

        Parameters
        ----------
        executor : rclpy.executors.Executor
            Executor of the probe's node.
        duration : float
            How long [s].

        """
        k_v = CALIBRATED_HYSTERESIS.k_v
        message = Float64()
        message.data = k_v * PROBE_SETPOINT_V + CALIBRATED_HYSTERESIS.y0
        self._setpoint.publish(message)
        generator = random.Random(0)
        level = 0
        end = time.monotonic() + duration
        next_step = time.monotonic() + generator.uniform(*PROBE_GAP_S)
        while time.monotonic() < end:
            if time.monotonic() >= next_step:
                if self._pending is not None:
                    self.lost += 1
                level = 1 - level
                message.data = k_v * PROBE_LEVELS_V[level] + CALIBRATED_HYSTERESIS.y0
                # The drive is k_v-scaled setpoint minus measurement: the
                # low measured level gives the high drive.
                self._pending = (time.perf_counter(), level == 0)
                self._measured.publish(message)
                next_step = time.monotonic() + generator.uniform(*PROBE_GAP_S)
            executor.spin_once(timeout_sec=max(0.0, min(0.001, next_step - time.monotonic())))


def latency_run(bench, rate):
    """
    Measure the latency from a measured displacement to the drive voltage.

    Parameters
    ----------
    bench, rate
        The benchmark (its node holds the probe) and the nodes' sample rate
        [Hz], as for :func:`period_run`.

    Returns
    -------
    dict
        ``count``, ``median``, ``p99`` and ``max`` latency [s] and ``lost``,
        steps whose response did not come before the next step.

    """
    from hvi_ros.ros.graph_processes import NodeProcess

    common = _common(rate)
    controller = {**common, 'mode': 'pi', 'p': 1.0, 'i': 0.0, 'initial_voltage': 0.0,
                  'sensor_timeout_s': 1.0}
    env = bench.env
    processes = {
        'plant_simulator': NodeProcess('plant_simulator', env, parameters=dict(common)),
        'displacement_sensor': NodeProcess(
            'displacement_sensor', env, parameters=dict(common),
            remaps=[('measured_displacement', 'measured_displacement_unused')]),
        'hybrid_controller': NodeProcess('hybrid_controller', env, parameters=controller),
    }
    probe = Probe(bench.node)
    try:
        bench.wait_for(probe.connected, 60.0, 'the hybrid controller')
        bench.spin_for(bench.sizes['warmup'])
        probe.run(bench.executor, bench.sizes['duration'])
        _check_running(processes)
    finally:
        for process in processes.values():
            process.stop()
            process.close()
        probe.close()
    values = probe.latencies
    return {'count': len(values), 'median': percentile(values, 50.0),
            'p99': percentile(values, 99.0), 'max': max(values) if values else None,
            'lost': probe.lost}


def _ms(value):
    return '-' if value is None else f'{value * 1e3:.3f} ms'


PERIOD_RUNS = (('minimal', 'controller with plant and sensor, 3 processes'),
               ('minimal_one', 'controller with plant and sensor, 1 process'),
               ('graph', 'controller in the full graph, 5 processes'),
               ('alone', 'controller alone, fed by another process'))
"""Period runs: key and name."""


def print_tables(results, rtt):
    """
    Print the period, latency and CPU tables.

    Parameters
    ----------
    results : dict
        By rate: ``timer``, the :data:`PERIOD_RUNS` and ``latency`` results.
    rtt : dict
        Ping-pong statistics [s].

    """
    rows = []
    for rate, result in results.items():
        period = 1.0 / rate
        sources = (('bare timer, received', result['timer']['received']),
                   ('bare timer, inside its callback', result['timer']['inside']),
                   *((f'{name}, received', result[key]['received'])
                     for key, name in PERIOD_RUNS if key in result))
        baseline = result['timer']['received']['jitter_p99']
        for name, stats in sources:
            rows.append([f'{rate:g} Hz', name, f'{stats["rate"]:.0f} Hz',
                         format_ratio(ratio(stats['rate'], rate)), _ms(stats['median']),
                         _ms(stats['jitter_p99']),
                         f'{ratio(stats["jitter_p99"], period):.0%}',
                         format_ratio(ratio(stats['jitter_p99'], baseline)),
                         _ms(stats['jitter_max']), stats['late'], stats['deficit']])
    print_table('Period of the drive voltage (jitter = abs(interval - period)); baseline: a bare '
                'EventsExecutor timer',
                ['rate', 'source', 'achieved', 'vs nominal', 'median interval', 'p99 jitter',
                 'p99 jitter / period', 'vs bare timer received', 'max jitter',
                 'late (> 1.5 periods)', 'deficit'], rows)
    rows = []
    for rate, result in results.items():
        latency = result['latency']
        baseline = rtt['median'] + 0.5 / rate
        rows.append([f'{rate:g} Hz', latency['count'], _ms(latency['median']),
                     _ms(latency['p99']), _ms(latency['max']), _ms(baseline),
                     format_ratio(ratio(latency['median'], baseline)), latency['lost']])
    print_table(f'Latency from a measured displacement to the drive voltage received '
                f'(baseline: median EventsExecutor RTT {rtt["median"] * 1e3:.3f} ms + half a '
                'period)',
                ['rate', 'steps', 'median', 'p99', 'max', 'baseline', 'median vs baseline',
                 'no response before the next step'], rows)
    columns = [(rate, key) for rate in results for key, _ in PERIOD_RUNS if key in results[rate]]
    names = list(dict.fromkeys(name for rate, key in columns
                               for name in results[rate][key]['cpu']))
    rows = [[name] + [f'{results[rate][key]["cpu"][name]:.3f}'
                      if name in results[rate][key]['cpu'] else '-' for rate, key in columns]
            for name in names]
    rows.append(['baseline: bare timer process'] + [f'{results[rate]["timer"]["cpu"]:.3f}'
                                                    for rate, key in columns])
    print_table('CPU used by each node process during the period runs [cores]',
                ['process'] + [f'{rate:g} Hz, {key}' for rate, key in columns], rows)


def targets(results):
    """
    Check the targets against the results and print one line each.

    Parameters
    ----------
    results : dict
        By rate, as :func:`print_tables` takes them.

    Returns
    -------
    dict
        Each target's figure and whether it is met.

    """
    checked = {}
    rate = TARGETS['rate_hz']
    if rate in results:
        minimal, timer = results[rate]['minimal'], results[rate]['timer']
        fraction = ratio(minimal['received']['rate'], rate)
        jitter = ratio(minimal['received']['jitter_p99'], timer['received']['jitter_p99'])
        cores = max(minimal['cpu'].values())
        checked['rate'] = {'achieved': fraction, 'met': fraction >= TARGETS['rate_fraction']}
        checked['jitter'] = {'achieved': jitter, 'met': jitter <= TARGETS['jitter_vs_timer']}
        checked['cores'] = {'achieved': cores, 'met': cores <= TARGETS['cores_per_node']}
        print(f'Target: controller with plant and sensor at {rate:g} Hz, rate >= '
              f'{TARGETS["rate_fraction"]:g} of nominal: '
              f'{"MET" if checked["rate"]["met"] else "NOT MET"} ({fraction:.3f})')
        print(f'Target: its p99 jitter as received <= {TARGETS["jitter_vs_timer"]:g} x the bare '
              f'timer\'s: {"MET" if checked["jitter"]["met"] else "NOT MET"} ({jitter:.2f} x)')
        print(f'Target: every node <= {TARGETS["cores_per_node"]:g} cores at {rate:g} Hz: '
              f'{"MET" if checked["cores"]["met"] else "NOT MET"} (most: {cores:.3f} cores)')
    rate = TARGETS['alone_rate_hz']
    if rate in results:
        fraction = ratio(results[rate]['alone']['received']['rate'], rate)
        checked['alone'] = {'achieved': fraction, 'met': fraction >= TARGETS['rate_fraction']}
        print(f'Target: controller alone at {rate:g} Hz, rate >= {TARGETS["rate_fraction"]:g} '
              f'of nominal: {"MET" if checked["alone"]["met"] else "NOT MET"} ({fraction:.3f})')
    return checked


def _print_profile(run, rate):
    parts = run['profile']
    busy = sum(parts.values())
    print_table(f'Profile of {run["profiled"]} at {rate:g} Hz (controller with plant and sensor, '
                '3 processes), CPU time of the thread that runs the callbacks, per drive voltage '
                f'received ({run["received"]["rate"]:.0f} Hz with the profiler)',
                ['part', 'CPU time per sample', 'cores at the rate', 'share'],
                [[name, f'{seconds * 1e6:.0f} us', f'{seconds * rate:.3f}',
                  format_ratio(ratio(seconds, busy))] for name, seconds in parts.items()]
                + [['total', f'{busy * 1e6:.0f} us', f'{busy * rate:.3f}', '1x']])


def _options(parser):
    parser.add_argument('--rates', default='1000,5000',
                        help='comma-separated sample rates [Hz] (default: 1000,5000)')
    parser.add_argument('--profile-node', default=None, metavar='NODE',
                        choices=(*MINIMAL_GRAPH, 'none'),
                        help='node of the 1 kHz graph to run once more under the CPU-time '
                             'profiler (default: hybrid_controller, or none with --quick); '
                             '"none" to skip')


def _measure(args):
    """Run the real-time graphs and their baselines; print the tables."""
    from hvi_ros.ros.executors import make_executor

    skip = skipped('realtime')
    if skip:
        return skip
    rates = [float(rate) for rate in args.rates.split(',') if rate.strip()]
    sizes = SIZES[args.quick]
    env = enter_bench_domain()
    rclpy.init()
    node = Node('bench_realtime')
    executor = make_executor('events')
    executor.add_node(node)
    bench = Bench(env, node, executor, sizes)
    results, profile_run = {}, None
    try:
        rtt = round_trip(env, sizes['round_trips'])
        for rate in rates:
            results[rate] = {'timer': bare_timer(bench, rate)}
            # Above the rate of the graph's target only the controller alone has one.
            if rate <= TARGETS['rate_hz']:
                results[rate].update(
                    minimal=period_run(bench, rate, full=False),
                    minimal_one=period_run(bench, rate, full=False, one_process=True),
                    graph=period_run(bench, rate, full=True))
            results[rate].update(alone=alone_run(bench, rate), latency=latency_run(bench, rate))
        profiled = args.profile_node or (None if args.quick else 'hybrid_controller')
        if profiled not in (None, 'none') and TARGETS['rate_hz'] in results:
            profile_run = period_run(bench, TARGETS['rate_hz'], full=False, profiled=profiled)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    print_tables(results, rtt)
    if profile_run is not None:
        _print_profile(profile_run, TARGETS['rate_hz'])
    checked = targets(results)
    return {'benchmark': 'realtime', 'quick': args.quick, 'round_trip': rtt,
            'rates': {str(rate): value for rate, value in results.items()},
            'targets': TARGETS, 'checked': checked, 'profile': profile_run}


if __name__ == '__main__':
    sys.exit(run_benchmark(__doc__, _measure, _options))
