"""
Real-time loop: timer rate, period jitter and latency of the hybrid controller.

For each rate (1 kHz and 5 kHz) the nodes run as separate processes in
``time_mode: realtime`` at ``sample_rate_hz``:

* **period**: the hybrid controller with the plant simulator and the
  displacement sensor (a constant setpoint from this process), and then the
  full graph (reference generator and feedforward compensator as well),
  each node on its own timer; a monitor in this process receives
  ``drive_voltage`` and keeps the arrival times. Figures: achieved rate,
  median interval, jitter (the deviation of an interval from the period:
  p99 and max), late intervals (longer than 1.5 periods: a deadline missed)
  and the deficit of messages against the elapsed periods; the CPU each
  node uses.
* **latency**: plant simulator, displacement sensor (its output moved to
  another topic) and the controller in ``pi`` mode with ``p = 1``, ``i = 0``;
  a probe in this process publishes the setpoint once and then steps
  ``measured_displacement`` between two levels at random moments, and times
  the first ``drive_voltage`` that reflects each step: the latency from a
  sensor sample to the drive voltage as the plant receives it.

Baselines, measured in the same run: a bare rclpy timer at the same rate in
a process of its own that publishes a Float64 per tick (its intervals as
received by the same monitor, and as stamped inside its callback), and for
the latency a ping-pong round trip (RTT) plus half a period (the mean wait
for the next tick).

Run ``python bench/realtime.py [--quick] [--rates 1000,5000] [--json PATH]``;
the ROS domain is ``HVI_BENCH_DOMAIN_ID`` (see ``benchlib.ros``).
"""

import json
import math
import random
import sys
import time

from benchlib.report import format_ratio, parse_args, print_table, ratio, write_json
from benchlib.ros import (
    children_cpu_seconds, enter_bench_domain, interval_stats, missing_nodes, percentile,
    round_trip, start_role, stop_process, TIMER_TOPIC,
)
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64

TARGET_RATE_HZ = 1000.0
TARGET_JITTER = 0.2
"""Target: at 1 kHz, p99 jitter of the drive period below this fraction of it."""

V_START = 15.0
# Latency probe: measured levels that make the pi law (p = 1, i = 0) drive
# 50 V and 10 V for a setpoint of k_v 60 V; the threshold tells them apart.
PROBE_SETPOINT_V, PROBE_LEVELS_V, PROBE_THRESHOLD_V = 60.0, (10.0, 50.0), 30.0
PROBE_GAP_S = (0.02, 0.03)

SIZES = {
    False: {'duration': 10.0, 'warmup': 1.0, 'round_trips': 2000},
    True: {'duration': 3.0, 'warmup': 0.5, 'round_trips': 500},
}


def _spin_for(executor, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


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
        self.recording = False
        self._node = node
        self._subscription = node.create_subscription(Float64, topic, self._on_message,
                                                      subscription_qos('realtime'))

    def close(self):
        """Remove the subscription."""
        self._node.destroy_subscription(self._subscription)

    def _on_message(self, msg):
        if self.recording:
            self.times.append(time.perf_counter())

    @property
    def publishers(self):
        """Return the number of matched publishers of the topic."""
        return self._subscription.get_publisher_count()

    def record(self, executor, warmup, duration):
        """
        Record arrivals over a window after a warm-up.

        Parameters
        ----------
        executor : rclpy.executors.Executor
            Executor of the monitor's node.
        warmup : float
            Time spun before recording [s].
        duration : float
            Recording window [s].

        Returns
        -------
        list of float
            Arrival times [s].

        """
        _spin_for(executor, warmup)
        self.times, self.recording = [], True
        _spin_for(executor, duration)
        self.recording = False
        return list(self.times)


def _wait_for(executor, condition, timeout, what):
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise RuntimeError(f'timed out waiting for {what}')
        executor.spin_once(timeout_sec=0.05)


def bare_timer(env, node, executor, rate, sizes):
    """
    Run the baseline: a bare rclpy timer in its own process.

    Parameters
    ----------
    env : mapping
        Environment of the process.
    node : rclpy.node.Node
        Node of this process for the monitor.
    executor : rclpy.executors.Executor
        Its executor.
    rate : float
        Timer rate [Hz].
    sizes : dict
        ``duration`` and ``warmup`` [s].

    Returns
    -------
    dict
        ``received``: :func:`interval_stats` of the arrivals; ``inside``:
        the same of the callback stamps inside the timer process; ``cpu``:
        CPU cores it used over the window.

    """
    monitor = Monitor(node, TIMER_TOPIC)
    total = sizes['warmup'] + sizes['duration'] + 0.5
    process = start_role(env, 'timer', '--rate', str(rate), '--duration', str(total))
    marker = ['--role timer']
    try:
        _wait_for(executor, lambda: monitor.publishers >= 1, 30.0, 'the bare timer')
        _spin_for(executor, sizes['warmup'])
        cpu_start, wall_start = children_cpu_seconds(marker), time.monotonic()
        times = monitor.record(executor, 0.0, sizes['duration'])
        cpu = children_cpu_seconds(marker).get(marker[0], math.nan) - cpu_start.get(
            marker[0], math.nan)
        cpu /= time.monotonic() - wall_start
        output, _ = process.communicate(timeout=30.0)
    finally:
        stop_process(process)
        monitor.close()
    inside = json.loads([line for line in output.splitlines() if line.startswith('{')][-1])
    return {'received': interval_stats(times, 1.0 / rate), 'inside': inside, 'cpu': cpu}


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


def period_run(env, node, executor, rate, sizes, full):
    """
    Run the real-time graph and time the drive voltage as received.

    Parameters
    ----------
    env : mapping
        Environment of the node processes.
    node : rclpy.node.Node
        Node of this process for the monitor.
    executor : rclpy.executors.Executor
        Its executor.
    rate : float
        Sample rate of every node [Hz].
    sizes : dict
        ``duration`` and ``warmup`` [s].
    full : bool
        All five nodes; otherwise :data:`MINIMAL_GRAPH`, with a constant
        setpoint published once by this process (the controller then uses
        the linear voltage in place of the missing feedforward).

    Returns
    -------
    dict
        ``received``: :func:`interval_stats` of the arrivals; ``cpu``: CPU
        cores used by each node over the window.

    """
    from hvi_ros.ros.graph_processes import GRAPH_NODES, node_marker, start_graph
    from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS

    names = GRAPH_NODES if full else MINIMAL_GRAPH
    common = _common(rate)
    parameters = {name: dict(common) for name in names}
    parameters['feedforward_compensator'] = {'time_mode': 'realtime',
                                             'initial_voltage': V_START}
    for name in ('plant_simulator', 'hybrid_controller'):
        parameters[name]['initial_voltage'] = V_START
    monitor = Monitor(node, 'drive_voltage')
    setpoint = None
    if not full:
        # Transient local: the controller receives it whenever it matches.
        setpoint = node.create_publisher(Float64, 'displacement_setpoint', LOOP_PUBLISHER_QOS)
        setpoint.publish(Float64(data=CALIBRATED_HYSTERESIS.k_v * PROBE_SETPOINT_V
                                 + CALIBRATED_HYSTERESIS.y0))
    nodes = start_graph(env, parameters=parameters, nodes=names)
    markers = [node_marker(name) for name in names]
    try:
        _wait_for(executor, lambda: monitor.publishers >= 1, 60.0, 'the hybrid controller')
        _spin_for(executor, sizes['warmup'])
        cpu_start, wall_start = children_cpu_seconds(markers), time.monotonic()
        times = monitor.record(executor, 0.0, sizes['duration'])
        cpu_end, wall = children_cpu_seconds(markers), time.monotonic() - wall_start
        _check_running(nodes)
    finally:
        for process in nodes.values():
            process.stop()
            process.close()
        monitor.close()
        if setpoint is not None:
            node.destroy_publisher(setpoint)
    cpu = {name: (cpu_end.get(marker, 0.0) - cpu_start.get(marker, 0.0)) / wall
           for name, marker in zip(names, markers)}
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


def latency_run(env, node, executor, rate, sizes):
    """
    Measure the latency from a measured displacement to the drive voltage.

    Parameters
    ----------
    env : mapping
        Environment of the node processes.
    node : rclpy.node.Node
        Node of this process for the probe.
    executor : rclpy.executors.Executor
        Its executor.
    rate : float
        Sample rate of the nodes [Hz].
    sizes : dict
        ``duration`` and ``warmup`` [s].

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
    processes = {
        'plant_simulator': NodeProcess('plant_simulator', env, parameters=dict(common)),
        'displacement_sensor': NodeProcess(
            'displacement_sensor', env, parameters=dict(common),
            remaps=[('measured_displacement', 'measured_displacement_unused')]),
        'hybrid_controller': NodeProcess('hybrid_controller', env, parameters=controller),
    }
    probe = Probe(node)
    try:
        _wait_for(executor, probe.connected, 60.0, 'the hybrid controller')
        _spin_for(executor, sizes['warmup'])
        probe.run(executor, sizes['duration'])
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


def print_tables(results, rtt):
    """
    Print the period, latency and CPU tables.

    Parameters
    ----------
    results : dict
        By rate: ``timer``, ``graph`` and ``latency`` results.
    rtt : dict
        Ping-pong statistics [s].

    """
    rows = []
    for rate, result in results.items():
        period = 1.0 / rate
        sources = (('bare timer, received', result['timer']['received']),
                   ('bare timer, inside its callback', result['timer']['inside']),
                   ('controller with plant and sensor, received',
                    result['minimal']['received']),
                   ('controller in the full graph, received', result['graph']['received']))
        baseline = result['timer']['received']['jitter_p99']
        for name, stats in sources:
            rows.append([f'{rate:g} Hz', name, f'{stats["rate"]:.0f} Hz',
                         format_ratio(ratio(stats['rate'], rate)), _ms(stats['median']),
                         _ms(stats['jitter_p99']),
                         f'{ratio(stats["jitter_p99"], period):.0%}',
                         format_ratio(ratio(stats['jitter_p99'], baseline)),
                         _ms(stats['jitter_max']), stats['late'], stats['deficit']])
    print_table('Period of the timer-driven output (jitter = abs(interval - period))',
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
                f'(baseline: median RTT {rtt["median"] * 1e3:.3f} ms + half a period)',
                ['rate', 'steps', 'median', 'p99', 'max', 'baseline', 'median vs baseline',
                 'no response before the next step'], rows)
    columns = [(rate, run) for rate, result in results.items()
               for run in ('minimal', 'graph')]
    names = list(next(iter(results.values()))['graph']['cpu'])
    rows = [[name] + [f'{results[rate][run]["cpu"][name]:.2f}'
                      if name in results[rate][run]['cpu'] else '-' for rate, run in columns]
            for name in names]
    rows.append(['total'] + [f'{sum(results[rate][run]["cpu"].values()):.2f}'
                             for rate, run in columns])
    rows.append(['baseline: bare timer process'] + [f'{results[rate]["timer"]["cpu"]:.2f}'
                                                    for rate, run in columns])
    print_table('CPU used by each node during the period runs [cores]',
                ['node'] + [f'{rate:g} Hz, {"full graph" if run == "graph" else "minimal"}'
                            for rate, run in columns], rows)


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
        parser.add_argument('--rates', default='1000,5000',
                            help='comma-separated sample rates [Hz] (default: 1000,5000)')

    args = parse_args(__doc__.strip().splitlines()[0], extra, argv)
    missing = missing_nodes()
    if missing:
        print('realtime: skipped, hvi_ros.nodes lacks: ' + ', '.join(missing))
        write_json(args.json, {'benchmark': 'realtime', 'skipped': missing})
        return 0
    rates = [float(rate) for rate in args.rates.split(',') if rate.strip()]
    sizes = SIZES[args.quick]
    env = enter_bench_domain()
    rclpy.init()
    node = Node('bench_realtime')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    results = {}
    try:
        rtt = round_trip(env, sizes['round_trips'])
        for rate in rates:
            results[rate] = {
                'timer': bare_timer(env, node, executor, rate, sizes),
                'minimal': period_run(env, node, executor, rate, sizes, full=False),
                'graph': period_run(env, node, executor, rate, sizes, full=True),
                'latency': latency_run(env, node, executor, rate, sizes),
            }
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    print_tables(results, rtt)
    target = {'rate_hz': TARGET_RATE_HZ, 'jitter_fraction': TARGET_JITTER}
    if TARGET_RATE_HZ in results:
        for run, name in (('minimal', 'with plant and sensor'), ('graph', 'in the full graph')):
            stats = results[TARGET_RATE_HZ][run]['received']
            achieved = stats['jitter_p99'] * TARGET_RATE_HZ
            target[run] = {'met': achieved < TARGET_JITTER, 'achieved': achieved}
            print(f'Target: controller {name} at {TARGET_RATE_HZ:g} Hz with p99 jitter < '
                  f'{TARGET_JITTER:.0%} of the period: '
                  f'{"MET" if target[run]["met"] else "NOT MET"} (p99 jitter {achieved:.0%} '
                  f'of the period, achieved rate {stats["rate"]:.0f} Hz)')
    write_json(args.json, {'benchmark': 'realtime', 'quick': args.quick, 'round_trip': rtt,
                           'rates': {str(rate): value for rate, value in results.items()},
                           'target': target})
    return 0


if __name__ == '__main__':
    sys.exit(main())
