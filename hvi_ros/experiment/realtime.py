"""
The paper's test in real time, recorded to bags.

Every node is clocked (``time_mode: realtime``) but the compensator (``triggered``,
one feedforward per setpoint).

Nodes share no time base, so a row compares setpoint and output at the same
instant of the recorder's receive stamps, interpolated.
"""

import os
import time

from hvi_ros.bags import read_float64_topics
from hvi_ros.core.loop_delay import identify_stamped_loop_delay
from hvi_ros.core.presets import CALIBRATED_PLANT, PAPER_TEST, paper_test_frequency
from hvi_ros.experiment import plots
from hvi_ros.experiment.design import DELAY_RUN, EXPERIMENT_ROWS, REALTIME_RATE_HZ, ROW_LABELS
from hvi_ros.experiment.graph import recorded_graph, row_parameters, sine_setpoint
from hvi_ros.experiment.report import table_row, write_table
from hvi_ros.ros.graph_processes import GRAPH_NODES, ros_environment
from hvi_ros.ros.topic_capture import spin_until
import numpy as np

__all__ = ['REALTIME_ROWS', 'REALTIME_RUNS', 'format_realtime_table', 'measure_realtime_delay',
           'run_realtime', 'score_realtime_run', 'write_realtime_outputs']

REALTIME_ROWS = tuple(name for name, (_, _, removal) in EXPERIMENT_ROWS.items()
                      if removal == 'none')
"""Rows of the experiment run in real time."""

_TOPICS = ('displacement_setpoint', 'displacement', 'measured_displacement', 'drive_voltage')
_START_TIMEOUT_S = 60.0
# Cycles of the drive before the recorded ones: start-up transients.
_WARM_UP_CYCLES = 1.0


# Real-time delay run: each level held this many periods, the response settled after
# _DELAY_WINDOW of them.
_DELAY_HOLD, _DELAY_WINDOW = 60, 20


def _timed(parameters, rate_hz):
    # Clocked real time; the compensator keeps its default timing, one feedforward per setpoint.
    return {node: {**parameters.get(node, {}), 'sample_rate_hz': rate_hz,
                   'time_mode': 'triggered' if node == 'feedforward_compensator' else 'realtime'}
            for node in GRAPH_NODES}


def _realtime_parameters(name, model, rate_hz, loop_delay_s):
    reference = sine_setpoint(model.k_v, model.y0, PAPER_TEST['v_mean'],
                              PAPER_TEST['v_amplitude'], paper_test_frequency(rate_hz))
    parameters = row_parameters(name, model, reference, 0.0)
    # The integral gain follows the measured delay by the controller's own rule.
    parameters['hybrid_controller']['loop_delay_s'] = loop_delay_s
    return _timed(parameters, rate_hz)


def measure_realtime_delay(env, bag, rate_hz, one_process, say):
    """
    Measure the real-time loop's delay from held voltage steps, as the lockstep delay run does.

    Parameters
    ----------
    env : mapping
        Environment of the processes.
    bag : str
        Bag folder to write.
    rate_hz : float
        Sample rate of every node [Hz].
    one_process : bool
        Whether the nodes share one process.
    say : callable
        Takes a progress line.

    Returns
    -------
    hvi_ros.core.loop_delay.LoopDelay
        The delay and its spread in seconds, from the recorder's receive stamps.

    """
    hold_s = max(DELAY_RUN['hold_s'], _DELAY_HOLD / rate_hz)
    levels = DELAY_RUN['levels_v']
    parameters = _timed({
        'reference_generator': {'kind': 'steps', 'step_duration_s': hold_s, 'step_levels_m': [
            DELAY_RUN['nominal_k_v'] * level for level in levels]},
        'hybrid_controller': {'mode': 'open_loop', 'k_v': DELAY_RUN['nominal_k_v'],
                              'y0': 0.0}}, rate_hz)
    say(f'[real time] delay run: {len(levels)} voltage steps held {hold_s * 1e3:g} ms each, '
        f'every node at {rate_hz:g} Hz')
    _record(env, bag, parameters, len(levels) * hold_s, one_process, 'real-time delay run')
    recorded = read_float64_topics(bag, ['drive_voltage', 'measured_displacement'])
    drive, measured = recorded['drive_voltage'], recorded['measured_displacement']
    delay = identify_stamped_loop_delay(drive.t_ns, drive.values, measured.t_ns,
                                        measured.values, 1.0 / rate_hz,
                                        _DELAY_WINDOW / rate_hz)
    say(f'      loop delay {delay.samples * 1e3:.3f} ms (spread {delay.spread * 1e3:.3f} ms) '
        f'over {delay.steps} steps')
    return delay


def _record(env, bag, parameters, seconds, one_process, label):
    """Record a real-time graph until ``seconds`` after every input of the controller flows."""
    flowing = ('displacement_setpoint', 'feedforward_voltage', 'measured_displacement',
               'drive_voltage')
    with recorded_graph(env, bag, {'topics': _TOPICS}, parameters, GRAPH_NODES, one_process,
                        label, flowing) as (executor, values, processes):
        if not spin_until(executor, lambda: all(values.values()), _START_TIMEOUT_S):
            silent = [topic for topic, kept in values.items() if not kept]
            raise RuntimeError(
                f'{label}: no {", ".join(silent)} within {_START_TIMEOUT_S:.0f} s; log:\n'
                f'{processes["graph"]["hybrid_controller"].stderr()[-1500:]}')
        spin_until(executor, lambda: False, seconds)


def score_realtime_run(name, bag, frequency_hz, cycles):
    """
    Score a real-time run from its bag: setpoint and output of the same instant.

    Parameters
    ----------
    name : str
        The row, a key of ``EXPERIMENT_ROWS``.
    bag : str
        The run's bag.
    frequency_hz, cycles : float
        Its drive's frequency [Hz] and the cycles after the warm-up, the last half scored.

    Returns
    -------
    row, series : dict
        The row (with ``plant_rate_hz``, ``drive_rate_hz``) and the scored series.

    Raises
    ------
    RuntimeError
        If the bag holds less than the scored cycles.

    """
    recorded = read_float64_topics(bag, list(_TOPICS))
    output = recorded['displacement']
    # Only outputs between the first and the last message of every topic:
    # the others have a setpoint to interpolate at their instant.
    first = max(series.t_ns[0] for series in recorded.values())
    end = min(series.t_ns[-1] for series in recorded.values())
    start = end - round(0.5 * cycles / frequency_hz * 1e9)
    kept = (output.t_ns >= start) & (output.t_ns <= end)
    if first > start or np.count_nonzero(kept) < 2:
        raise RuntimeError(f'{bag}: less than {0.5 * cycles:g} cycles recorded')
    stamps = output.t_ns[kept]

    def at_output(topic):
        series = recorded[topic]
        return np.interp(stamps, series.t_ns, series.values)

    y_d, y_m, v = (at_output(topic) for topic in
                   ('displacement_setpoint', 'measured_displacement', 'drive_voltage'))
    y_a = output.values[kept]
    seconds = (stamps[-1] - stamps[0]) * 1e-9
    drives = recorded['drive_voltage'].t_ns
    row = {**table_row(name, y_d, y_a, y_m, 0),
           'plant_rate_hz': (stamps.size - 1) / seconds,
           'drive_rate_hz': np.count_nonzero((drives >= stamps[0]) & (drives <= stamps[-1]))
           / seconds}
    return row, {'t': (stamps - stamps[0]) * 1e-9, 'y_d': y_d, 'y_a': y_a, 'y_m': y_m, 'v': v}


REALTIME_RUNS = 3
"""Runs of each real-time row: the table gives their median and their worst."""


def _median_and_worst(runs):
    """Return the run of median true non-linearity, with every run's figures and the worst."""
    ranked = sorted(runs, key=lambda run: run[0]['true']['nonlinearity_pct'])
    row, series = ranked[len(ranked) // 2]  # of an even count, the worse of the middle two
    worst = ranked[-1][0]
    return {**row, 'runs': len(runs),
            'worst': {'true': worst['true'], 'measured': worst['measured']},
            'all_runs': [{key: run[key] for key in ('true', 'plant_rate_hz', 'drive_rate_hz')}
                         for run, _ in runs]}, series


def format_realtime_table(rows):
    """Return real-time rows as Markdown: the median run and the worst, true output."""
    lines = ['| control | runs | true: max error [um], median | worst | true: non-linearity [%], '
             'median | worst | plant, controller achieved [Hz], slowest run |',
             '| --- | ---: | ---: | ---: | ---: | ---: | ---: |']
    for row in rows:
        median, worst = row['true'], row['worst']['true']
        slowest = min(row['all_runs'], key=lambda run: run['drive_rate_hz'])
        lines.append(f'| {ROW_LABELS[row["control"]]} | {row["runs"]} '
                     f'| {median["max_error_m"] * 1e6:.4f} | {worst["max_error_m"] * 1e6:.4f} '
                     f'| {median["nonlinearity_pct"]:.3f} | {worst["nonlinearity_pct"]:.3f} '
                     f'| {slowest["plant_rate_hz"]:.0f}, {slowest["drive_rate_hz"]:.0f} |')
    return '\n'.join(lines) + '\n'


def run_realtime(output, model, say, domain_id, rate_hz=REALTIME_RATE_HZ,
                 cycles=PAPER_TEST['cycles'], one_process=True, rows=REALTIME_ROWS,
                 runs=REALTIME_RUNS):
    """
    Run the rows of :data:`REALTIME_ROWS` in real time and return their table.

    Parameters
    ----------
    output : str
        Output folder; bags go to ``output/bags/realtime_<row>``.
    model : hvi_ros.core.bouc_wen.BoucWenParams
        The identified model.
    say : callable
        Takes a progress line.
    domain_id : int
        ROS domain of the processes.
    rate_hz, cycles : float, optional
        Sample rate of every node [Hz]; cycles after the warm-up, the last half scored.
    one_process : bool, optional
        Whether the nodes of each run share one process.
    rows : sequence of str, optional
        Which rows, keys of ``EXPERIMENT_ROWS``.
    runs : int, optional
        Runs of each row; a row is the median run, with the worst beside it.

    Returns
    -------
    dict
        ``rows``, ``series`` by row, ``rate_hz``, ``frequency_hz``, ``cycles``, ``runs``
        and ``loop_delay_s``.

    """
    env = ros_environment(domain_id)
    bags = os.path.join(output, 'bags')
    os.makedirs(bags, exist_ok=True)
    frequency_hz = paper_test_frequency(rate_hz)
    seconds = (_WARM_UP_CYCLES + cycles) / frequency_hz
    delay = measure_realtime_delay(env, os.path.join(bags, 'realtime_delay'), rate_hz,
                                   one_process, say)
    table, series = [], {}
    for index, name in enumerate(rows, 1):
        scored = []
        for run in range(1, runs + 1):
            say(f'[real time] row {index}/{len(rows)}, run {run}/{runs}: {ROW_LABELS[name]}, '
                f'every node at {rate_hz:g} Hz, drive at {frequency_hz:g} Hz')
            bag = os.path.join(bags, f'realtime_{name}_{run}')
            started = time.monotonic()
            _record(env, bag, _realtime_parameters(name, model, rate_hz, delay.samples),
                    seconds, one_process, f'real-time {name}')
            scored.append(score_realtime_run(name, bag, frequency_hz, cycles))
            row = scored[-1][0]
            say(f'      {time.monotonic() - started:.1f} s; plant at {row["plant_rate_hz"]:.0f} '
                f'Hz, controller at {row["drive_rate_hz"]:.0f} Hz over the scored cycles; '
                f'true non-linearity {row["true"]["nonlinearity_pct"]:.3f} %')
        row, series[name] = _median_and_worst(scored)
        table.append(row)
    return {'rows': table, 'series': series, 'rate_hz': rate_hz, 'frequency_hz': frequency_hz,
            'cycles': cycles, 'runs': runs, 'loop_delay_s': delay.samples}


def write_realtime_outputs(output, realtime, model):
    """
    Write the real-time table (``table1_realtime.json`` and ``.md``) and its figures.

    Returns the paths of the JSON and Markdown tables.
    """
    extra = {'source': 'ROS 2 graph in real time (the compensator triggered, the others '
                       'clocked), recorded to bags',
             'rate_hz': realtime['rate_hz'], 'frequency_hz': realtime['frequency_hz'],
             'loop_delay_s': realtime['loop_delay_s'],
             'cycles': realtime['cycles'], 'runs': realtime['runs'],
             'row': 'the run of median true non-linearity; worst: the run of the largest',
             'settle': 'the first half of the recorded cycles is left out',
             'metrics': 'eqs. (22)-(23) and the RMS error, each plant output against the '
                        'setpoint and the sensor reading interpolated at its receive time'}
    paths = write_table(output, realtime['rows'], model.to_dict(),
                        CALIBRATED_PLANT.hysteresis.to_dict(), extra, name='table1_realtime',
                        title=f'Table 1 in real time: every node at {realtime["rate_hz"]:g} Hz, '
                              f'drive at {realtime["frequency_hz"]:g} Hz',
                        formatter=format_realtime_table)
    folder = os.path.join(output, 'figures')
    os.makedirs(folder, exist_ok=True)
    for name, run in realtime['series'].items():
        plots.plot_run(run['t'], run['y_d'], run['y_a'], run['y_m'], run['v'],
                       f'{ROW_LABELS[name]}; real time at {realtime["rate_hz"]:g} Hz',
                       os.path.join(folder, f'realtime_{name}.png'))
    return paths
