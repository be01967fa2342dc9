"""
Lockstep closed loop over DDS: simulated steps per second of wall time.

The five nodes of the loop (plant simulator, displacement sensor, reference
generator, feedforward compensator, hybrid controller) run in lockstep: the
plant advances one sample per drive voltage it receives. The figure is the
plant's own count of samples per wall second, from sample 0 to the last
one. Three layouts: five processes on the EventsExecutor (the nodes'
default), five processes on the single-threaded executor, and the five
nodes in one process (``one_process``) on the EventsExecutor.

Baseline, measured in the same run before and after the loops: the round
trip time (RTT) of a bare Float64 ping-pong between two processes with the
loop's QoS, on the EventsExecutor (the best executor; the single-threaded
one's is printed beside it). One step needs at least three one-way hops
(plant -> sensor -> controller -> plant), 1.5 RTT, and the reference path
(plant -> /clock -> reference -> feedforward -> controller -> plant) four,
so ``1 / (2 RTT)`` is what the graph can reach when messages cost no CPU;
RTT is the better of the two medians (before and after), the bound least
disturbed by other work on the machine.
The CPU time each node process uses per step is measured too; the cores of
the machine divided by their sum is a second bound, the one that binds on a
small machine. One run of the default layout also records the plant output
in this process and checks it against the offline loop, and one more runs
the hybrid controller under a CPU-time profiler.

Run ``python bench/ros_loop.py [--quick] [--json PATH]``; the ROS domain is
``HVI_BENCH_DOMAIN_ID`` (see ``benchlib.ros``).
"""

import math
import os
import re
import sys
import tempfile
import time

from benchlib.cpu_profile import CPU_PROFILE, profile_split
from benchlib.report import format_count, format_ratio, print_table, ratio, run_benchmark
from benchlib.ros import children_cpu_seconds, enter_bench_domain, round_trip, skipped
from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST,
)
from hvi_ros.ros.executors import make_executor
import numpy as np
import rclpy

TARGET_OF_BOUND = 0.5
"""Target: five processes reach at least this fraction of 1 / (2 RTT), RTT the median
EventsExecutor round trip."""

LAYOUTS = {'five processes, EventsExecutor': ('events', False, True),
           'five processes, single-threaded': ('single_threaded', False, True),
           'five processes, EventsExecutor, follow_clock false': ('events', False, False),
           'one process, EventsExecutor': ('events', True, True)}
"""Layouts of the graph: (executor, one process, ``follow_clock`` of the nodes that have it:
false spares them the ``/clock`` time-source callback of every step)."""

_FOLLOWERS = ('displacement_sensor', 'reference_generator', 'feedforward_compensator',
              'hybrid_controller')

V_START = 15.0
SAMPLE_RATE_HZ = 10000.0
_STARTED = 'lockstep start'
_FINISHED = re.compile(r'finished (\d+) samples in ([0-9.]+) s')

SIZES = {
    False: {'lengths': (2000, 6000), 'recorded': 5000, 'profiled': 5000, 'round_trips': 3000},
    True: {'lengths': (1000, 3000), 'recorded': 1000, 'profiled': 1000, 'round_trips': 1000},
}


def graph_parameters(steps, extra_subscribers, follow_clock=True):
    """
    Return the node parameters of a lockstep run of the paper's test.

    Parameters
    ----------
    steps : int
        Samples the plant simulates.
    extra_subscribers : int
        Subscribers of ``displacement`` besides the sensor, that the plant
        waits for before sample 0.
    follow_clock : bool, optional
        ``follow_clock`` of every node that has it; true is their default.

    Returns
    -------
    dict
        Parameters by node name.

    """
    common = {'time_mode': 'lockstep', 'sample_rate_hz': SAMPLE_RATE_HZ}
    parameters = {
        'plant_simulator': {**common, 'steps': steps, 'initial_voltage': V_START,
                            'expected_displacement_subscribers': 1 + extra_subscribers},
        'displacement_sensor': dict(common),
        'reference_generator': dict(common),
        'feedforward_compensator': {'time_mode': 'lockstep', 'initial_voltage': V_START},
        'hybrid_controller': {**common, 'initial_voltage': V_START},
    }
    if not follow_clock:
        for name in _FOLLOWERS:
            parameters[name]['follow_clock'] = False
    return parameters


def offline_output(steps):
    """
    Return the plant output of the offline loop for the same run.

    Parameters
    ----------
    steps : int
        Samples.

    Returns
    -------
    numpy.ndarray
        ``y_a``: the output of each sample's instant [m].

    """
    t = np.arange(steps) / SAMPLE_RATE_HZ
    v = PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude'] * np.cos(
        2.0 * math.pi * PAPER_TEST['frequency_hz'] * t)
    y_d = CALIBRATED_HYSTERESIS.k_v * v + CALIBRATED_HYSTERESIS.y0
    # The compensator's default prediction across the loop delay, as the node's.
    from hvi_ros.nodes.feedforward_compensator import FeedforwardCompensator

    (horizon,) = [spec.default for spec in FeedforwardCompensator.all_params()
                  if spec.name == 'prediction_samples']
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                      'inverse', 'hybrid', v_start=V_START, prediction_samples=horizon)
    return run_closed_loop(loop, y_d, 1.0 / SAMPLE_RATE_HZ).y_a


def run_lockstep(env, steps, record, timeout, profile=None, executor_name=None,
                 one_process=False, follow_clock=True):
    """
    Run the lockstep graph once and return the plant's throughput.

    Parameters
    ----------
    env : mapping
        Environment of the node processes.
    steps : int
        Samples to simulate.
    record : bool
        Whether this process records ``displacement`` as an extra
        subscriber.
    timeout : float
        Longest wait for the run [s].
    profile : str, optional
        A node to run under the CPU-time profiler (``benchlib/cpu_profile.py``).
    executor_name : str, optional
        ``--executor`` of the nodes; None leaves their default.
    one_process : bool, optional
        Whether the five nodes share one process (then ``profile`` is not
        possible).
    follow_clock : bool, optional
        As for :func:`graph_parameters`.

    Returns
    -------
    dict
        ``steps``, ``seconds`` (plant's wall time), ``steps_per_second``,
        ``start_seconds`` (from process start to the end of the run, minus
        the run), ``cpu_per_step`` (CPU seconds per step by process, over
        the run) and, when recording, ``received`` and
        ``max_offline_difference`` [m] (NaN unless all ``steps`` outputs
        were received); with ``profile``, ``profile``: the
        split of :func:`profile_split`.

    Raises
    ------
    RuntimeError
        If a node exits early or the run does not finish in time.

    """
    from hvi_ros.ros.graph_processes import GRAPH_NODES, node_marker, NodeProcess, start_graph
    from hvi_ros.ros.topic_capture import TopicRecorder

    processes = ['one_process'] if one_process else list(GRAPH_NODES)
    markers = [node_marker(name) for name in processes]
    started = time.monotonic()
    recorder = executor = None
    if record:
        recorder = TopicRecorder('bench_recorder')
        values = recorder.record('displacement')
        executor = make_executor('events')
        executor.add_node(recorder)
    parameters = graph_parameters(steps, 1 if record else 0, follow_clock)
    folder = tempfile.TemporaryDirectory()
    profile_path = os.path.join(folder.name, 'node.prof')
    nodes = start_graph(env, parameters=parameters,
                        nodes=[name for name in GRAPH_NODES if name != profile],
                        executor=executor_name, one_process=one_process)
    if profile is not None:
        # SIGINT ends the node cleanly, so the profiler writes its output.
        nodes[profile] = NodeProcess(profile, env, parameters=parameters[profile],
                                     python_options=(CPU_PROFILE, profile_path),
                                     executor=executor_name)
    try:
        deadline = time.monotonic() + timeout
        match = cpu_start = None
        while match is None:
            # Read the plant's log ten times a second, spinning in between.
            check = time.monotonic() + 0.1
            while executor is not None and time.monotonic() < check:
                executor.spin_once(timeout_sec=0.02)
            if executor is None:
                time.sleep(0.1)
            log = nodes['plant_simulator'].stderr()
            if cpu_start is None and _STARTED in log:
                cpu_start = (children_cpu_seconds(markers), time.process_time())
            match = _FINISHED.search(log)
            failed = [name for name, node in nodes.items() if node.returncode is not None]
            if failed or time.monotonic() > deadline:
                logs = '\n'.join(f'--- {name}\n{nodes[name].stderr()[-2000:]}'
                                 for name in (failed or nodes))
                raise RuntimeError(f'lockstep run of {steps} steps failed '
                                   f'({"exited: " + ", ".join(failed) if failed else "timeout"})'
                                   f'\n{logs}')
        cpu_end = (children_cpu_seconds(markers), time.process_time())
        if executor is not None:
            end = time.monotonic() + 5.0
            while len(values) < steps and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.02)
    finally:
        for node in nodes.values():
            node.stop()
            node.close()
    count, seconds = int(match.group(1)), float(match.group(2))
    cpu = {('one process (five nodes)' if one_process else name):
           (cpu_end[0].get(marker, 0.0) - cpu_start[0].get(marker, 0.0)) / count
           for name, marker in zip(processes, markers)}
    if record:
        cpu['recorder (this process)'] = (cpu_end[1] - cpu_start[1]) / count
    result = {'steps': count, 'seconds': seconds, 'steps_per_second': count / seconds,
              'start_seconds': time.monotonic() - started - seconds, 'cpu_per_step': cpu}
    if profile is not None:
        result['profile'] = profile_split(profile_path, profile, count)
    folder.cleanup()
    if recorder is not None:
        received = np.array(values)
        result['received'] = int(received.size)
        # Only a complete record lines up with the offline loop sample by
        # sample: the recorder is no part of the lockstep, so it loses
        # samples when it lags more than the history depth behind.
        result['max_offline_difference'] = (
            # Message k of the output is of the instant t_k, as sample k offline.
            float(np.max(np.abs(received[:steps] - offline_output(steps))))
            if received.size == steps else math.nan)
        executor.remove_node(recorder)
        recorder.destroy_node()
    return result


def _recorded(run):
    if not run['record']:
        return '-'
    lost = run['steps'] - run['received']
    return f'{run["received"]}' + (f' ({lost} lost)' if lost else '')


def _rtt_row(name, stats):
    return [name, stats['count'], *(f'{stats[key] * 1e3:.3f} ms'
                                    for key in ('mean', 'median', 'p99', 'max')),
            f'{stats["cpu_per_round_trip"] * 1e6:.0f} us']


def _options(parser):
    parser.add_argument(
        '--profile-node', default=None, metavar='NODE',
        help='node to run once more under the CPU-time profiler (default: '
             'hybrid_controller, or none with --quick); "none" to skip')


def _measure(args):
    """Run the lockstep layouts and the round trips; print the tables."""
    skip = skipped('ros_loop')
    if skip:
        return skip
    sizes = SIZES[args.quick]
    env = enter_bench_domain()
    rclpy.init()
    try:
        before = round_trip(env, sizes['round_trips'])
        single = round_trip(env, sizes['round_trips'], executor='single_threaded')
        runs = []
        for steps in sizes['lengths']:
            for layout, (executor_name, one_process, follow_clock) in LAYOUTS.items():
                runs.append({'layout': layout, 'record': False, **run_lockstep(
                    env, steps, False, 60.0 + steps / 50.0, executor_name=executor_name,
                    one_process=one_process, follow_clock=follow_clock)})
        steps = sizes['recorded']
        runs.append({'layout': next(iter(LAYOUTS)), 'record': True,
                     **run_lockstep(env, steps, True, 60.0 + steps / 50.0)})
        profiled = args.profile_node or (None if args.quick else 'hybrid_controller')
        if profiled == 'none':
            profiled = None
        if profiled is not None:
            steps = sizes['profiled']
            profile_run = run_lockstep(env, steps, False, 60.0 + steps / 50.0, profiled)
        after = round_trip(env, sizes['round_trips'])
    finally:
        rclpy.try_shutdown()
    rtt = min(before['median'], after['median'])
    bound = 1.0 / (2.0 * rtt)
    print_table('Baseline: Float64 ping-pong between two processes, reliable keep-last QoS',
                ['executor, measured', 'round trips', 'mean RTT', 'median', 'p99', 'max',
                 'pinger CPU per round trip'],
                [_rtt_row('EventsExecutor, before the loops', before),
                 _rtt_row('EventsExecutor, after the loops', after),
                 _rtt_row('single-threaded, before the loops', single)])
    cores = len(os.sched_getaffinity(0))
    rows = []
    for run in runs:
        cpu_bound = cores / sum(run['cpu_per_step'].values())
        run['cpu_bound_steps_per_second'] = cpu_bound
        rows.append([
            run['layout'], run['steps'], '1 (recorder)' if run['record'] else '0',
            format_count(run['steps_per_second']), f'{run["seconds"]:.2f} s',
            format_ratio(ratio(run['steps_per_second'], bound)),
            f'{cpu_bound:.0f}', format_ratio(ratio(run['steps_per_second'], cpu_bound)),
            _recorded(run), f'{run["max_offline_difference"]:.1e}'
            if run['record'] and math.isfinite(run['max_offline_difference']) else '-'])
    print_table(f'Lockstep loop (4-hop bound 1/(2 RTT) = {bound:.0f} steps/s, RTT the better '
                f'median EventsExecutor round trip {rtt * 1e3:.3f} ms; CPU bound = {cores} '
                'cores / CPU time per step)',
                ['layout', 'steps', 'extra subscribers', 'steps/s', 'wall time',
                 'vs 1/(2 RTT)', 'CPU bound', 'vs CPU bound', 'outputs recorded',
                 'max abs(y - offline) [m]'], rows)
    longest = {layout: max((run for run in runs if run['layout'] == layout
                            and not run['record']), key=lambda run: run['steps'])
               for layout in LAYOUTS}
    names = list(dict.fromkeys(name for run in longest.values() for name in run['cpu_per_step']))
    cpu_rows = [[name] + [f'{run["cpu_per_step"][name] * 1e6:.0f} us'
                          if name in run['cpu_per_step'] else '-' for run in longest.values()]
                for name in names]
    totals = [sum(run['cpu_per_step'].values()) for run in longest.values()]
    cpu_rows.append(['total'] + [f'{total * 1e6:.0f} us' for total in totals])
    cpu_rows.append(['total / wall time per step (cores busy)']
                    + [f'{total * run["steps_per_second"]:.2f}'
                       for total, run in zip(totals, longest.values())])
    print_table('CPU time per lockstep step by process (longest runs)',
                ['process'] + [f'{layout}, {run["steps"]} steps'
                               for layout, run in longest.items()], cpu_rows)
    results = {}
    if profiled is not None:
        parts = profile_run['profile']
        busy = sum(parts.values())
        print_table(f'Profile of {profiled} (five processes, EventsExecutor), CPU time of the '
                    f'thread that runs the callbacks, {profile_run["steps"]} steps '
                    f'({profile_run["steps_per_second"]:.0f} steps/s with the profiler)',
                    ['part', 'CPU time per step', 'share'],
                    [[name, f'{seconds * 1e6:.0f} us', format_ratio(ratio(seconds, busy))]
                     for name, seconds in parts.items()])
        results['profile'] = {'node': profiled, **profile_run}
    best = longest[next(iter(LAYOUTS))]
    achieved = ratio(best['steps_per_second'], bound)
    met = achieved >= TARGET_OF_BOUND
    print(f'Target: five processes >= {TARGET_OF_BOUND:.0%} of 1/(2 RTT): '
          f'{"MET" if met else "NOT MET"} ({best["steps_per_second"]:.0f} steps/s over '
          f'{best["steps"]} steps = {achieved:.0%} of {bound:.0f}; one process: '
          f'{longest["one process, EventsExecutor"]["steps_per_second"]:.0f} steps/s)')
    return {
        'benchmark': 'ros_loop', 'quick': args.quick, 'round_trip': {
            'before': before, 'after': after, 'single_threaded': single, 'median': rtt},
        'four_hop_steps_per_second': bound, 'runs': runs,
        'target': {'fraction_of_bound': TARGET_OF_BOUND, 'met': met, 'achieved': achieved},
        **results,
    }


if __name__ == '__main__':
    sys.exit(run_benchmark(__doc__, _measure, _options))
