"""
Calibration of the simulated plant to the first row of the paper's Table 1.

The paper's printed Bouc-Wen parameters give neither a stack-like loop nor
Table 1's numbers, so ``k_v``, ``A`` and ``beta`` are solved for instead.
"""

from hvi_ros.core.bouc_wen import BoucWenParams, hysteresis_slope, simulate_hysteresis
from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.presets import (
    CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST, paper_test_setpoint,
)
from hvi_ros.experiment.design import PAPER_TABLE1
import numpy as np
import scipy.optimize

__all__ = ['calibrate_hysteresis', 'open_loop_table_row']


def open_loop_table_row(plant_params, cycles=PAPER_TEST['cycles']):
    """
    Run the paper's test without control on ``plant_params`` and return its Table 1 row.

    A dict of ``max_error_m``, ``nonlinearity_pct``, ``rms_error_m`` and
    ``reversal_slope_fraction``; the first half of the ``cycles`` settles.
    """
    truth = plant_params.hysteresis
    dt = plant_params.dt
    t = np.arange(int(round(cycles / PAPER_TEST['frequency_hz'] / dt))) * dt
    y_d = paper_test_setpoint(t, truth.k_v, truth.y0)
    sensor = DEFAULT_SENSOR.__class__(noise_rms_m=0.0, resolution_m=0.0, dt=dt)
    v_start = PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude']
    loop = build_loop(plant_params, sensor, truth, DEFAULT_PI, 'none', 'open_loop',
                      v_start=v_start)
    result = run_closed_loop(loop, y_d, dt)
    row = result.metrics(settle_time=t[-1] / 2.0)['true']
    z = simulate_hysteresis(result.v, truth, v0=v_start)
    z_top = z[np.argmax(result.v[t >= t[-1] / 2.0]) + np.argmax(t >= t[-1] / 2.0)]
    slope = hysteresis_slope(z_top, -1.0, truth.A, truth.beta, truth.gamma, truth.n)
    row['reversal_slope_fraction'] = float(1.0 + slope / truth.k_v)
    return row


def calibrate_hysteresis(plant_template=CALIBRATED_PLANT, n=1.51, gamma_ratio=0.042 / 0.1583,
                         reversal_slope_fraction=0.3, initial=None):
    """
    Solve for the Bouc-Wen parameters that reproduce Table 1's first row.

    Parameters
    ----------
    plant_template : PlantParams, optional
        Plant whose amplifier, mode and creep are kept.
    n : float, optional
        Bouc-Wen exponent, fixed.
    gamma_ratio : float, optional
        ``gamma / beta``, fixed.
    reversal_slope_fraction : float, optional
        ``dy/dv`` just after a reversal relative to ``k_v``.
    initial : BoucWenParams, optional
        Starting point; defaults to the template's hysteresis.

    Returns
    -------
    PlantParams
        The template with the calibrated hysteresis.

    Raises
    ------
    RuntimeError
        If the solver does not converge.

    """
    target = PAPER_TABLE1['open_loop']
    start = plant_template.hysteresis if initial is None else initial

    def plant_for(x):
        k_v, a, beta = x * np.array([1e-6, 1e-6, 1.0])
        beta_si = beta * 1e-6 ** (1.0 - n)
        hysteresis = BoucWenParams(k_v=k_v, A=a, beta=beta_si, gamma=gamma_ratio * beta_si,
                                   n=n, y0=start.y0)
        return plant_template.__class__(**{**plant_template.__dict__,
                                           'hysteresis': hysteresis})

    def residual(x):
        row = open_loop_table_row(plant_for(x))
        return [row['max_error_m'] / target['max_error_m'] - 1.0,
                row['nonlinearity_pct'] / target['nonlinearity_pct'] - 1.0,
                row['reversal_slope_fraction'] - reversal_slope_fraction]

    x0 = np.array([start.k_v * 1e6, start.A * 1e6, start.beta * 1e-6 ** (n - 1.0)])
    x, _, status, message = scipy.optimize.fsolve(residual, x0, full_output=True,
                                                  xtol=1e-10)
    if status != 1:
        raise RuntimeError(f'calibration did not converge: {message}')
    return plant_for(x)
