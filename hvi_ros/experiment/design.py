"""
The experiment's design: its runs, their drives and the paper's Table 1.

Everything that says *what* the experiment does, in one place: the
identification run, the runs of the paper's 60 Hz test (which feedforward,
which control mode) and their names, and the paper's published numbers that
the report prints beside the results.
"""

import numpy as np

__all__ = ['EXPERIMENT_ROWS', 'IDENTIFICATION_DRIVE', 'NOMINAL_K_V', 'PAPER_ROW_OF',
           'PAPER_TABLE1', 'ROW_LABELS', 'identification_setpoint']

EXPERIMENT_ROWS = {
    'open_loop': ('none', 'open_loop'),
    'feedforward_paper': ('paper', 'feedforward'),
    'feedforward_inverse': ('inverse', 'feedforward'),
    'pi_only': ('none', 'pi'),
    'hybrid_paper': ('paper', 'hybrid'),
    'hybrid': ('inverse', 'hybrid'),
}
"""The experiment's runs: name -> (feedforward method, control mode)."""

ROW_LABELS = {
    'open_loop': 'without control',
    'feedforward_paper': 'feedforward, paper observer (eq. 18)',
    'feedforward_inverse': 'feedforward, exact inverse',
    'pi_only': 'PI only',
    'hybrid_paper': 'hybrid, paper observer + PI',
    'hybrid': 'hybrid, exact inverse + PI',
}
"""Human names of the experiment's runs."""

PAPER_ROW_OF = {'open_loop': 'open_loop', 'feedforward_paper': 'feedforward',
                'hybrid_paper': 'hybrid'}
"""The paper's Table 1 row each run corresponds to."""

PAPER_TABLE1 = {
    'open_loop': {'max_error_m': 2.813e-6, 'nonlinearity_pct': 11.2},
    'feedforward': {'max_error_m': 0.8031e-6, 'nonlinearity_pct': 4.015},
    'hybrid': {'max_error_m': 0.052e-6, 'nonlinearity_pct': 0.26},
}
"""Table 1 of the paper, sinusoidal drive."""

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
