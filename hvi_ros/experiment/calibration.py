"""
Calibration of the simulated plant to the first row of the paper's Table 1.

The paper's printed Bouc-Wen parameters do not give a stack-like loop nor
Table 1's numbers (see :mod:`hvi_ros.core.presets`). The simulated plant is
therefore calibrated: with ``n`` and the ratio ``gamma / beta`` kept at the
paper's values, ``k_v``, ``A`` and ``beta`` are solved for so that the
paper's test drive without control, run through the whole plant (amplifier,
mode, creep) and the sensor-free loop, gives

* the maximum error ``max |y_a - k_v v|`` of Table 1 (2.813 um), output and
  linear drive of the same instant, as eq. (22) compares them,
* the non-linearity of Table 1 (11.2 %), that is the maximum displacement
  ``2.813 / 0.112 = 25.1 um``, and
* a loop that is flat right after a reversal, as stacks are: there
  ``dy/dv`` is a set fraction (0.3) of ``k_v``, so the loop is monotone with
  margin.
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
    Run the paper's test without control and return its Table 1 row.

    Parameters
    ----------
    plant_params : PlantParams
        The plant; the open-loop drive uses its true ``k_v``.
    cycles : int, optional
        Cycles of the 60 Hz drive; the first half is left out as settling.

    Returns
    -------
    dict
        ``max_error_m``, ``nonlinearity_pct``, ``rms_error_m`` of the true
        output at the same instant, and ``reversal_slope_fraction``: the
        quasi-static ``dy/dv`` right after the upper reversal relative to
        ``k_v``.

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
        Plant whose amplifier, mode and creep are kept; its hysteresis is
        replaced.
    n : float, optional
        Bouc-Wen exponent, kept fixed (the paper's 1.51).
    gamma_ratio : float, optional
        ``gamma / beta``, kept fixed (the paper's ratio).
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
