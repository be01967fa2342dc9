"""
Table 1 of the experiment: rows, JSON and Markdown beside the paper's numbers.

Eqs. (22)-(23) compare output and setpoint of the same instant, as the paper
writes them, so the loop's delay counts as error.
"""

import os

from hvi_ros.core.bouc_wen import simulate_output
from hvi_ros.core.metrics import tracking_metrics
from hvi_ros.core.presets import CALIBRATED_PLANT, PAPER_TEST
from hvi_ros.experiment import plots
from hvi_ros.experiment.design import (
    DELAY_REMOVAL, DELAY_RUN, EXPERIMENT_ROWS, IDENTIFICATION_DRIVE, PAPER_ROW_OF, PAPER_TABLE1,
    ROW_LABELS,
)
from hvi_ros.files import write_json_atomically

__all__ = ['format_table', 'table_row', 'write_outputs', 'write_table']


def table_row(control, y_d, y_a, y_m, settle_samples):
    """
    Return one row of the table from a run's series.

    Parameters
    ----------
    control : str
        Run name, a key of ``EXPERIMENT_ROWS``.
    y_d, y_a, y_m : array_like
        Setpoint, true and measured output, sample ``k`` of each at ``t_k`` [m].
    settle_samples : int
        Leading samples left out as settling.

    Returns
    -------
    dict
        ``control``, ``delay_removal`` and per output the three metrics.

    """
    keep = slice(settle_samples, None)
    metrics = tracking_metrics(y_d[keep], y_a[keep], y_m[keep])
    return {'control': control, 'delay_removal': EXPERIMENT_ROWS[control][2],
            **{output: {key: float(value) for key, value in values.items()}
               for output, values in metrics.items()}}


def format_table(rows):
    """Return the rows of :func:`table_row` as Markdown beside the paper's Table 1."""
    lines = ['| control | loop delay removed by | true: max error [um] '
             '| true: non-linearity [%] | true: RMS [um] | measured: max error [um] '
             '| measured: non-linearity [%] | measured: RMS [um] '
             '| paper: max error [um] | paper: non-linearity [%] |',
             '| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |']
    for row in rows:
        paper = PAPER_TABLE1.get(PAPER_ROW_OF.get(row['control'], ''))
        paper_cells = (f'{paper["max_error_m"] * 1e6:.4g} | {paper["nonlinearity_pct"]:.4g}'
                       if paper else '- | -')
        cells = ' | '.join(f'{row[output]["max_error_m"] * 1e6:.4f} '
                           f'| {row[output]["nonlinearity_pct"]:.3f} '
                           f'| {row[output]["rms_error_m"] * 1e6:.4f}'
                           for output in ('true', 'measured'))
        lines.append(f'| {ROW_LABELS.get(row["control"], row["control"])} '
                     f'| {DELAY_REMOVAL[row["delay_removal"]]} | {cells} | {paper_cells} |')
    return '\n'.join(lines) + '\n'


def write_table(folder, rows, identified, plant, extra=None, name='table1',
                title='Table 1: hysteresis linearization, sinusoidal drive', formatter=None):
    """
    Write ``<name>.json`` and ``<name>.md`` into ``folder``, created if needed.

    Parameters
    ----------
    folder : str
        Output folder.
    rows : list of dict
        Rows from :func:`table_row`.
    identified, plant : dict
        Identified and true Bouc-Wen parameters (SI).
    extra : dict, optional
        More fields for the JSON document.
    name, title : str, optional
        File name without its extension, heading of the Markdown file.
    formatter : callable, optional
        ``formatter(rows)``: the Markdown table; :func:`format_table` by default.

    Returns
    -------
    tuple of str
        Paths of the JSON and Markdown files.

    """
    json_path = os.path.join(folder, f'{name}.json')
    md_path = os.path.join(folder, f'{name}.md')
    units = {'max_error_m': 'm', 'rms_error_m': 'm', 'nonlinearity_pct': '%'}
    write_json_atomically(json_path, {'rows': rows, 'identified': identified, 'plant': plant,
                                      'units': units, **(extra or {})})
    with open(md_path, 'w') as stream:
        stream.write(f'# {title}\n\n')
        stream.write((formatter or format_table)(rows))
    return json_path, md_path


def write_outputs(output, results, source):
    """
    Write the table, its JSON document and the figures of an experiment's ``results``.

    Returns the paths of the JSON and Markdown tables; ``source`` says how the runs were made.
    """
    model = results['model']
    extra = {'source': source, 'identification': results['identification'],
             'loop_delay_samples': results['loop_delay'],
             'settle': 'the first half of each run is left out',
             'metrics': 'eqs. (22)-(23) and the RMS error, output and setpoint of the same '
                        'instant, of the true output and of the sensor reading',
             'paper_test': PAPER_TEST, 'identification_drive': IDENTIFICATION_DRIVE,
             'delay_run': DELAY_RUN}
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
        removal = DELAY_REMOVAL[EXPERIMENT_ROWS[name][2]]
        plots.plot_run(run['t'], run['y_d'], run['y_a'], run['y_m'], run['v'],
                       f'{ROW_LABELS[name]}; loop delay removed by {removal}',
                       os.path.join(folder, f'{name}.png'))
    return paths
