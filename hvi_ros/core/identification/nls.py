"""
Nonlinear least squares of the whole simulated output, started from the paper's estimate.

It fits ``(k_v, A, beta, gamma, n, y0)`` and the unknown initial hysteretic
state; this is the robust method.
"""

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

    Minimizes the squared difference between ``simulate_output`` and the
    measured displacement over ``(k_v, A, beta, gamma, n, y0)`` and the
    unknown initial hysteretic state (real data starts from an unknown
    state) with ``scipy.optimize.least_squares``, started from ``initial``
    or else from the ``identify_paper`` estimate.

    Data reduction, for speed: the model is rate-independent, so the path
    is reduced by ``reduce_path`` (every reversal kept, even stride in
    between) and the model is compared with the measured output at the
    kept samples only. That comparison is exact for the model. Averaging
    the measurement between kept samples would use more of the data, but
    the model output is curved in ``v`` there, so the bin average differs
    from the model at any one voltage by a bias that more data does not
    remove; a few thousand samples already make the noise contribution to
    the parameters small. A record whose voltage travel exceeds
    ``max_sweeps`` traversals of its span is fitted on up to 8 windows of
    equal travel spread over it, each with its own fitted initial state,
    which bounds the cost of a simulation. The reported errors are over all
    samples.

    Parameters
    ----------
    v, y : array_like
        The record: voltage [V] and displacement [m], as for ``identify_paper``.
    initial : BoucWenParams, optional
        Starting parameters; defaults to the analytical estimate.
    z0 : float, optional
        Starting hysteretic state at the first sample [m], with ``initial``;
        defaults to ``y[0] - k_v v[0] - y0``.
    offset_run : tuple of array_like, optional
        ``(v2, y2)`` for the analytical estimate (see ``identify_paper``).
    max_points : int, optional
        Samples kept for the fit, over all windows.
    max_sweeps : float, optional
        Voltage travel budget of the fit, in traversals of the span.
    max_dv : float, optional
        Integration sub-step [V].
    max_nfev : int, optional
        Most residual evaluations of the solver.

    Returns
    -------
    IdentificationResult
        The fitted parameters, the fitted state at the first sample and the
        output error over all samples.

    Raises
    ------
    IdentificationError
        If the data are unusable, no starting estimate exists, or the solver
        fails or returns invalid parameters.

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
