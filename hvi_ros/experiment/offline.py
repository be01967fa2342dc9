"""
The paper's experiment with the offline loop of :mod:`hvi_ros.core`.

The same runs as :mod:`hvi_ros.experiment.graph` makes through the ROS
graph, in one process and a few seconds.
"""

from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.identification import identify
from hvi_ros.core.presets import (
    CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST, paper_test_setpoint,
)
from hvi_ros.experiment.design import (
    EXPERIMENT_ROWS, IDENTIFICATION_DRIVE, identification_setpoint, ROW_LABELS,
)
from hvi_ros.experiment.report import table_row
import numpy as np

__all__ = ['run_offline']


def _times(frequency_hz, cycles, dt):
    return np.arange(int(round(cycles / frequency_hz / dt))) * dt


def run_offline(say):
    """
    Run the whole experiment with the offline loop.

    Parameters
    ----------
    say : callable
        Takes a progress line.

    Returns
    -------
    dict
        As :func:`hvi_ros.experiment.graph.run_graph` returns.

    """
    plant, dt = CALIBRATED_PLANT, CALIBRATED_PLANT.dt
    drive = IDENTIFICATION_DRIVE
    nominal = plant.hysteresis.replace(k_v=drive['nominal_k_v'])
    t_id = _times(drive['frequency_hz'], drive['cycles'], dt)
    say(f'[1/3] identification run with the offline loop: {t_id.size} samples, open loop')
    loop = build_loop(plant, DEFAULT_SENSOR, nominal, DEFAULT_PI, 'none', 'open_loop',
                      v_start=drive['v_low'])
    record = run_closed_loop(loop, identification_setpoint(t_id), dt)
    # The measurement at sample k + 1 shows the voltage held since sample k.
    v_id, y_id = record.v[:-1], record.y_m[1:]
    say('[2/3] identifying the Bouc-Wen parameters')
    report = identify(v_id, y_id, method='nls')
    model = report.result.params
    say(f'      {report.chosen}: fit RMS {report.result.rms_error_m * 1e6:.4f} um')
    t = _times(PAPER_TEST['frequency_hz'], PAPER_TEST['cycles'], dt)
    y_d = paper_test_setpoint(t, model.k_v, model.y0)
    rows, series = [], {}
    for index, (name, (feedforward, mode)) in enumerate(EXPERIMENT_ROWS.items(), 1):
        say(f'[3/3] run {index}/{len(EXPERIMENT_ROWS)} with the offline loop: '
            f'{ROW_LABELS[name]}')
        loop = build_loop(plant, DEFAULT_SENSOR, model, DEFAULT_PI, feedforward, mode,
                          v_start=PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude'])
        result = run_closed_loop(loop, y_d, dt)
        rows.append(table_row(name, result.y_d, result.y_a, result.v, t.size // 2))
        series[name] = {'t': t, 'y_d': result.y_d, 'y_a': result.y_a, 'v': result.v}
    return {'rows': rows, 'model': model,
            'identification': {'chosen': report.chosen, **report.result.to_dict()},
            'series': series, 'id_record': {'v': v_id, 'y': y_id}}
