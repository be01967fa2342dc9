"""The paper's experiment with the offline loop of :mod:`hvi_ros.core`, in one process."""

from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.identification import identify
from hvi_ros.core.loop_delay import identify_loop_delay
from hvi_ros.core.presets import (
    CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST, paper_test_setpoint,
)
from hvi_ros.experiment.design import (
    DELAY_REMOVAL, DELAY_RUN, delay_run_samples, delay_run_setpoint, EXPERIMENT_ROWS,
    IDENTIFICATION_DRIVE, identification_setpoint, ROW_LABELS,
)
from hvi_ros.experiment.report import table_row
import numpy as np

__all__ = ['TEST_START_VOLTAGE', 'identify_plant', 'paper_test_run', 'paper_test_times',
           'run_offline']

TEST_START_VOLTAGE = PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude']
"""Voltage the loop rests at before the paper's test, where its drive starts [V]."""


def _times(frequency_hz, cycles, dt):
    return np.arange(int(round(cycles / frequency_hz / dt))) * dt


def identify_plant(plant, sensor=DEFAULT_SENSOR):
    """
    Run the identification drive on a simulated plant, open loop, and identify it.

    Parameters
    ----------
    plant : hvi_ros.core.plant.PlantParams
        The plant; its hysteresis is the truth.
    sensor : hvi_ros.core.sensor.SensorParams, optional
        The sensor that measures it.

    Returns
    -------
    v, y : numpy.ndarray
        Voltage held over each sample [V] and displacement measured at its end [m].
    report : hvi_ros.core.identification.IdentificationReport
        Both methods' results and the choice.

    """
    drive = IDENTIFICATION_DRIVE
    nominal = plant.hysteresis.replace(k_v=drive['nominal_k_v'])
    # One sample more than the drive's cycles, as the graph's identification
    # run records it: the pairs then hold the output of every cycle's drive.
    t_id = np.arange(_times(drive['frequency_hz'], drive['cycles'], plant.dt).size + 1) * plant.dt
    loop = build_loop(plant, sensor, nominal, DEFAULT_PI, 'none', 'open_loop',
                      v_start=drive['v_low'])
    record = run_closed_loop(loop, identification_setpoint(t_id), plant.dt)
    # The measurement at sample k + 1 shows the voltage held since sample k.
    v_id, y_id = record.v[:-1], record.y_m[1:]
    return v_id, y_id, identify(v_id, y_id, method='nls')


def paper_test_times(dt=CALIBRATED_PLANT.dt):
    """Return the sample times of the paper's test, ``dt`` apart [s]."""
    return _times(PAPER_TEST['frequency_hz'], PAPER_TEST['cycles'], dt)


def paper_test_run(model, name, horizon, t):
    """
    Run one row of the paper's test with the offline loop.

    Parameters
    ----------
    model : BoucWenParams
        Identified model of the compensator and the law.
    name : str
        Key of ``EXPERIMENT_ROWS``.
    horizon : float
        Loop delay removed in the rows that remove it [samples].
    t : numpy.ndarray
        Sample times, from :func:`paper_test_times` [s].

    Returns
    -------
    hvi_ros.core.closed_loop.ClosedLoopResult
        The run.

    """
    feedforward, mode, removal = EXPERIMENT_ROWS[name]
    dt = CALIBRATED_PLANT.dt
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, model, DEFAULT_PI, feedforward, mode,
                      v_start=TEST_START_VOLTAGE,
                      prediction_samples=horizon if removal == 'prediction' else 0.0)
    preview = (paper_test_setpoint(t + horizon * dt, model.k_v, model.y0)
               if removal == 'preview' else None)
    return run_closed_loop(loop, paper_test_setpoint(t, model.k_v, model.y0), dt,
                           preview=preview)


def run_offline(say):
    """Run the whole experiment with the offline loop; return what ``graph.run_graph`` does."""
    plant, dt = CALIBRATED_PLANT, CALIBRATED_PLANT.dt
    drive = IDENTIFICATION_DRIVE
    nominal = plant.hysteresis.replace(k_v=drive['nominal_k_v'])
    t_id = _times(drive['frequency_hz'], drive['cycles'], dt)
    say(f'[1/4] identification run with the offline loop: {t_id.size} samples, open loop')
    say('[2/4] identifying the Bouc-Wen parameters')
    v_id, y_id, report = identify_plant(plant)
    model = report.result.params
    say(f'      {report.chosen}: fit RMS {report.result.rms_error_m * 1e6:.4f} um')
    t_delay = np.arange(delay_run_samples(DELAY_RUN, dt)) * dt
    say(f'[3/4] delay run with the offline loop: {t_delay.size} samples of voltage steps')
    loop = build_loop(plant, DEFAULT_SENSOR, nominal, DEFAULT_PI, 'none', 'open_loop',
                      v_start=DELAY_RUN['levels_v'][0])
    record = run_closed_loop(loop, delay_run_setpoint(t_delay), dt)
    delay = identify_loop_delay(record.v, record.y_m)
    say(f'      loop delay {delay.samples:.4f} samples over {delay.steps} steps')
    t = paper_test_times(dt)
    rows, series = [], {}
    for index, name in enumerate(EXPERIMENT_ROWS, 1):
        say(f'[4/4] run {index}/{len(EXPERIMENT_ROWS)} with the offline loop: '
            f'{ROW_LABELS[name]}, loop delay removed by '
            f'{DELAY_REMOVAL[EXPERIMENT_ROWS[name][2]]}')
        result = paper_test_run(model, name, delay.samples, t)
        rows.append(table_row(name, result.y_d, result.y_a, result.y_m, t.size // 2))
        series[name] = {'t': t, 'y_d': result.y_d, 'y_a': result.y_a, 'y_m': result.y_m,
                        'v': result.v}
    return {'rows': rows, 'model': model,
            'identification': {'chosen': report.chosen, **report.result.to_dict()},
            'loop_delay': delay.to_dict(), 'series': series,
            'id_record': {'v': v_id, 'y': y_id}}
