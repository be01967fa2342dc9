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

from hvi_ros import plots
from hvi_ros.core.bouc_wen import simulate_output
from hvi_ros.core.closed_loop import build_loop, EXPERIMENT_ROWS, run_closed_loop
from hvi_ros.core.identification import identify
from hvi_ros.core.presets import (
    CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST, paper_test_setpoint,
)
from hvi_ros.report import format_table, ROW_LABELS, table_row, write_table
import numpy as np

__all__ = ['IDENTIFICATION_DRIVE', 'NOMINAL_K_V', 'identification_setpoint', 'main',
           'run_offline', 'write_outputs']

NOMINAL_K_V = 0.25e-6
"""Datasheet gain used before identification [m/V] (not the plant's truth)."""

IDENTIFICATION_DRIVE = {'nominal_k_v': NOMINAL_K_V, 'frequency_hz': 10.0, 'v_low': 2.0,
                        'v_high': 130.0, 'cycles': 3}
"""Identification run: a sine from 2 V to 130 V at 10 Hz, three cycles, open loop."""


def identification_setpoint(t, drive=IDENTIFICATION_DRIVE):
    """
    Return the identification run's setpoint, an open-loop drive in metres.

    Parameters
    ----------
    t : array_like
        Time [s].
    drive : dict, optional
        The run, as ``IDENTIFICATION_DRIVE``; the open-loop law divides the
        setpoint by the same ``nominal_k_v``.

    Returns
    -------
    numpy.ndarray
        Setpoint [m].

    """
    middle = 0.5 * (drive['v_low'] + drive['v_high'])
    half = 0.5 * (drive['v_high'] - drive['v_low'])
    phase = 2.0 * np.pi * drive['frequency_hz'] * np.asarray(t, dtype=float)
    return drive['nominal_k_v'] * (middle - half * np.cos(phase))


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
        As :func:`hvi_ros.graph_experiment.run_graph` returns.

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


def write_outputs(output, results, source):
    """
    Write the table, its JSON document and the figures of an experiment.

    Parameters
    ----------
    output : str
        Output folder.
    results : dict
        From :func:`run_offline` or :func:`hvi_ros.graph_experiment.run_graph`.
    source : str
        How the runs were made, for the JSON document.

    Returns
    -------
    tuple of str
        Paths of the JSON and Markdown tables.

    """
    model = results['model']
    extra = {'source': source, 'identification': results['identification'],
             'settle': 'the first half of each run is left out',
             'paper_test': PAPER_TEST, 'identification_drive': IDENTIFICATION_DRIVE}
    if 'lockstep_vs_offline' in results:
        extra['lockstep_vs_offline_max_relative_difference'] = results['lockstep_vs_offline']
    paths = write_table(output, results['rows'], model.to_dict(),
                        CALIBRATED_PLANT.hysteresis.to_dict(), extra)
    folder = os.path.join(output, 'figures')
    os.makedirs(folder, exist_ok=True)
    v_id, y_id = results['id_record']['v'], results['id_record']['y']
    plots.plot_identification(v_id, y_id, simulate_output(v_id, model, v0=v_id[0]),
                              model.k_v, model.y0, os.path.join(folder, 'identification.png'))
    for name, run in results['series'].items():
        plots.plot_run(run['t'], run['y_d'], run['y_a'], run['v'], ROW_LABELS[name],
                       os.path.join(folder, f'{name}.png'))
    return paths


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
    parser.add_argument('--domain-id', type=int,
                        default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0),
                        help='ROS domain of the graph (default: $ROS_DOMAIN_ID or 0)')
    parser.add_argument('--quiet', action='store_true', help='print no progress')
    args = parser.parse_args(argv)

    def say(line):
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    started = time.monotonic()
    if args.offline:
        results, source = run_offline(say), 'offline loop'
    else:
        from hvi_ros.graph_experiment import run_graph
        results = run_graph(args.output, IDENTIFICATION_DRIVE, say, args.domain_id)
        source = 'ROS 2 graph, one process per node, lockstep over DDS, recorded to bags'
    write_outputs(args.output, results, source)
    print(format_table(results['rows']))
    if 'lockstep_vs_offline' in results:
        print('lockstep ROS graph against the offline loop: largest relative difference of '
              f'the drive voltage {results["lockstep_vs_offline"]:.1e}')
    print(f'written to {args.output}/ in {time.monotonic() - started:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
