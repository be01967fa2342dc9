"""
Two lockstep graphs side by side, in namespaces ``/a`` and ``/b``.

Each node runs with ``--ros-args -r __ns:=/<graph> -r /clock:=clock``, the
recommended way (see :mod:`hvi_ros.ros.timing`): the relative target puts
each graph's clock into its namespace, so the two time masters do not drive
each other's reference generator. The graphs run different configurations
and each must reproduce its own offline loop, every sample once. Graph
``/a`` is stopped with SIGINT, ``/b`` with SIGTERM.

ROS domain: this module's own (see ``ros_test_env``); discovery stays on
this host.
"""

import signal

from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST,
    paper_test_setpoint,
)
from hvi_ros.nodes import feedforward_compensator
from hvi_ros.ros.graph_processes import ros_environment, start_graph
from hvi_ros.ros.parameters import INITIAL_VOLTAGE
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
STEPS = 200
DT = CALIBRATED_PLANT.dt
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
# Graph b: half the paper's amplitude, the paper's observer, feedforward only.
B_AMPLITUDE = 0.5 * K_V * PAPER_TEST['v_amplitude']
GRAPHS = {
    'a': {'plant_simulator': {'steps': STEPS, 'expected_displacement_subscribers': 2}},
    'b': {'plant_simulator': {'steps': STEPS, 'expected_displacement_subscribers': 2},
          'reference_generator': {'amplitude_m': B_AMPLITUDE},
          'feedforward_compensator': {'method': 'paper'},
          'hybrid_controller': {'mode': 'feedforward'}},
}
STOP_SIGNALS = {'a': signal.SIGINT, 'b': signal.SIGTERM}
TIMEOUT = scaled(90.0)
# The compensators run with their default prediction horizon.
(HORIZON,) = [spec.default for spec in feedforward_compensator.FeedforwardCompensator.all_params()
              if spec.name == 'prediction_samples']


def _offline(graph):
    t = np.arange(STEPS) * DT
    if graph == 'a':
        y_d = paper_test_setpoint(t, K_V, Y0)
        loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                          'inverse', 'hybrid', v_start=INITIAL_VOLTAGE,
                          prediction_samples=HORIZON)
    else:
        y_d = K_V * (PAPER_TEST['v_mean'] - 0.5 * PAPER_TEST['v_amplitude']
                     * np.cos(2.0 * np.pi * PAPER_TEST['frequency_hz'] * t)) + Y0
        loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                          'paper', 'feedforward', v_start=INITIAL_VOLTAGE,
                          prediction_samples=HORIZON)
    return run_closed_loop(loop, y_d, DT)


@pytest.fixture(scope='module')
def run(context):
    """Run both graphs at once; return the recordings, clock publishers and exits."""
    recorder = TopicRecorder(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    env = ros_environment(DOMAIN_ID)
    drive = {graph: recorder.record(f'/{graph}/drive_voltage') for graph in GRAPHS}
    processes = {graph: start_graph(env, namespace=f'/{graph}', parameters=parameters,
                                    remaps=[('/clock', 'clock')])
                 for graph, parameters in GRAPHS.items()}
    everything = [process for graph in processes.values() for process in graph.values()]
    try:
        def alive():
            return all(process.returncode is None for process in everything)

        assert spin_until(executor, lambda: not alive() or all(
            recorder.publisher_count(f'/{graph}/drive_voltage') >= 1 for graph in GRAPHS),
            TIMEOUT) and alive()
        output = {graph: recorder.record(f'/{graph}/displacement') for graph in GRAPHS}
        assert spin_until(executor, lambda: not alive() or all(
            len(output[graph]) >= STEPS and len(drive[graph]) >= STEPS
            for graph in GRAPHS), TIMEOUT) and alive()
        spin_until(executor, lambda: False, 0.5)
        clocks = {topic: recorder.count_publishers(topic)
                  for topic in ('/clock', '/a/clock', '/b/clock')}
    finally:
        codes = {graph: {name: process.stop(STOP_SIGNALS[graph])
                         for name, process in nodes.items()}
                 for graph, nodes in processes.items()}
        logs = {graph: {name: process.stderr() for name, process in nodes.items()}
                for graph, nodes in processes.items()}
        for process in everything:
            process.close()
        executor.remove_node(recorder)
        recorder.destroy_node()
    yield {'drive': drive, 'output': output, 'clocks': clocks, 'codes': codes, 'logs': logs}


def test_each_graph_has_its_own_clock(run):
    assert run['clocks'] == {'/clock': 0, '/a/clock': 1, '/b/clock': 1}


@pytest.mark.parametrize('graph', GRAPHS)
def test_each_graph_reproduces_its_own_offline_loop(run, graph):
    drive, output = np.array(run['drive'][graph]), np.array(run['output'][graph])
    assert drive.size == output.size == STEPS
    result = _offline(graph)
    np.testing.assert_allclose(drive, result.v, rtol=1e-9, atol=0.0)
    # Message k of the output is of the instant t_k, as sample k offline.
    np.testing.assert_allclose(output[:STEPS], result.y_a, rtol=1e-9, atol=0.0)


def test_graphs_differ(run):
    # Half the amplitude in b: its drive swings less than a's.
    swing = {graph: np.ptp(run['drive'][graph]) for graph in GRAPHS}
    assert swing['b'] < 0.75 * swing['a']


@pytest.mark.parametrize('graph', GRAPHS)
def test_sigint_and_sigterm_end_every_node_cleanly(run, graph):
    assert run['codes'][graph] == dict.fromkeys(run['codes'][graph], 0), run['logs'][graph]
    for name, log in run['logs'][graph].items():
        assert 'Traceback' not in log, f'{graph}/{name}:\n{log}'
