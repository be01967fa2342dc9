"""
Footprint of a node process: resident memory and the time from start to its first output.

Each node of the loop starts as its own process (``time_mode: realtime``,
1 kHz), and a monitor in this process, up for a while already, times the
first message on the node's output topic from the moment the process is
started (inputs the node needs are published by this process meanwhile).
Two seconds later the process's resident set (``VmRSS``) and its peak
(``VmHWM``) are read from ``/proc``. The same for the five nodes in one
process (``one_process``). Each start is repeated (three times, once with
``--quick``), the processes taking turns; the table gives the median and the
best of the repeats, since the first output includes the middleware's
discovery, whose announcements a loaded machine can delay by seconds.

Baseline, measured in the same run: a bare rclpy node on the EventsExecutor
in a process of its own (``benchlib.ros``'s timer role), publishing a
Float64 at 1 kHz: what Python, rclpy and the middleware take alone.

Run ``python bench/footprint.py [--quick] [--json PATH]``; the ROS domain is
``HVI_BENCH_DOMAIN_ID`` (see ``benchlib.ros``).
"""

import statistics
import sys
import time

from benchlib.report import format_ratio, print_table, ratio, run_benchmark
from benchlib.ros import enter_bench_domain, skipped, start_role, stop_process, TIMER_TOPIC
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

TARGETS = {'rss_mb': 120.0, 'first_output_s': 1.5}
"""Targets: at most 120 MB resident per node process, first output within 1.5 s."""

RATE_HZ = 1000.0
_SETTLE_S = 2.0
_TIMEOUT_S = 60.0
REPEATS = {False: 3, True: 1}
_SETPOINT = CALIBRATED_HYSTERESIS.k_v * 60.0 + CALIBRATED_HYSTERESIS.y0

# Output topic of each node, and the input (topic, value) it needs to produce it.
NODES = {
    'plant_simulator': ('displacement', None),
    'displacement_sensor': ('measured_displacement', ('displacement', _SETPOINT)),
    'reference_generator': ('displacement_setpoint', None),
    'feedforward_compensator': ('feedforward_voltage', ('displacement_setpoint', _SETPOINT)),
    'hybrid_controller': ('drive_voltage', None),
}


def _status_mb(pid, key):
    with open(f'/proc/{pid}/status') as status:
        for line in status:
            if line.startswith(key + ':'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def measure(node, executor, start, output, feed=None):
    """
    Start a process and time its first output; return that time and its memory.

    Parameters
    ----------
    node : rclpy.node.Node
        The monitor's node.
    executor : rclpy.executors.Executor
        Its executor.
    start : callable
        Starts the process; returns an object with ``pid``.
    output : str
        Topic of the first output.
    feed : tuple of (str, float), optional
        An input to publish until the output comes.

    Returns
    -------
    dict
        ``first_output_s``, ``rss_mb`` and ``peak_mb``, and ``process``.

    """
    from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS, subscription_qos

    arrivals = []
    # Volatile: it matches the real-time publishers, and subscribes before the process starts.
    subscription = node.create_subscription(
        Float64, output, lambda msg: arrivals.append(time.monotonic()),
        subscription_qos('realtime'))
    publisher = node.create_publisher(Float64, feed[0], LOOP_PUBLISHER_QOS) if feed else None
    # The middleware forgets the previous process (its endpoints) meanwhile.
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    started = time.monotonic()
    process = start()
    try:
        while not arrivals:
            if time.monotonic() - started > _TIMEOUT_S:
                raise RuntimeError(f'no {output} within {_TIMEOUT_S:.0f} s')
            if publisher is not None:
                publisher.publish(Float64(data=feed[1]))
            executor.spin_once(timeout_sec=0.005)
        first = arrivals[0] - started
        end = time.monotonic() + _SETTLE_S
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        pid = process.pid
        return {'first_output_s': first, 'rss_mb': _status_mb(pid, 'VmRSS'),
                'peak_mb': _status_mb(pid, 'VmHWM'), 'process': process}
    finally:
        node.destroy_subscription(subscription)
        if publisher is not None:
            node.destroy_publisher(publisher)


def _measure(args):
    """Start every node process and the bare baseline; print the table."""
    from hvi_ros.ros.executors import make_executor
    from hvi_ros.ros.graph_processes import NodeProcess

    skip = skipped('footprint')
    if skip:
        return skip
    env = enter_bench_domain()
    rclpy.init()
    node = Node('bench_footprint')
    executor = make_executor('events')
    executor.add_node(node)
    parameters = {'time_mode': 'realtime', 'sample_rate_hz': RATE_HZ}
    results = {}
    try:
        # The monitor's own participant is up and discovered before the first start.
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        runs = [('baseline: bare rclpy node', TIMER_TOPIC, None, lambda: start_role(
            env, 'timer', '--rate', str(RATE_HZ), '--duration', str(_TIMEOUT_S),
            '--executor', 'events'))]
        runs += [(name, output, feed, lambda name=name: NodeProcess(
            name, env, parameters=dict(parameters)))
            for name, (output, feed) in NODES.items()]
        runs.append(('one process, five nodes', 'drive_voltage', None, lambda: NodeProcess(
            'one_process', env, parameters=dict(parameters))))
        for _ in range(REPEATS[args.quick]):
            for name, output, feed, start in runs:
                result = measure(node, executor, start, output, feed)
                process = result.pop('process')
                if hasattr(process, 'close'):
                    process.stop()
                    process.close()
                else:
                    stop_process(process)
                results.setdefault(name, []).append(result)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    summary = {name: {key: {'median': statistics.median(run[key] for run in repeats),
                            'best': min(run[key] for run in repeats)}
                      for key in ('rss_mb', 'peak_mb', 'first_output_s')}
               for name, repeats in results.items()}
    baseline = summary['baseline: bare rclpy node']
    print_table('Footprint of each node process (realtime, 1 kHz): resident memory after '
                f'{_SETTLE_S:g} s and time from start to the first output, median of '
                f'{REPEATS[args.quick]} starts (best)',
                ['process', 'resident', 'peak', 'vs bare node', 'first output',
                 'vs bare node'],
                [[name, f'{result["rss_mb"]["median"]:.1f} MB',
                  f'{result["peak_mb"]["median"]:.1f} MB',
                  format_ratio(ratio(result['rss_mb']['median'], baseline['rss_mb']['median'])),
                  f'{result["first_output_s"]["median"]:.2f} s '
                  f'({result["first_output_s"]["best"]:.2f} s)',
                  format_ratio(ratio(result['first_output_s']['median'],
                                     baseline['first_output_s']['median']))]
                 for name, result in summary.items()])
    nodes = {name: summary[name] for name in NODES}
    largest = max(result['rss_mb']['median'] for result in nodes.values())
    slowest = max(result['first_output_s']['median'] for result in nodes.values())
    met = {'rss': largest <= TARGETS['rss_mb'],
           'first_output': slowest <= TARGETS['first_output_s']}
    print(f'Target: every node <= {TARGETS["rss_mb"]:g} MB resident: '
          f'{"MET" if met["rss"] else "NOT MET"} (largest {largest:.1f} MB)')
    print(f'Target: every node\'s first output within {TARGETS["first_output_s"]:g} s '
          f'(median): {"MET" if met["first_output"] else "NOT MET"} (slowest {slowest:.2f} s)')
    return {'benchmark': 'footprint', 'quick': args.quick, 'results': results,
            'summary': summary, 'targets': TARGETS, 'met': met}


if __name__ == '__main__':
    sys.exit(run_benchmark(__doc__, _measure))
