"""
Table 1 of the experiment: rows, JSON and Markdown beside the paper's numbers.

A row is computed from a run's time series (setpoint, true output and drive
voltage), whichever way the run was made: the offline loop or the ROS graph
recorded to a bag.
"""

import os

from hvi_ros.core.bouc_wen import simulate_output
from hvi_ros.core.metrics import summarize
from hvi_ros.core.presets import CALIBRATED_PLANT, PAPER_TEST
from hvi_ros.experiment import plots
from hvi_ros.experiment.design import (
    IDENTIFICATION_DRIVE, PAPER_ROW_OF, PAPER_TABLE1, ROW_LABELS,
)
from hvi_ros.files import write_json_atomically

__all__ = ['format_table', 'table_row', 'write_outputs', 'write_table']


def table_row(control, y_d, y_a, v, settle_samples):
    """
    Return one row of the table from a run's series.

    Parameters
    ----------
    control : str
        Run name, a key of ``ROW_LABELS``.
    y_d, y_a : array_like
        Setpoint and true output, aligned sample by sample [m].
    v : array_like
        Drive voltage of the same samples [V].
    settle_samples : int
        Leading samples left out as settling.

    Returns
    -------
    dict
        ``control``, ``max_error_m``, ``nonlinearity_pct``, ``rms_error_m``
        and ``hysteresis_width_m``.

    """
    keep = slice(settle_samples, None)
    metrics = summarize(y_d[keep], y_a[keep], v=v[keep])
    return {'control': control, **{key: float(value) for key, value in metrics.items()}}


def format_table(rows):
    """
    Return the rows as a Markdown table beside the paper's Table 1.

    Parameters
    ----------
    rows : list of dict
        Rows from :func:`table_row`.

    Returns
    -------
    str
        Markdown, errors in micrometres.

    """
    lines = ['| control | max error [um] | non-linearity [%] | RMS error [um] '
             '| paper: max error [um] | paper: non-linearity [%] |',
             '| --- | ---: | ---: | ---: | ---: | ---: |']
    for row in rows:
        paper = PAPER_TABLE1.get(PAPER_ROW_OF.get(row['control'], ''))
        paper_cells = (f'{paper["max_error_m"] * 1e6:.4g} | {paper["nonlinearity_pct"]:.4g}'
                       if paper else '- | -')
        lines.append(f'| {ROW_LABELS.get(row["control"], row["control"])} '
                     f'| {row["max_error_m"] * 1e6:.4f} | {row["nonlinearity_pct"]:.3f} '
                     f'| {row["rms_error_m"] * 1e6:.4f} | {paper_cells} |')
    return '\n'.join(lines) + '\n'


def write_table(folder, rows, identified, plant, extra=None):
    """
    Write ``table1.json`` and ``table1.md`` into a folder.

    Parameters
    ----------
    folder : str
        Output folder, created if needed.
    rows : list of dict
        Rows from :func:`table_row`.
    identified : dict
        Identified Bouc-Wen parameters (SI).
    plant : dict
        True parameters of the simulated plant (SI).
    extra : dict, optional
        More fields for the JSON document (settings of the run).

    Returns
    -------
    tuple of str
        Paths of the JSON and Markdown files.

    """
    json_path = os.path.join(folder, 'table1.json')
    md_path = os.path.join(folder, 'table1.md')
    units = {'max_error_m': 'm', 'rms_error_m': 'm', 'hysteresis_width_m': 'm',
             'nonlinearity_pct': '%'}
    write_json_atomically(json_path, {'rows': rows, 'identified': identified, 'plant': plant,
                                      'units': units, **(extra or {})})
    with open(md_path, 'w') as stream:
        stream.write('# Table 1: hysteresis linearization, sinusoidal drive\n\n')
        stream.write(format_table(rows))
    return json_path, md_path


def write_outputs(output, results, source):
    """
    Write the table, its JSON document and the figures of an experiment.

    Parameters
    ----------
    output : str
        Output folder.
    results : dict
        From :func:`hvi_ros.experiment.offline.run_offline` or
        :func:`hvi_ros.experiment.graph.run_graph`.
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
