"""Nonlinear least squares of the whole simulated output, started from the paper's estimate."""

from hvi_ros.core.bouc_wen import DEFAULT_MAX_DV
from hvi_ros.core.identification.excitation import _check_record, _fit_windows
from hvi_ros.core.identification.identifiability import _from_jacobian
from hvi_ros.core.identification.output_fit import (
    _OutputFit, DEFAULT_MAX_POINTS, DEFAULT_MAX_SWEEPS, K_V_FLOOR, N_BOUNDS, simulate_trial,
)
from hvi_ros.core.identification.paper_method import identify_paper
from hvi_ros.core.identification.results import IdentificationError
from hvi_ros.core.identification.scoring import score
import numpy as np
from scipy.optimize import least_squares

__all__ = ['identify_nls']


def _solve(fit, x0, max_nfev):
    """Return the bounded least-squares solution of an output fit from ``x0``, or raise."""
    lower = np.full(x0.size, -np.inf)
    upper = np.full(x0.size, np.inf)
    lower[0] = K_V_FLOOR
    lower[4], upper[4] = N_BOUNDS
    x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)
    try:
        solution = least_squares(fit.residuals, x0, jac=fit.jacobian, bounds=(lower, upper),
                                 x_scale='jac', max_nfev=max_nfev)
    except (ValueError, np.linalg.LinAlgError) as error:
        raise IdentificationError(f'the nonlinear fit failed: {error}') from None
    if solution.status < 0 or not np.all(np.isfinite(solution.x)):
        raise IdentificationError(f'the nonlinear fit failed: {solution.message}')
    return solution


def identify_nls(v, y, initial=None, *, z0=None, offset_run=None,
                 max_points=DEFAULT_MAX_POINTS, max_sweeps=DEFAULT_MAX_SWEEPS,
                 max_dv=DEFAULT_MAX_DV, max_nfev=100):
    """
    Identify the parameters by nonlinear least squares of the model output.

    Over ``(k_v, A, beta, gamma, n, y0)`` and the initial state, on the path
    reduced by ``reduce_path``, for a long record on up to 8 windows; errors
    are over all samples.

    Parameters
    ----------
    v, y : array_like
        Voltage [V] and displacement [m].
    initial, z0 : optional
        Starting parameters and state [m]; default: the analytical estimate.
    offset_run : tuple of array_like, optional
        ``(v2, y2)`` for the analytical estimate.
    max_points, max_sweeps : optional
        Samples kept for the fit; its voltage travel budget in traversals of the span.
    max_dv, max_nfev : optional
        Integration sub-step [V]; most residual evaluations of the solver.

    Returns
    -------
    IdentificationResult
        The fitted parameters, state at the first sample and output errors.

    """
    v, y = _check_record(v, y)
    fit = _OutputFit(v, y, _fit_windows(v, max_sweeps), max_points, max_dv)
    if fit.v.size <= 6 + fit.starts.size:
        raise IdentificationError('too few samples for the nonlinear fit')
    if initial is None:
        start = identify_paper(v, y, offset_run=offset_run, max_dv=max_dv)
        initial, z0 = start.params, start.z0
    elif z0 is None:
        z0 = y[0] - initial.k_v * v[0] - initial.y0
    z_path = simulate_trial(v[:fit.starts[-1] + 1], initial, z0, max_dv)
    x0 = fit.to_x(initial, z_path[fit.starts])
    del z_path
    solution = _solve(fit, x0, max_nfev)
    params, z_first = fit.from_x(solution.x)
    # The solver's last Jacobian is the one at the solution: no new simulation.
    identifiability = _from_jacobian(fit, solution.x, solution.jac, solution.fun, params)
    return score(v, y, params, z_first, 'nls', max_dv, identifiability)
