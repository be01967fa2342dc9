"""
The lockstep graph, five node processes over DDS, against the offline loop.

The nodes run with their defaults (the paper's test on the calibrated plant,
inverse feedforward predicting one sample ahead, hybrid control) for a
short run; a recorder in this process collects the loop's topics. The start
handshake guarantees that no sample is missed: the recorder subscribes to
``displacement`` last, after its other subscriptions have matched their
publishers, and the plant waits for that subscription
(``expected_displacement_subscribers: 2``) before sample 0. The processes
are then stopped with SIGINT. The graph runs once on each executor a node
process can choose, once with the five nodes in one process
(``one_process``), once more with the reference generator's preview
instead of the compensator's prediction, and once with the plant and the
compensator's model starting from an initial hysteretic state ``z0``, as a
parameter file of ``hvi-identify`` sets it.

ROS domain: this module's own (see ``ros_test_env``); discovery stays on
this host.
"""

import signal

from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, paper_test_setpoint,
)
from hvi_ros.experiment.design import PAPER_TABLE1
from hvi_ros.nodes import feedforward_compensator
from hvi_ros.ros.executors import EXECUTORS
from hvi_ros.ros.graph_processes import ros_environment, start_graph
from hvi_ros.ros.parameters import INITIAL_VOLTAGE
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
STEPS = 300
DT = CALIBRATED_PLANT.dt
TOPICS = ('drive_voltage', 'displacement_setpoint', 'feedforward_voltage',
          'measured_displacement')
Z0 = -0.3e-6
"""Initial hysteretic state of the plant and of the compensator's model [m]."""
START_TIMEOUT = scaled(60.0)
RUN_TIMEOUT = scaled(60.0)
# The compensator's default horizon, and a preview horizon of its own.
(HORIZON,) = [spec.default for spec in feedforward_compensator.FeedforwardCompensator.all_params()
              if spec.name == 'prediction_samples']
PREVIEW = HORIZON - 0.25
MODES = {'prediction': {},
         'preview': {'reference_generator': {'publish_preview': True,
                                             'preview_samples': PREVIEW},
                     'feedforward_compensator': {'preview': True}},
         'initial_state': {'plant_simulator': {'z0': Z0}, 'feedforward_compensator': {'z0': Z0}}}
# Prediction on every executor and in one process; preview and the initial
# state on the default executor, one process per node.
RUNS = [(executor, 'prediction', 'processes') for executor in EXECUTORS] + [
    (EXECUTORS[0], 'prediction', 'one_process'), (EXECUTORS[0], 'preview', 'processes'),
    (EXECUTORS[0], 'initial_state', 'processes')]


def _z0(case):
    """Return the initial hysteretic state of a run [m]."""
    return Z0 if case[1] == 'initial_state' else 0.0


def _logs(processes):
    return '\n'.join(f'--- {name} (exit {process.returncode})\n{process.stderr()[-1500:]}'
                     for name, process in processes.items())


def _shared_libraries(pid):
    with open(f'/proc/{pid}/maps') as maps:
        return {line.split()[-1] for line in maps if '.so' in line}


@pytest.fixture(scope='module', params=RUNS, ids=['-'.join(run) for run in RUNS])
def case(request):
    return request.param


@pytest.fixture(scope='module')
def run(case, context):
    """Run the graph on an executor; return what was recorded and how the nodes ended."""
    executor_name, mode, layout = case
    recorder = TopicRecorder(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    values = {topic: recorder.record(topic) for topic in TOPICS}
    processes = start_graph(ros_environment(DOMAIN_ID), parameters={
        'plant_simulator': {'steps': STEPS, 'expected_displacement_subscribers': 2,
                            **MODES[mode].get('plant_simulator', {})},
        **{node: values for node, values in MODES[mode].items()
           if node != 'plant_simulator'}}, executor=executor_name,
        one_process=layout == 'one_process')
    try:
        def alive():
            return all(process.returncode is None for process in processes.values())

        connected = spin_until(executor, lambda: not alive() or all(
            recorder.publisher_count(topic) >= 1 for topic in TOPICS), START_TIMEOUT)
        assert connected and alive(), 'graph did not come up\n' + _logs(processes)
        libraries = {name: _shared_libraries(process.pid)
                     for name, process in processes.items()}
        values['displacement'] = recorder.record('displacement')
        done = spin_until(executor, lambda: not alive() or (
            len(values['displacement']) >= STEPS
            and len(values['drive_voltage']) >= STEPS), RUN_TIMEOUT)
        assert done and alive(), (
            f'run incomplete: {len(values["drive_voltage"])} of {STEPS} drive voltages\n'
            + _logs(processes))
        # Nothing may follow the last sample.
        spin_until(executor, lambda: False, 0.5)
    finally:
        codes = {name: process.stop(signal.SIGINT) for name, process in processes.items()}
        logs = {name: process.stderr() for name, process in processes.items()}
        for process in processes.values():
            process.close()
        executor.remove_node(recorder)
        recorder.destroy_node()
    yield {'values': {topic: np.array(data) for topic, data in values.items()},
           'codes': codes, 'logs': logs, 'libraries': libraries}


@pytest.fixture(scope='module')
def offline(case):
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                      'inverse', 'hybrid', v_start=INITIAL_VOLTAGE, prediction_samples=HORIZON,
                      plant_z0=_z0(case), model_z0=_z0(case))
    rest = loop.plant.displacement
    t = np.arange(STEPS) * DT
    model = CALIBRATED_HYSTERESIS
    preview = (paper_test_setpoint(t + PREVIEW * DT, model.k_v, model.y0)
               if case[1] == 'preview' else None)
    return rest, run_closed_loop(loop, paper_test_setpoint(t, model.k_v, model.y0), DT,
                                 preview=preview)


def test_every_sample_arrives_once(run):
    values = run['values']
    # One message per sample on every loop topic: the output the last drive
    # leads to would open a sample that is not run.
    for topic in ('displacement', *TOPICS):
        assert len(values[topic]) == STEPS, topic


def test_graph_reproduces_the_offline_loop(run, offline):
    rest, result = offline
    values = run['values']
    assert values['displacement'][0] == rest == result.y_a[0]
    # Message k of every topic is of the instant t_k, as sample k offline.
    np.testing.assert_allclose(values['displacement'][:STEPS], result.y_a, rtol=1e-9,
                               atol=0.0)
    np.testing.assert_allclose(values['drive_voltage'], result.v, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(values['displacement_setpoint'], result.y_d, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(values['feedforward_voltage'], result.v_ff, rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(values['measured_displacement'][:STEPS], result.y_m,
                               rtol=1e-9, atol=0.0)


def test_the_run_tracks_the_setpoint_at_the_same_instant(run, case):
    # Independent of the offline loop: the hybrid loop follows the paper's
    # test within the error of Table 1's hybrid row (0.052 um), output and
    # setpoint of the same instant, start-up included; from an initial state
    # z0 the setpoint starts 0.3 um off the rest position, which the loop
    # takes up within 20 samples.
    values = run['values']
    error = values['displacement'][:STEPS] - values['displacement_setpoint']
    start = 20 if _z0(case) else 0
    assert np.max(np.abs(error[start:])) < PAPER_TABLE1['hybrid']['max_error_m']
    assert np.max(np.abs(error)) < abs(Z0) + PAPER_TABLE1['hybrid']['max_error_m']


def test_sigint_ends_every_node_cleanly(run):
    assert run['codes'] == dict.fromkeys(run['codes'], 0), run['logs']
    for name, log in run['logs'].items():
        assert 'Traceback' not in log, f'{name}:\n{log}'
    assert 'finished 300 samples' in run['logs']['plant_simulator']


def test_the_nodes_run_without_numba(run):
    # Their kernels run as Python: numba's LLVM would double their memory.
    for name, libraries in run['libraries'].items():
        assert not [library for library in libraries if 'llvmlite' in library
                    or 'numba' in library], name
