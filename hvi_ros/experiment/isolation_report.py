"""
The outer loop's attenuation: payload vibration against the passive stage, per floor tone.

Transfers from floor to payload are fitted from the messages' publication
stamps; the table gives ``20 log10 |transfer / T|``, ``T`` the passive one.
"""

import json
import os

from hvi_ros.core.isolation import attenuation_db, fit_tones, response_delay, transmissibility
from hvi_ros.core.prediction import MAX_PREDICTION_HORIZON
from hvi_ros.experiment import isolation_plots
from hvi_ros.files import write_files_atomically
import numpy as np

__all__ = ['WAY_LABELS', 'attenuation_table', 'format_table', 'margin_verdict',
           'measured_latency', 'transfer', 'write_outputs']

WAY_LABELS = {
    'passive': 'passive mounts only (legs at rest)',
    'open_loop': 'outer loop, uncompensated legs (open_loop)',
    'hybrid': 'outer loop, legs linearized by hvi_ros (hybrid)',
}
"""The three ways, in the order of the table."""


def transfer(series, window, frequencies_hz):
    """Return a window's complex transfer from floor to payload at each of ``frequencies_hz``."""
    floor = series[window, 'floor_displacement']
    payload = series[window, 'payload_displacement']
    origin = floor[0, 0]
    _, floor_phasors = fit_tones(floor[:, 0], floor[:, 1], frequencies_hz, origin)
    _, payload_phasors = fit_tones(payload[:, 0], payload[:, 1], frequencies_hz, origin)
    return payload_phasors / floor_phasors


def measured_latency(result, frequencies_hz, amplitudes_m):
    """
    Return the loop's latency end to end [s] from the passive and latency windows.

    ``amplitudes_m`` weigh the tones; the result is clipped to what prediction can take.
    """
    series = result['series']
    legs = 1.0 - transfer(series, 'latency', frequencies_hz) / transfer(
        series, 'passive', frequencies_hz)
    delay = response_delay(np.ones(len(frequencies_hz)), legs, frequencies_hz, amplitudes_m)
    return float(min(max(delay, 0.0), MAX_PREDICTION_HORIZON / result['rate_hz']))


def attenuation_table(result, frequencies_hz, natural_frequency_hz, damping_ratio):
    """
    Return the payload vibration of each way against the passive stage.

    ``result`` is the graph run, ``frequencies_hz`` the floor's tones, and the mounts'
    model stands beside the measured transmissibility. The dict has ``frequencies_hz``,
    ``db`` by way, ``transmissibility``, ``margin_db``, ``smallest_margin_db``, ``latency_s``.
    """
    series = result['series']
    passive = transfer(series, 'passive', frequencies_hz)
    db = {way: attenuation_db(np.abs(transfer(series, way, frequencies_hz)),
                              np.abs(passive)).tolist() for way in WAY_LABELS}
    margin = np.array(db['open_loop']) - np.array(db['hybrid'])
    return {
        'frequencies_hz': list(frequencies_hz), 'db': db,
        'transmissibility': {
            'measured': np.abs(passive).tolist(),
            'model': transmissibility(frequencies_hz, natural_frequency_hz,
                                      damping_ratio).tolist()},
        'margin_db': margin.tolist(), 'smallest_margin_db': float(np.min(margin)),
        'latency_s': result['latency_s'], 'rate_hz': result['rate_hz'],
    }


def margin_verdict(table):
    """Return ``(better, line)``: whether hybrid beat open-loop legs at every tone, and why."""
    worse = [f'{tone:g} Hz ({margin:+.1f} dB)' for tone, margin
             in zip(table['frequencies_hz'], table['margin_db']) if not margin > 0.0]
    if worse:
        return False, ('hybrid legs NOT better than uncompensated ones at '
                       + ', '.join(worse) + ' (a real-time run on a loaded machine can do this)')
    return True, ('hybrid legs better than uncompensated ones at every tone by at least '
                  f'{table["smallest_margin_db"]:.1f} dB')


def format_table(table):
    """Return the attenuation table as Markdown, one row per way, one column per tone."""
    tones = table['frequencies_hz']
    lines = ['| payload vibration against passive [dB] | '
             + ' | '.join(f'{f:g} Hz' for f in tones) + ' |',
             '| --- |' + ' ---: |' * len(tones)]
    for way, label in WAY_LABELS.items():
        lines.append(f'| {label} | ' + ' | '.join(f'{value:+.1f}' for value in table['db'][way])
                     + ' |')
    lines.append('| hybrid better than open loop by [dB] | '
                 + ' | '.join(f'{value:.1f}' for value in table['margin_db']) + ' |')
    lines.append('| passive mounts: measured (model) transmissibility [-] | ' + ' | '.join(
        f'{measured:.2f} ({model:.2f})' for measured, model in zip(
            table['transmissibility']['measured'], table['transmissibility']['model'])) + ' |')
    return '\n'.join(lines)


def write_outputs(folder, table, result, window_s):
    """Write the table (JSON, Markdown) and the figure into ``folder``, created if needed."""
    os.makedirs(os.path.join(folder, 'figures'), exist_ok=True)
    write_files_atomically({
        os.path.join(folder, 'isolation.json'): json.dumps(table, indent=2) + '\n',
        os.path.join(folder, 'isolation.md'): format_table(table) + '\n',
    })
    isolation_plots.plot_isolation(result['series'], table, WAY_LABELS, window_s,
                                   os.path.join(folder, 'figures', 'isolation.png'))
