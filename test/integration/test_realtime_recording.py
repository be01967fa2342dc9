"""
A real-time loop recorded to a bag, identified from it, and stopped by Ctrl-C.

The five nodes run in real time, in processes of their own, with the
recorder as the launch file's ``record:=true`` starts it (stamps for
simulated time and ``displacement`` subscribed last): without a ``/clock``
it stamps with the publication times and records every topic. Driven by the
identification drive of ``config/identification_realtime.yaml`` (its nodes
in one process) for five cycles, the bag, mcap or sqlite3, identifies with
``hvi-identify``'s defaults (pairing on time) to within 5 % of the
simulated stack's ``k_v``. Ctrl-C (SIGINT to the process group), ten times
over: every process ends with status 0, the bag is complete and its last
drive is the controller's rest voltage, parked by the stop.
"""

import os
from pathlib import Path
import signal

from hvi_ros.bags import read_float64_topics
from hvi_ros.bags.identify_bag import identify_bag
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.nodes.bag_recorder import DEFAULT_TOPICS
from hvi_ros.ros.graph_processes import GRAPH_NODES, recording_parameters, ros_environment
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
START_TIMEOUT = scaled(120.0)
STOP_TIMEOUT = scaled(30.0)
DRIVE = Path(__file__).resolve().parents[2] / 'config' / 'identification_realtime.yaml'
REALTIME = {'time_mode': 'realtime', 'sample_rate_hz': 1000.0}
REST_VOLTAGE = 15.0
STOPS = 10


@pytest.fixture
def observer(context):
    """Return ``(executor, measurements)``: the measurements that a node of the test hears."""
    recorder = TopicRecorder(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    yield executor, recorder.record('measured_displacement')
    executor.remove_node(recorder)
    recorder.destroy_node()


def _cycles(measured, low=8e-6, high=22e-6):
    """Return how many cycles of the identification drive the measurements went through."""
    cycles, rising = 0, False
    for value in measured:
        if rising and value > high:
            cycles, rising = cycles + 1, False
        elif value < low:
            rising = True
    return cycles


def _subscribed_and_then(samples):
    """Return ``enough``: ``samples`` measurements after the recorder subscribed its last topic."""
    since = []

    def enough(measured, log):
        if not since and 'subscribing /displacement' in log():
            since.append(len(measured))
        return bool(since) and len(measured) >= since[0] + samples

    return enough


def _run_and_stop(start_process, observer, bag, enough, drive=False, storage='mcap'):
    """
    Run the real-time graph and its recorder until ``enough(measurements, log)``, then Ctrl-C.

    ``drive``: the identification drive, its nodes in one process; else each node its own.
    """
    executor, measured = observer
    del measured[:]
    env = ros_environment(DOMAIN_ID)
    if drive:
        processes = [start_process('one_process', env, params_files=(str(DRIVE),),
                                   arguments=('--nodes', ','.join(GRAPH_NODES)),
                                   process_group=0)]
    else:
        processes = [start_process(GRAPH_NODES[0], env, parameters=REALTIME, process_group=0)]
        processes += [start_process(node, env, parameters=REALTIME,
                                    process_group=processes[0].pid)
                      for node in GRAPH_NODES[1:]]
    first = processes[0]
    processes.append(start_process(
        'bag_recorder', env, parameters={**recording_parameters(str(bag)), 'storage': storage},
        process_group=first.pid))
    recorder = processes[-1]
    running = spin_until(executor, lambda: enough(measured, recorder.stderr) or any(
        process.returncode is not None for process in processes), START_TIMEOUT)
    logs = '\n'.join(f'--- {process.node}\n{process.stderr()[-2000:]}'
                     for process in processes)
    assert running and all(process.returncode is None for process in processes), logs
    os.killpg(first.pid, signal.SIGINT)  # the terminal's Ctrl-C
    codes = {process.node: process.wait(STOP_TIMEOUT) for process in processes}
    logs = '\n'.join(f'--- {process.node} (exit {codes[process.node]})\n'
                     f'{process.stderr()[-3000:]}' for process in processes)
    assert codes == dict.fromkeys(codes, 0), logs
    assert 'Traceback' not in logs, logs
    return logs


def _assert_complete(bag, logs):
    """Every loop topic recorded, stamped on the system clock, in order."""
    assert (Path(bag) / 'metadata.yaml').is_file(), logs
    recorded = read_float64_topics(bag, list(DEFAULT_TOPICS))
    for series in recorded.values():
        assert series.values.size > 0, (series.topic, logs)
        assert series.t_ns[0] > 0 and np.all(np.diff(series.t_ns) >= 0), (series.topic, logs)
    return recorded


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_realtime_recording_of_the_identification_drive_identifies_with_the_defaults(
        tmp_path, start_process, terminal_signals, observer, storage):
    """Five cycles of the 0.5 Hz drive at 100 Hz; ``k_v`` within 5 % of the stack's."""
    bag = tmp_path / 'identification'
    logs = _run_and_stop(start_process, observer, bag,
                         lambda measured, log: len(measured) >= 1000 and _cycles(measured) >= 5,
                         drive=True, storage=storage)
    _assert_complete(bag, logs)
    found = identify_bag(str(bag))
    verdict = found.verdict
    assert verdict.accepted, verdict.summary()
    assert verdict.params.k_v == pytest.approx(CALIBRATED_HYSTERESIS.k_v, rel=0.05), (
        verdict.summary())


def test_ctrl_c_of_the_realtime_graph_ends_with_a_complete_bag_and_a_parked_drive(
        tmp_path, start_process, terminal_signals, observer):
    """
    SIGINT to the process group, ten times: status 0, a complete bag, the drive at rest.

    Each stop comes 2000 measurements after the recorder subscribed its last topic, so
    that every subscription has matched (on a loaded machine that takes seconds).
    """
    for stop in range(STOPS):
        bag = tmp_path / f'stop_{stop}'
        logs = _run_and_stop(start_process, observer, bag, _subscribed_and_then(2000))
        recorded = _assert_complete(bag, logs)
        assert recorded['drive_voltage'].values[-1] == REST_VOLTAGE, (stop, logs)
