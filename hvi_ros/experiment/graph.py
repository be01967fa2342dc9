"""
The paper's experiment through the ROS graph, each run recorded to a bag by ``bag_recorder``.

The same runs are made with the offline loop; the report gives the largest
difference between the two (lockstep determinism).
"""

from contextlib import contextmanager
import os
import shutil
import time

from hvi_ros.bags import read_float64_topics
from hvi_ros.bags.identify_bag import identify_bag, params_file
from hvi_ros.core.loop_delay import identify_loop_delay
from hvi_ros.core.presets import CALIBRATED_PLANT, PAPER_TEST
from hvi_ros.experiment.design import (
    DELAY_REMOVAL, DELAY_RUN, delay_run_samples, EXPERIMENT_ROWS, ROW_LABELS,
)
from hvi_ros.experiment.offline import paper_test_run, paper_test_times, TEST_START_VOLTAGE
from hvi_ros.experiment.report import table_row
from hvi_ros.files import write_files_atomically, write_json_atomically
from hvi_ros.ros.graph_processes import (
    GRAPH_NODES, NodeProcess, recording_parameters, RECORDING_PLANT, ros_environment, start_graph,
)
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor

__all__ = ['RECORDED_TOPICS', 'record_lockstep_run', 'recorded_graph', 'row_parameters',
           'run_graph', 'sine_setpoint']

RECORDED_TOPICS = ('displacement_setpoint', 'feedforward_voltage', 'drive_voltage',
                   'displacement', 'measured_displacement')
"""Topics every run records."""

_STALL_TIMEOUT_S = 60.0
_DRAIN_S = 0.5


def sine_setpoint(k_v, y0, v_mean, v_amplitude, frequency_hz):
    """
    Return the reference generator's parameters of ``k_v (v_mean - v_amplitude cos) + y0``.

    ``k_v`` [m/V], ``y0`` [m], the drive's mean and amplitude [V] and ``frequency_hz``.
    """
    return {'kind': 'sine', 'amplitude_m': k_v * v_amplitude,
            'offset_m': k_v * v_mean + y0, 'frequency_hz': frequency_hz,
            'phase_rad': -0.5 * np.pi}


@contextmanager
def recorded_graph(env, bag, recorder_parameters, parameters, nodes, one_process, label,
                   observed):
    """
    Start a bag recorder and a graph, and observe some of its topics from this process.

    Parameters
    ----------
    env : mapping
        Environment of the processes.
    bag : str
        Bag folder to write; an existing one is replaced.
    recorder_parameters, parameters : mapping
        Parameters of the recorder besides ``output``, and of the nodes by name.
    nodes : sequence of str
        Nodes of the graph.
    one_process : bool
        Whether the nodes share one process.
    label : str
        Name of the run in messages.
    observed : sequence of str
        Float64 topics this process keeps every value of.

    Yields
    ------
    tuple
        The observer's executor, the values by topic, the processes (``graph``, ``recorder``).

    Raises
    ------
    RuntimeError
        If the recorder or a node does not end with status 0, with its log.

    """
    if os.path.exists(bag):
        shutil.rmtree(bag)
    recorder = NodeProcess('bag_recorder', env, parameters={'output': bag,
                                                            **recorder_parameters})
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    observer = TopicRecorder('hvi_experiment_observer', context=context)
    values = {topic: [] for topic in observed}
    for topic, kept in values.items():
        observer.observe(topic, kept.append)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(observer)
    graph = start_graph(env, parameters=parameters, nodes=nodes, one_process=one_process)
    try:
        yield executor, values, {'graph': graph, 'recorder': recorder}
        if recorder_parameters.get('stop_after_messages'):
            # It stops by itself once it has every sample, however long a
            # recorder starved of CPU takes to get there.
            spin_until(executor, lambda: recorder.returncode is not None, _STALL_TIMEOUT_S)
        else:  # Let it take what is still in flight before it closes.
            spin_until(executor, lambda: False, _DRAIN_S)
        code = recorder.stop()
        if code != 0:
            raise RuntimeError(f'{label}: the bag recorder ended with {code}:\n'
                               f'{recorder.stderr()[-2000:]}')
    finally:
        codes = {node: process.stop() for node, process in graph.items()}
        logs = {node: process.stderr() for node, process in graph.items()}
        for process in [*graph.values(), recorder]:
            process.close()
        executor.shutdown()
        observer.destroy_node()
        rclpy.try_shutdown(context=context)
    failed = {node: code for node, code in codes.items() if code != 0}
    if failed:
        details = '\n'.join(f'{node}: {logs[node][-1500:]}' for node in failed)
        raise RuntimeError(f'{label}: nodes ended with {failed}:\n{details}')


def record_lockstep_run(env, bag, steps, parameters, nodes=GRAPH_NODES, say=print,
                        label='run', one_process=True):
    """
    Run the lockstep graph for ``steps`` samples, recorded to a bag.

    Parameters
    ----------
    env, bag, parameters, nodes
        As for :func:`recorded_graph`.
    steps : int
        Samples to simulate.
    say : callable, optional
        Takes a progress line.
    label : str, optional
        Name of the run in messages.
    one_process : bool, optional
        Whether the nodes share one process.

    Raises
    ------
    RuntimeError
        If the run stalls or a process fails, with its log.

    """
    topics = [topic for topic in RECORDED_TOPICS
              if topic != 'feedforward_voltage' or 'feedforward_compensator' in nodes]
    # The recorder subscribes to the plant's output only once it hears every
    # other topic, and the plant starts only once the recorder subscribes.
    # The last message of a run is the last sample's drive.
    recorder = {**recording_parameters(), 'topics': topics, 'stop_after_messages': steps,
                'stop_topic': 'drive_voltage'}
    parameters = {node: dict(values) for node, values in parameters.items()}
    # The plant starts once the sensor, the recorder and the observer below
    # subscribe to its output.
    parameters.setdefault('plant_simulator', {}).update(
        steps=steps, expected_displacement_subscribers=(
            RECORDING_PLANT['expected_displacement_subscribers'] + 1))
    started = time.monotonic()
    with recorded_graph(env, bag, recorder, parameters, nodes, one_process, label,
                        ['displacement']) as (executor, values, processes):
        outputs = values['displacement']
        plant = processes['graph']['plant_simulator']

        def finished():
            # The plant logs once it has taken the last sample's drive.
            return len(outputs) >= steps and f'finished {steps} samples' in plant.stderr()

        seen = -1
        while not finished():
            # A run that makes no progress for a while has failed.
            if not spin_until(executor, lambda: len(outputs) > seen or finished(),
                              _STALL_TIMEOUT_S):
                raise RuntimeError(
                    f'{label}: no progress for {_STALL_TIMEOUT_S:.0f} s after {len(outputs)} '
                    f'of {steps} outputs; plant log:\n'
                    f'{plant.stderr()[-1500:]}\n'
                    f'recorder log:\n{processes["recorder"].stderr()[-1500:]}')
            seen = len(outputs)
        elapsed = time.monotonic() - started
    say(f'      {steps} samples in {elapsed:.1f} s '
        f'({steps / elapsed:.0f} samples/s with start-up)')


_TEST_TOPICS = ('displacement_setpoint', 'displacement', 'measured_displacement',
                'drive_voltage')


def _read_run(bag, steps, topics=_TEST_TOPICS):
    """Read a run's bag; the first ``steps`` messages of every topic must be there."""
    recorded = read_float64_topics(bag, list(topics))
    short = {topic: series.values.size for topic, series in recorded.items()
             if series.values.size < steps}
    if short:
        raise RuntimeError(f'{bag}: the bag misses samples of a {steps}-sample run: {short}')
    return {topic: series.values[:steps] for topic, series in recorded.items()}


def row_parameters(name, model, reference, horizon):
    """
    Return the node parameters, by node name, of row ``name`` of the paper's test.

    With the identified ``model``, the ``reference`` generator's parameters and the
    loop delay ``horizon`` [samples] to remove where the row does.
    """
    feedforward, mode, removal = EXPERIMENT_ROWS[name]
    model_values = {**model.to_dict(), 'initial_voltage': TEST_START_VOLTAGE}
    return {
        'plant_simulator': {'initial_voltage': TEST_START_VOLTAGE},
        'reference_generator': {**reference, 'publish_preview': removal == 'preview',
                                'preview_samples': horizon},
        'feedforward_compensator': {
            **model_values, 'method': 'inverse' if feedforward == 'none' else feedforward,
            'prediction_samples': horizon if removal == 'prediction' else 0.0,
            'preview': removal == 'preview'},
        # The controller holds the linear part of the model only.
        'hybrid_controller': {**{name: model_values[name] for name in (
            'k_v', 'y0', 'initial_voltage')}, 'mode': mode},
    }


def run_graph(output, identification, say, domain_id, one_process=True):
    """
    Run the experiment through the ROS graph and return its results.

    Parameters
    ----------
    output : str
        Output folder; bags go to ``output/bags``.
    identification : dict
        The identification run, as ``IDENTIFICATION_DRIVE``.
    say : callable
        Takes a progress line.
    domain_id : int
        ROS domain of the processes.
    one_process : bool, optional
        Whether the nodes of each run share one process.

    Returns
    -------
    dict
        ``rows``, ``model``, ``identification``, ``loop_delay``, ``series``,
        ``id_record`` and ``lockstep_vs_offline``.

    """
    env = ros_environment(domain_id)
    bags = os.path.join(output, 'bags')
    os.makedirs(bags, exist_ok=True)
    dt = CALIBRATED_PLANT.dt
    drive = identification
    id_steps = int(round(drive['cycles'] / drive['frequency_hz'] / dt))
    nominal = drive['nominal_k_v']
    open_loop_nodes = [node for node in GRAPH_NODES if node != 'feedforward_compensator']
    say(f'[1/4] identification run through the ROS graph: {id_steps} samples, open loop')
    id_bag = os.path.join(bags, 'identification')
    # One sample more: the bag then holds the output of the drive of every
    # one of the id_steps samples that the identification pairs.
    record_lockstep_run(env, id_bag, id_steps + 1, {
        'plant_simulator': {'initial_voltage': drive['v_low']},
        'reference_generator': sine_setpoint(
            nominal, 0.0, 0.5 * (drive['v_low'] + drive['v_high']),
            0.5 * (drive['v_high'] - drive['v_low']), drive['frequency_hz']),
        'hybrid_controller': {'mode': 'open_loop', 'k_v': nominal, 'y0': 0.0,
                              'initial_voltage': drive['v_low']},
    }, open_loop_nodes, say, 'identification run', one_process)
    say(f'[2/4] identifying from {id_bag} (drive_voltage, measured_displacement, '
        'paired by sequence)')
    found = identify_bag(id_bag, method='nls', align='sequence')
    verdict = found.verdict
    write_json_atomically(os.path.join(output, 'identification_report.json'), found.to_dict())
    if not verdict.accepted:
        raise RuntimeError(f'{id_bag}: the identified model is {verdict.summary()}')
    model = verdict.params
    write_files_atomically({os.path.join(output, 'identified_params.yaml'):
                            params_file(verdict)})
    say(f'      {found.report.chosen}: fit RMS {found.report.result.rms_error_m * 1e6:.4f} um '
        f'over {found.n_samples} samples')
    delay_steps = delay_run_samples(DELAY_RUN, dt)
    say(f'[3/4] delay run through the ROS graph: {delay_steps} samples of voltage steps')
    delay_bag = os.path.join(bags, 'delay')
    first = DELAY_RUN['levels_v'][0]
    record_lockstep_run(env, delay_bag, delay_steps, {
        'plant_simulator': {'initial_voltage': first},
        'reference_generator': {
            'kind': 'steps', 'step_duration_s': DELAY_RUN['hold_s'],
            'step_levels_m': [DELAY_RUN['nominal_k_v'] * level
                              for level in DELAY_RUN['levels_v']]},
        'hybrid_controller': {'mode': 'open_loop', 'k_v': DELAY_RUN['nominal_k_v'],
                              'y0': 0.0, 'initial_voltage': first},
    }, open_loop_nodes, say, 'delay run', one_process)
    recorded = _read_run(delay_bag, delay_steps, ('drive_voltage', 'measured_displacement'))
    delay = identify_loop_delay(recorded['drive_voltage'], recorded['measured_displacement'])
    say(f'      loop delay {delay.samples:.4f} samples over {delay.steps} steps')
    steps = int(round(PAPER_TEST['cycles'] / PAPER_TEST['frequency_hz'] / dt))
    reference = sine_setpoint(model.k_v, model.y0, PAPER_TEST['v_mean'],
                              PAPER_TEST['v_amplitude'], PAPER_TEST['frequency_hz'])
    t = paper_test_times(dt)
    rows, series, worst = [], {}, 0.0
    for index, name in enumerate(EXPERIMENT_ROWS, 1):
        say(f'[4/4] run {index}/{len(EXPERIMENT_ROWS)} through the ROS graph: '
            f'{ROW_LABELS[name]}, loop delay removed by '
            f'{DELAY_REMOVAL[EXPERIMENT_ROWS[name][2]]}')
        bag = os.path.join(bags, name)
        record_lockstep_run(env, bag, steps,
                            row_parameters(name, model, reference, delay.samples),
                            GRAPH_NODES, say, name, one_process)
        recorded = _read_run(bag, steps)
        # Message k of every topic is of the instant t_k: the same instant.
        y_d, y_a, y_m, v = (recorded[topic] for topic in _TEST_TOPICS)
        rows.append(table_row(name, y_d, y_a, y_m, steps // 2))
        series[name] = {'t': t, 'y_d': y_d, 'y_a': y_a, 'y_m': y_m, 'v': v}
        offline = paper_test_run(model, name, delay.samples, t)
        worst = max(worst, float(np.max(np.abs(offline.v - v)) / np.max(np.abs(offline.v))))
    id_series = read_float64_topics(id_bag, ['drive_voltage', 'measured_displacement'])
    return {'rows': rows, 'model': model, 'identification': found.to_dict(),
            'loop_delay': delay.to_dict(), 'series': series, 'lockstep_vs_offline': worst,
            'id_record': {'v': id_series['drive_voltage'].values[:id_steps - 1],
                          'y': id_series['measured_displacement'].values[1:id_steps]}}
