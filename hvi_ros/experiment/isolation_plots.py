"""Figure of the outer isolation loop; only the isolation report imports it."""

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
from matplotlib.ticker import NullFormatter  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ['plot_isolation']

_UM = 1e6


def plot_isolation(series, table, labels, window_s, path):
    """
    Save the isolation figure: payload displacement of each way, and dB against passive.

    Parameters
    ----------
    series : dict
        ``{(window, topic): (t, value) rows}`` of the graph run.
    table : dict
        From :func:`hvi_ros.experiment.isolation_report.attenuation_table`.
    labels : dict
        Label of each way, in plotting order.
    window_s : float
        Length of each window [s].
    path : str
        PNG file to write.

    """
    figure, axes = plt.subplots(1, 2, figsize=(14, 4.5))
    for way, label in labels.items():
        payload = series[way, 'payload_displacement']
        t = payload[:, 0] - payload[0, 0]
        axes[0].plot(t, (payload[:, 1] - np.mean(payload[:, 1])) * _UM, lw=0.8, label=label)
    axes[0].set(xlabel='time in the window [s]', ylabel='payload displacement about its mean '
                '[um]', title=f'(a) payload, {window_s:g} s of each way', xlim=(0, window_s))
    axes[0].legend(fontsize=8, loc='upper right')
    tones = table['frequencies_hz']
    for way, label in labels.items():
        axes[1].semilogx(tones, table['db'][way], 'o-', label=label)
    axes[1].set_xticks(tones, [f'{f:g}' for f in tones])
    axes[1].xaxis.set_minor_formatter(NullFormatter())
    axes[1].set(xlabel='floor tone [Hz]', ylabel='payload vibration against passive [dB]',
                title=f'(b) attenuation, measured through the ROS graph at '
                f'{table["rate_hz"]:g} Hz')
    axes[1].grid(True, which='both', alpha=0.3)
    axes[1].legend(fontsize=8)
    figure.suptitle('Outer isolation loop of the example platform (a model: floor, passive '
                    'mounts, three legs, payload)', fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
