"""
ROS side of the benchmarks: domain, baseline processes, interval statistics.

Every process a benchmark starts runs in the ROS domain
``HVI_BENCH_DOMAIN_ID`` (default :data:`DEFAULT_DOMAIN_ID`), confined to
this host, so that a benchmark does not talk to other ROS graphs.

Run as a script, this module is one baseline process:

* ``--role echo``: publishes every Float64 received on ``bench_ping`` back
  on ``bench_pong``;
* ``--role ping --count N``: sends N pings, one after the other, and prints
  the round-trip times as JSON;
* ``--role timer --rate R --duration S``: a bare rclpy timer at R Hz that
  publishes a Float64 on ``bench_timer`` (or ``--topic``; the tick count, or
  ``--value``) per tick and prints the intervals between its callbacks as
  JSON.

Both ends use the QoS of the lockstep loop topics (reliable, keep last,
transient local) and the executor of ``--executor`` (the nodes' choice,
:mod:`hvi_ros.ros.executors`; default ``events``), spun as the nodes spin it.
"""

import argparse
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Float64

__all__ = [
    'DEFAULT_DOMAIN_ID', 'DOMAIN_VARIABLE', 'PING_TOPIC', 'PONG_TOPIC', 'TIMER_TOPIC',
    'bench_environment', 'children_cpu_seconds', 'enter_bench_domain', 'interval_stats',
    'missing_nodes', 'percentile', 'round_trip', 'skipped', 'start_role', 'stop_process',
]

DOMAIN_VARIABLE = 'HVI_BENCH_DOMAIN_ID'
"""Environment variable that sets the benchmarks' ROS domain."""

DEFAULT_DOMAIN_ID = 87
"""ROS domain of the benchmarks when ``HVI_BENCH_DOMAIN_ID`` is not set."""

PING_TOPIC, PONG_TOPIC, TIMER_TOPIC = 'bench_ping', 'bench_pong', 'bench_timer'

_NODE_MODULES = ('hvi_ros.ros.graph_processes', 'hvi_ros.ros.qos', 'hvi_ros.ros.executors',
                 *(f'hvi_ros.nodes.{name}' for name in (
                     'plant_simulator', 'displacement_sensor', 'reference_generator',
                     'feedforward_compensator', 'hybrid_controller', 'one_process')))


def missing_nodes():
    """
    Return the hvi_ros node modules the ROS benchmarks need but cannot find.

    Returns
    -------
    list of str
        Missing module names; empty when all are there.

    """
    missing = []
    for name in _NODE_MODULES:
        try:
            found = importlib.util.find_spec(name) is not None
        except ImportError:
            found = False
        if not found:
            missing.append(name)
    return missing


def skipped(benchmark):
    """
    Tell why a ROS benchmark cannot run here, if it cannot.

    Parameters
    ----------
    benchmark : str
        Name of the benchmark, printed and recorded.

    Returns
    -------
    dict or None
        The results of a skipped run, after printing why (node modules that
        :func:`missing_nodes` finds missing); None when it can run.

    """
    missing = missing_nodes()
    if not missing:
        return None
    print(f'{benchmark}: skipped, hvi_ros lacks: ' + ', '.join(missing))
    return {'benchmark': benchmark, 'skipped': missing}


def bench_environment():
    """
    Return the environment of the processes a benchmark starts.

    Returns
    -------
    dict
        ``os.environ`` with ``ROS_DOMAIN_ID`` from ``HVI_BENCH_DOMAIN_ID``,
        discovery confined to this host, unbuffered output and this copy of
        hvi_ros on the import path.

    Raises
    ------
    ValueError
        If ``HVI_BENCH_DOMAIN_ID`` is not an integer from 0 to 232.

    """
    from hvi_ros.ros.graph_processes import ros_environment

    text = os.environ.get(DOMAIN_VARIABLE, str(DEFAULT_DOMAIN_ID))
    try:
        domain = int(text)
    except ValueError:
        domain = -1
    if not 0 <= domain <= 232:
        raise ValueError(f'{DOMAIN_VARIABLE} must be an integer from 0 to 232, got {text!r}')
    return ros_environment(domain)


def enter_bench_domain():
    """
    Put this process, and what it starts, into the benchmarks' ROS domain.

    Call before ``rclpy.init`` when the benchmark itself runs a node.

    Returns
    -------
    dict
        The environment of child processes, as :func:`bench_environment`.

    """
    env = bench_environment()
    for name in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        os.environ[name] = env[name]
    return env


def start_role(env, role, *arguments):
    """
    Start this module as a baseline process.

    Parameters
    ----------
    env : mapping
        Environment, from :func:`bench_environment`.
    role : str
        ``'echo'``, ``'ping'`` or ``'timer'``.
    *arguments : str
        Further command-line arguments.

    Returns
    -------
    subprocess.Popen
        The process, with its stdout piped.

    """
    command = [sys.executable, os.path.abspath(__file__), '--role', role, *arguments]
    return subprocess.Popen(command, env=dict(env), stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)


def stop_process(process, timeout=10.0):
    """
    Stop a child process with SIGINT, then SIGKILL if it does not end.

    Parameters
    ----------
    process : subprocess.Popen
        The process.
    timeout : float, optional
        Wait after SIGINT [s].

    """
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _result_of(process, timeout):
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        raise RuntimeError(f'baseline process did not finish within {timeout:g} s') from None
    lines = [line for line in output.splitlines() if line.startswith('{')]
    if process.returncode != 0 or not lines:
        raise RuntimeError(f'baseline process failed (exit code {process.returncode})')
    return json.loads(lines[-1])


def round_trip(env, count, warmup=200, timeout=120.0, executor='events'):
    """
    Measure the round-trip time of a Float64 ping-pong between two processes.

    Parameters
    ----------
    env : mapping
        Environment, from :func:`bench_environment`.
    count : int
        Timed round trips.
    warmup : int, optional
        Round trips before the timing starts.
    timeout : float, optional
        Longest wait [s].
    executor : str, optional
        Executor of both ends (:data:`hvi_ros.ros.executors.EXECUTORS`).

    Returns
    -------
    dict
        ``count``, ``mean``, ``median``, ``p99``, ``min`` and ``max`` of the
        round-trip time, and ``cpu_per_round_trip``, the CPU time of the
        pinging process per round trip [s].

    Raises
    ------
    RuntimeError
        If a process fails or does not finish.

    """
    echo = start_role(env, 'echo', '--executor', executor)
    try:
        ping = start_role(env, 'ping', '--count', str(count), '--warmup', str(warmup),
                          '--executor', executor)
        return _result_of(ping, timeout)
    finally:
        stop_process(echo)


def children_cpu_seconds(markers):
    """
    Return the CPU time used so far by child processes of this one.

    Parameters
    ----------
    markers : sequence of str
        A child counts for the first marker its command line contains,
        e.g. :func:`hvi_ros.ros.graph_processes.node_marker` of a node.

    Returns
    -------
    dict
        User plus system CPU time [s] by marker, for the markers found.

    """
    tick = os.sysconf('SC_CLK_TCK')
    me = os.getpid()
    found = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat', encoding='utf-8') as stat:
                fields = stat.read().rsplit(')', 1)[1].split()
            if int(fields[1]) != me:
                continue
            with open(f'/proc/{entry}/cmdline', 'rb') as cmdline:
                command = cmdline.read().replace(b'\0', b' ').decode(errors='replace')
        except (OSError, IndexError, ValueError):
            continue
        for marker in markers:
            if marker in command:
                found[marker] = found.get(marker, 0.0) + (int(fields[11]) + int(fields[12])) / tick
                break
    return found


def percentile(values, q):
    """
    Return a percentile, NaN for no values.

    Parameters
    ----------
    values : sequence of float
        Samples.
    q : float
        Percentile, 0 to 100.

    Returns
    -------
    float
        The percentile (linear interpolation).

    """
    ordered = sorted(values)
    if not ordered:
        return math.nan
    position = (len(ordered) - 1) * q / 100.0
    low = int(math.floor(position))
    high = min(low + 1, len(ordered) - 1)
    return ordered[low] + (ordered[high] - ordered[low]) * (position - low)


def interval_stats(times, period):
    """
    Summarize the intervals between events that should come once a period.

    Parameters
    ----------
    times : sequence of float
        Event times, increasing [s].
    period : float
        Nominal period [s].

    Returns
    -------
    dict
        ``events``; ``rate`` [1/s] over the span; ``median``, ``p99`` and
        ``max`` of the intervals [s]; ``jitter_p99`` and ``jitter_max``,
        the largest deviations of an interval from the period at those
        levels [s]; ``late``, intervals longer than 1.5 periods (a deadline
        missed); ``deficit``, events fewer than the span holds periods.

    """
    intervals = [b - a for a, b in zip(times, times[1:])]
    if not intervals:
        return {'events': len(times), 'rate': math.nan, 'median': math.nan,
                'p99': math.nan, 'max': math.nan, 'jitter_p99': math.nan,
                'jitter_max': math.nan, 'late': 0, 'deficit': 0}
    span = times[-1] - times[0]
    deviations = [abs(interval - period) for interval in intervals]
    return {
        'events': len(times), 'rate': len(intervals) / span if span > 0.0 else math.nan,
        'median': percentile(intervals, 50.0), 'p99': percentile(intervals, 99.0),
        'max': max(intervals), 'jitter_p99': percentile(deviations, 99.0),
        'jitter_max': max(deviations),
        'late': sum(1 for interval in intervals if interval > 1.5 * period),
        'deficit': max(0, round(span / period) - len(intervals)),
    }


def _round_trip_stats(rtts):
    return {'count': len(rtts), 'mean': sum(rtts) / len(rtts), 'median': percentile(rtts, 50),
            'p99': percentile(rtts, 99), 'min': min(rtts), 'max': max(rtts)}


def _run_role(args):
    from hvi_ros.ros.executors import make_executor, spin_until_shutdown
    from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS, subscription_qos

    rclpy.init()
    node = Node(f'bench_{args.role}')
    executor = make_executor(args.executor)
    executor.add_node(node)
    result = None
    try:
        if args.role == 'echo':
            pong = node.create_publisher(Float64, PONG_TOPIC, LOOP_PUBLISHER_QOS)
            node.create_subscription(Float64, PING_TOPIC, pong.publish,
                                     subscription_qos('lockstep'))
            spin_until_shutdown(executor, rclpy.get_default_context())
        elif args.role == 'ping':
            result = _ping(node, executor, args.count, args.warmup, LOOP_PUBLISHER_QOS,
                           subscription_qos('lockstep'))
        else:
            result = _timer(node, executor, args.rate, args.duration, LOOP_PUBLISHER_QOS,
                            args.topic, args.value)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if result is not None:
        print(json.dumps(result), flush=True)


def _ping(node, executor, count, warmup, publisher_qos, subscription_qos):
    ping = node.create_publisher(Float64, PING_TOPIC, publisher_qos)
    sent = []
    received = []
    message = Float64()

    def send():
        message.data = float(len(sent))
        sent.append(time.perf_counter())
        ping.publish(message)

    cpu_start = []
    done = Future()

    def on_pong(msg):
        received.append(time.perf_counter())
        if len(received) == warmup:
            cpu_start.append(time.process_time())
        if len(received) < warmup + count:
            send()
        elif not done.done():
            done.set_result(None)

    pong = node.create_subscription(Float64, PONG_TOPIC, on_pong, subscription_qos)
    while ping.get_subscription_count() < 1 or pong.get_publisher_count() < 1:
        executor.spin_once(timeout_sec=0.05)
    # Let discovery settle both ways before the first sample.
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    if warmup == 0:
        cpu_start.append(time.process_time())
    send()
    # As the nodes spin: slices that run many callbacks each.
    while not done.done():
        executor.spin_until_future_complete(done, timeout_sec=1.0)
    cpu = time.process_time() - cpu_start[0]
    rtts = [back - out for out, back in zip(sent[warmup:], received[warmup:])]
    return {**_round_trip_stats(rtts), 'cpu_per_round_trip': cpu / count}


def _timer(node, executor, rate, duration, publisher_qos, topic, value):
    publisher = node.create_publisher(Float64, topic, publisher_qos)
    stamps = []
    message = Float64()

    def on_tick():
        stamps.append(time.perf_counter())
        message.data = float(len(stamps)) if value is None else value
        publisher.publish(message)

    # Wait for the measuring subscriber, so that it sees every tick.
    while publisher.get_subscription_count() < 1:
        executor.spin_once(timeout_sec=0.05)
    node.create_timer(1.0 / rate, on_tick)
    end = time.monotonic() + duration
    never = Future()
    while time.monotonic() < end:
        executor.spin_until_future_complete(never, timeout_sec=min(0.1, end - time.monotonic()))
    return interval_stats(stamps, 1.0 / rate)


def _main():
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--role', choices=('echo', 'ping', 'timer'), required=True)
    parser.add_argument('--count', type=int, default=1000)
    parser.add_argument('--warmup', type=int, default=200)
    parser.add_argument('--rate', type=float, default=1000.0)
    parser.add_argument('--duration', type=float, default=5.0)
    parser.add_argument('--topic', default=TIMER_TOPIC)
    parser.add_argument('--value', type=float, default=None,
                        help='value of every message (default: the tick count)')
    parser.add_argument('--executor', choices=('events', 'single_threaded'), default='events')
    _run_role(parser.parse_args())


if __name__ == '__main__':
    _main()
