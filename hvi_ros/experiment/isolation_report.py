"""
The outer loop's attenuation: payload vibration against the passive stage, per floor tone.

Everything is measured through the graph. At each floor tone the payload's
phasor is divided by the floor's, both fitted from one time origin
(:func:`hvi_ros.core.isolation.fit_tones` on the messages' publication
stamps), which gives the window's transfer from the floor to the payload:

* ``passive``: the mounts' transmissibility ``T``, measured;
* an active window: ``T (1 - L)``, with ``L`` what the legs add at the
  mounts per unit of floor, inverted (1 for a perfect cancellation).

The table gives ``20 log10 |transfer / T|`` for each way: 0 dB for the
passive mounts, negative where the outer loop takes vibration away. The
latency window gives ``L = g exp(-j w tau)`` with no prediction, whose
phase is the loop's latency end to end (:func:`measured_latency`).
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
    """
    Return a window's transfer from the floor to the payload at each tone.

    Parameters
    ----------
    series : dict
        ``{(window, topic): array of (t, value)}``, as the graph run returns.
    window : str
        The window.
    frequencies_hz : sequence of float
        The floor's tones [Hz].

    Returns
    -------
    numpy.ndarray
        Complex ratio of the payload's phasor to the floor's.

    """
    floor = series[window, 'floor_displacement']
    payload = series[window, 'payload_displacement']
    origin = floor[0, 0]
    _, floor_phasors = fit_tones(floor[:, 0], floor[:, 1], frequencies_hz, origin)
    _, payload_phasors = fit_tones(payload[:, 0], payload[:, 1], frequencies_hz, origin)
    return payload_phasors / floor_phasors


def measured_latency(result, frequencies_hz, amplitudes_m):
    """
    Return the loop's latency from the passive and the latency windows.

    Parameters
    ----------
    result : dict
        The graph run so far, with the ``passive`` and ``latency`` windows.
    frequencies_hz, amplitudes_m : sequence of float
        The floor's tones [Hz] and their amplitudes [m] (the weights).

    Returns
    -------
    float
        The delay of the legs' cancelling motion behind the floor it
        cancels [s], within what the prediction can take (0 to
        ``MAX_PREDICTION_HORIZON`` samples).

    """
    series = result['series']
    legs = 1.0 - transfer(series, 'latency', frequencies_hz) / transfer(
        series, 'passive', frequencies_hz)
    delay = response_delay(np.ones(len(frequencies_hz)), legs, frequencies_hz, amplitudes_m)
    return float(min(max(delay, 0.0), MAX_PREDICTION_HORIZON / result['rate_hz']))


def attenuation_table(result, frequencies_hz, natural_frequency_hz, damping_ratio):
    """
    Return the payload vibration of each way against the passive stage.

    Parameters
    ----------
    result : dict
        The graph run, every window recorded.
    frequencies_hz : sequence of float
        The floor's tones [Hz].
    natural_frequency_hz, damping_ratio : float
        The mounts' model, for the measured transmissibility's comparison.

    Returns
    -------
    dict
        ``frequencies_hz``; ``db``: dB against passive by way (list per
        tone); ``transmissibility``: measured and model ``|T|``;
        ``margin_db``: hybrid better than open loop at each tone (dB) and
        ``smallest_margin_db``; ``latency_s``.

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
    """
    Say whether the hybrid legs isolated better than the uncompensated ones at every tone.

    Parameters
    ----------
    table : dict
        The table of :func:`attenuation_table`, of which the tones and
        their margins count.

    Returns
    -------
    better : bool
        True if the margin is above 0 dB at every tone.
    line : str
        The finding, with the smallest margin, or the tones where the hybrid
        legs did no better.

    """
    worse = [f'{tone:g} Hz ({margin:+.1f} dB)' for tone, margin
             in zip(table['frequencies_hz'], table['margin_db']) if not margin > 0.0]
    if worse:
        return False, ('hybrid legs NOT better than uncompensated ones at '
                       + ', '.join(worse) + ' (a real-time run on a loaded machine can do this)')
    return True, ('hybrid legs better than uncompensated ones at every tone by at least '
                  f'{table["smallest_margin_db"]:.1f} dB')


def format_table(table):
    """
    Return the attenuation table as Markdown.

    Parameters
    ----------
    table : dict
        As :func:`attenuation_table` returns.

    Returns
    -------
    str
        One row per way, one column per tone, then the margin.

    """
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
    """
    Write the table (JSON, Markdown) and the figure.

    Parameters
    ----------
    folder : str
        Output folder, created if needed.
    table : dict
        As :func:`attenuation_table` returns.
    result : dict
        The graph run.
    window_s : float
        Length of each window [s], for the figure.

    """
    os.makedirs(os.path.join(folder, 'figures'), exist_ok=True)
    write_files_atomically({
        os.path.join(folder, 'isolation.json'): json.dumps(table, indent=2) + '\n',
        os.path.join(folder, 'isolation.md'): format_table(table) + '\n',
    })
    isolation_plots.plot_isolation(result['series'], table, WAY_LABELS, window_s,
                                   os.path.join(folder, 'figures', 'isolation.png'))
