"""Figures of the experiment, after the paper's Figs. 4, 7-9; only the runner imports it."""

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

__all__ = ['plot_identification', 'plot_run']

_UM = 1e6


def plot_identification(v, y, y_model, k_v, y0, path):
    """
    Save the identification figure: loop, decomposition, model fit.

    Parameters
    ----------
    v, y : array_like
        Drive voltage [V] and measured displacement [m].
    y_model : array_like
        Output of the identified model along ``v`` [m].
    k_v, y0 : float
        Identified linear part [m/V] and offset [m].
    path : str
        PNG file to write.

    """
    v, y, y_model = (np.asarray(x, dtype=float) for x in (v, y, y_model))
    figure, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    axes[0].plot(v, y * _UM, lw=0.8, label='measured')
    axes[0].plot(v, (k_v * v + y0) * _UM, lw=1.0, label='linear part $k_v v + y_0$')
    axes[0].set(xlabel='drive voltage [V]', ylabel='displacement [um]',
                title='(a) loop and its linear part (Fig. 4)')
    axes[1].plot(v, (y - k_v * v - y0) * _UM, lw=0.8)
    axes[1].set(xlabel='drive voltage [V]', ylabel='z [um]',
                title='(b) hysteretic part (Fig. 4c)')
    axes[2].plot(v, y * _UM, lw=0.8, label='measured')
    axes[2].plot(v, y_model * _UM, lw=0.8, ls='--', label='identified model')
    axes[2].set(xlabel='drive voltage [V]', ylabel='displacement [um]',
                title='(c) model against measurement (Fig. 7)')
    for axis in axes:
        axis.grid(alpha=0.3)
    axes[0].legend()
    axes[2].legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_run(t, y_d, y_a, y_m, v, title, path):
    """
    Save a run's figure: time response, error, linearity and drive loop, sample by sample.

    Parameters
    ----------
    t : array_like
        Time [s].
    y_d, y_a, y_m : array_like
        Setpoint, true and measured output [m].
    v : array_like
        Drive voltage [V].
    title : str
        Figure title.
    path : str
        PNG file to write.

    """
    t, y_d, y_a, y_m, v = (np.asarray(x, dtype=float) for x in (t, y_d, y_a, y_m, v))
    figure, axes = plt.subplots(1, 4, figsize=(18, 4.2))
    axes[0].plot(t * 1e3, y_d * _UM, lw=1.0, label='desired $y_d$')
    axes[0].plot(t * 1e3, y_a * _UM, lw=0.8, ls='--', label='actual $y_a$')
    axes[0].set(xlabel='time [ms]', ylabel='displacement [um]', title='(a) output')
    axes[0].legend()
    axes[1].plot(t * 1e3, (y_m - y_d) * _UM, lw=0.6, alpha=0.6, label='measured $y_m - y_d$')
    axes[1].plot(t * 1e3, (y_a - y_d) * _UM, lw=0.9, label='true $y_a - y_d$')
    axes[1].set(xlabel='time [ms]', ylabel='error [um]',
                title='(b) error at the same instant')
    axes[1].legend()
    axes[2].plot(y_d * _UM, y_a * _UM, lw=0.8, label='actual')
    span = np.array([y_d.min(), y_d.max()]) * _UM
    axes[2].plot(span, span, lw=0.8, ls=':', color='k', label='linear')
    axes[2].set(xlabel='desired displacement [um]', ylabel='actual displacement [um]',
                title='(c) linearity: actual against desired')
    axes[2].legend()
    axes[3].plot(v, y_a * _UM, lw=0.8)
    axes[3].set(xlabel='drive voltage [V]', ylabel='displacement [um]',
                title='(d) drive voltage against output')
    for axis in axes:
        axis.grid(alpha=0.3)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
