"""
The experiment's design: its runs, their drives and the paper's Table 1.

Everything that says *what* the experiment does is here, in one place.
"""

from hvi_ros.core.references import steps
import numpy as np

__all__ = ['DELAY_REMOVAL', 'DELAY_RUN', 'EXPERIMENT_ROWS', 'IDENTIFICATION_DRIVE',
           'NOMINAL_K_V', 'PAPER_ROW_OF', 'PAPER_TABLE1', 'REALTIME_RATE_HZ', 'ROW_LABELS',
           'delay_run_samples', 'delay_run_setpoint', 'identification_setpoint']

REALTIME_RATE_HZ = 500.0
"""Sample rate of every node in the real-time runs [Hz], near what two cores hold."""

DELAY_REMOVAL = {
    'none': 'none',
    'prediction': 'prediction',
    'preview': 'preview of the trajectory',
}
"""How a run's compensator meets the loop's delay, and how the table says it."""

EXPERIMENT_ROWS = {
    'open_loop': ('none', 'open_loop', 'none'),
    'feedforward_paper': ('paper', 'feedforward', 'none'),
    'feedforward_paper_predicted': ('paper', 'feedforward', 'prediction'),
    'feedforward_inverse': ('inverse', 'feedforward', 'none'),
    'feedforward_inverse_predicted': ('inverse', 'feedforward', 'prediction'),
    'pi_only': ('none', 'pi', 'none'),
    'hybrid_paper': ('paper', 'hybrid', 'none'),
    'hybrid_paper_predicted': ('paper', 'hybrid', 'prediction'),
    'hybrid': ('inverse', 'hybrid', 'none'),
    'hybrid_predicted': ('inverse', 'hybrid', 'prediction'),
    'hybrid_previewed': ('inverse', 'hybrid', 'preview'),
}
"""The experiment's runs: name -> (feedforward method, control mode, delay removal)."""

ROW_LABELS = {
    'open_loop': 'without control',
    'feedforward_paper': 'feedforward, paper observer (eq. 18)',
    'feedforward_paper_predicted': 'feedforward, paper observer (eq. 18)',
    'feedforward_inverse': 'feedforward, exact inverse',
    'feedforward_inverse_predicted': 'feedforward, exact inverse',
    'pi_only': 'PI only',
    'hybrid_paper': 'hybrid, paper observer + PI',
    'hybrid_paper_predicted': 'hybrid, paper observer + PI',
    'hybrid': 'hybrid, exact inverse + PI',
    'hybrid_predicted': 'hybrid, exact inverse + PI',
    'hybrid_previewed': 'hybrid, exact inverse + PI',
}
"""Human names of the controls of the experiment's runs."""

PAPER_ROW_OF = {'open_loop': 'open_loop', 'feedforward_paper': 'feedforward',
                'feedforward_paper_predicted': 'feedforward', 'hybrid_paper': 'hybrid',
                'hybrid_paper_predicted': 'hybrid'}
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


DELAY_RUN = {'nominal_k_v': NOMINAL_K_V,
             'levels_v': (20.0, 60.0, 35.0, 90.0, 50.0, 110.0, 70.0, 30.0, 80.0, 40.0, 100.0,
                          20.0),
             'hold_s': 0.01}
"""Delay run: open-loop voltage steps up and down the range, each held 10 ms to ring out."""


def delay_run_setpoint(t, run=DELAY_RUN):
    """Return the delay run's setpoint [m] at times ``t`` [s]: its levels, each held."""
    return run['nominal_k_v'] * steps(t, run['levels_v'], run['hold_s'])


def delay_run_samples(run=DELAY_RUN, dt=1e-4):
    """Return the number of samples of the delay run, every level held once."""
    return int(round(len(run['levels_v']) * run['hold_s'] / dt))


def identification_setpoint(t, drive=IDENTIFICATION_DRIVE):
    """Return the identification run's setpoint [m] at times ``t`` [s]."""
    middle = 0.5 * (drive['v_low'] + drive['v_high'])
    half = 0.5 * (drive['v_high'] - drive['v_low'])
    phase = 2.0 * np.pi * drive['frequency_hz'] * np.asarray(t, dtype=float)
    return drive['nominal_k_v'] * (middle - half * np.cos(phase))
