"""
The paper's experiment, end to end: identify, compensate, compare (Table 1).

``hvi-experiment`` (``make demo``) runs:

1. an identification run: the uncompensated stack driven by a 10 Hz sine
   over most of the amplifier range, measured by the noisy sensor;
2. identification of the Bouc-Wen parameters from that record (the paper's
   analytical method, refined by a nonlinear fit of the whole output);
3. the paper's 60 Hz test with the identified model, for every run of
   ``EXPERIMENT_ROWS``;
4. ``table1.json``, ``table1.md`` and figures into the output folder.

With ``--offline`` the runs use the offline loop of ``hvi_ros.core``; by
default they run through the ROS graph (see ``hvi_ros.graph_experiment``),
each node its own process, recorded to rosbag2 bags.
"""

import argparse
import os
import sys
import time

from hvi_ros.core.closed_loop import build_loop, EXPERIMENT_ROWS, run_closed_loop
from hvi_ros.core.identification import identify
from hvi_ros.core.presets import (
    CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST, paper_test_setpoint,
)
from hvi_ros.report import format_table, ROW_LABELS, table_row, write_table
import numpy as np

__all__ = ['IDENTIFICATION_DRIVE', 'NOMINAL_K_V', 'identification_setpoint', 'main',
           'run_offline']

NOMINAL_K_V = 0.25e-6
"""Datasheet gain used before identification [m/V] (not the plant's truth)."""

IDENTIFICATION_DRIVE = {'frequency_hz': 10.0, 'v_low': 2.0, 'v_high': 130.0, 'cycles': 3}
"""Identification run: a sine from 2 V to 130 V at 10 Hz, three cycles."""


def identification_setpoint(t, k_v=NOMINAL_K_V):
    """
    Return the identification run's setpoint, an open-loop drive in metres.

    Parameters
    ----------
    t : array_like
        Time [s].
    k_v : float, optional
        Gain that turns the drive voltage into a setpoint [m/V]; the
        open-loop law divides by the same gain.

    Returns
    -------
    numpy.ndarray
        Setpoint [m].

    """
    drive = IDENTIFICATION_DRIVE
    middle = 0.5 * (drive['v_low'] + drive['v_high'])
    half = 0.5 * (drive['v_high'] - drive['v_low'])
    phase = 2.0 * np.pi * drive['frequency_hz'] * np.asarray(t, dtype=float)
    return k_v * (middle - half * np.cos(phase))


def _times(frequency_hz, cycles, dt):
    return np.arange(int(round(cycles / frequency_hz / dt))) * dt


def _say(quiet, message):
    if not quiet:
        print(message, file=sys.stderr, flush=True)


def run_offline(output, quiet=False):
    """
    Run the whole experiment with the offline loop and write the report.

    Parameters
    ----------
    output : str
        Output folder.
    quiet : bool, optional
        Print no progress.

    Returns
    -------
    list of dict
        The table's rows.

    """
    plant, dt = CALIBRATED_PLANT, CALIBRATED_PLANT.dt
    nominal = plant.hysteresis.replace(k_v=NOMINAL_K_V)
    drive = IDENTIFICATION_DRIVE
    t_id = _times(drive['frequency_hz'], drive['cycles'], dt)
    _say(quiet, f'[1/3] identification run: {t_id.size} samples')
    loop = build_loop(plant, DEFAULT_SENSOR, nominal, DEFAULT_PI, 'none', 'open_loop',
                      v_start=drive['v_low'])
    record = run_closed_loop(loop, identification_setpoint(t_id), dt)
    # The measurement at sample k + 1 shows the voltage held since sample k.
    v_id, y_id = record.v[:-1], record.y_m[1:]
    _say(quiet, '[2/3] identifying the Bouc-Wen parameters')
    report = identify(v_id, y_id, method='nls')
    model = report.result.params
    _say(quiet, f'      {report.chosen}: fit RMS {report.result.rms_error_m * 1e6:.4f} um')
    t = _times(PAPER_TEST['frequency_hz'], PAPER_TEST['cycles'], dt)
    y_d = paper_test_setpoint(t, model.k_v, model.y0)
    settle = t.size // 2
    rows, series = [], {}
    for index, (name, (feedforward, mode)) in enumerate(EXPERIMENT_ROWS.items(), 1):
        _say(quiet, f'[3/3] run {index}/{len(EXPERIMENT_ROWS)}: {ROW_LABELS[name]}')
        loop = build_loop(plant, DEFAULT_SENSOR, model, DEFAULT_PI, feedforward, mode,
                          v_start=PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude'])
        result = run_closed_loop(loop, y_d, dt)
        rows.append(table_row(name, result.y_d, result.y_a, result.v, settle))
        series[name] = result
    write_table(output, rows, model.to_dict(), plant.hysteresis.to_dict(),
                {'source': 'offline loop', 'identification': report.result.to_dict()})
    _write_figures(output, v_id, y_id, model, series, t)
    return rows


def _write_figures(output, v_id, y_id, model, series, t):
    from hvi_ros import plots
    from hvi_ros.core.bouc_wen import simulate_output
    folder = os.path.join(output, 'figures')
    os.makedirs(folder, exist_ok=True)
    plots.plot_identification(v_id, y_id, simulate_output(v_id, model, v0=v_id[0]),
                              model.k_v, model.y0, os.path.join(folder, 'identification.png'))
    for name, result in series.items():
        plots.plot_run(t, result.y_d, result.y_a, result.v, ROW_LABELS[name],
                       os.path.join(folder, f'{name}.png'))


def main(argv=None):
    """
    Run the experiment from the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status.

    """
    parser = argparse.ArgumentParser(prog='hvi-experiment', description=__doc__.split('\n')[1])
    parser.add_argument('--output', default='results', help='output folder (default results)')
    parser.add_argument('--offline', action='store_true',
                        help='use the offline loop instead of the ROS graph')
    parser.add_argument('--quiet', action='store_true', help='print no progress')
    args = parser.parse_args(argv)
    started = time.monotonic()
    rows = run_offline(args.output, args.quiet)
    print(format_table(rows))
    print(f'written to {args.output}/ in {time.monotonic() - started:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
