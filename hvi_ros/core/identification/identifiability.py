"""
Which parameters a record determines: confidence intervals, bounds, correlations.

Gauss-Newton from the output fit's Jacobian on its own unknowns (white noise
assumed, so a lower bound); see docs/identification_report.md.
"""

from dataclasses import dataclass
import math

from hvi_ros.core.bouc_wen import DEFAULT_MAX_DV
from hvi_ros.core.identification.excitation import _fit_windows
from hvi_ros.core.identification.output_fit import (
    _OutputFit, DEFAULT_MAX_POINTS, DEFAULT_MAX_SWEEPS, K_V_FLOOR, N_BOUNDS, simulate_trial,
)
import numpy as np

__all__ = ['CORRELATION_LIMIT', 'Identifiability', 'PARAMETER_NAMES', 'assess_identifiability']

PARAMETER_NAMES = ('k_v', 'A', 'beta', 'gamma', 'n', 'y0', 'z0')
"""The identified quantities, in the order of the fit's unknowns."""

CORRELATION_LIMIT = 0.99
"""Pairs of parameters correlated at least this strongly are reported."""

_Z95 = 1.959964
_SINGULAR = 1e12
# Largest 95 % half-width of a determined unknown, in the fit's scaled
# form: a fraction of k_v for k_v, of the data's slope for A, beta Z^n and
# gamma Z^n, of the displacement span for y0 and z0; n absolutely.
_LIMITS = {'k_v': 0.05, 'A': 0.05, 'beta': 0.05, 'gamma': 0.05, 'n': 0.25, 'y0': 0.05,
           'z0': 0.05}


@dataclass(frozen=True)
class Identifiability:
    """
    How well a record determines each identified parameter.

    Parameters
    ----------
    ci95 : dict
        95 % half-width of each of :data:`PARAMETER_NAMES` (SI); inf if undetermined.
    undetermined : tuple of str
        Parameters whose half-width in the fit's form exceeds its limit.
    at_bounds : dict
        Parameters on a bound of the fit, with the bound.
    correlations : tuple
        ``(name, name, r)`` of the fit's unknowns with ``|r| >= CORRELATION_LIMIT``.
    condition : float
        Condition number of the Jacobian with normalized columns.

    """

    ci95: dict
    undetermined: tuple
    at_bounds: dict
    correlations: tuple
    condition: float

    @property
    def identifiable(self):
        """Tell whether every parameter is determined and none is on a bound."""
        return not self.undetermined and not self.at_bounds

    def to_dict(self):
        """Return the assessment as plain JSON-ready values (null for inf)."""
        def finite(value):
            return float(value) if math.isfinite(value) else None

        return {
            'identifiable': self.identifiable,
            'ci95': {name: finite(value) for name, value in self.ci95.items()},
            'undetermined': list(self.undetermined),
            'at_bounds': {name: float(bound) for name, bound in self.at_bounds.items()},
            'correlations': [[a, b, float(r)] for a, b, r in self.correlations],
            'condition': finite(self.condition),
        }


def _to_parameters(fit, params, unknowns):
    """Return d(SI parameters)/d(scaled unknowns), one row per parameter name."""
    s, z, y = fit.slope_scale, fit.z_scale, fit.y_scale
    gain = np.zeros((len(PARAMETER_NAMES), unknowns))
    gain[0, 0] = gain[1, 1] = s
    gain[2, 2] = gain[3, 3] = s * z ** -params.n
    gain[2, 4] = -math.log(z) * params.beta
    gain[3, 4] = -math.log(z) * params.gamma
    gain[4, 4] = 1.0
    gain[5, 5] = gain[6, 6] = y
    return gain


def _deviations(covariance):
    return np.sqrt(np.maximum(np.diag(covariance), 0.0))


def _undetermined(x, half_widths):
    """Return the names whose scaled half-width exceeds its limit."""
    scales = np.ones(len(PARAMETER_NAMES))
    scales[0] = abs(x[0])
    return tuple(name for name, width, scale in zip(PARAMETER_NAMES, half_widths, scales)
                 if not width <= _LIMITS[name] * scale)


def _strong_correlations(covariance):
    """Return the pairs correlated beyond the limit, strongest first."""
    sd = _deviations(covariance)
    with np.errstate(invalid='ignore', divide='ignore'):
        r = covariance / np.outer(sd, sd)
    count = len(PARAMETER_NAMES)
    pairs = [(PARAMETER_NAMES[i], PARAMETER_NAMES[j], float(r[i, j]))
             for i in range(count) for j in range(i + 1, count)
             if abs(r[i, j]) >= CORRELATION_LIMIT]
    return tuple(sorted(pairs, key=lambda pair: -abs(pair[2])))


def _bounds_reached(fit, params):
    reached = {}
    floor = K_V_FLOOR * fit.slope_scale
    if params.k_v <= floor * (1.0 + 1e-6):
        reached['k_v'] = floor
    for bound in N_BOUNDS:
        if abs(params.n - bound) <= 1e-6 * bound:
            reached['n'] = bound
    return reached


def assess_identifiability(v, y, params, z0, max_dv=DEFAULT_MAX_DV):
    """
    Assess what a record determines of identified parameters.

    Parameters
    ----------
    v, y, params, z0
        The record, the parameters and their state at the first sample.
    max_dv : float, optional
        Integration sub-step [V].

    Returns
    -------
    Identifiability
        Intervals, undetermined parameters, bounds, correlations, condition.

    """
    fit = _OutputFit(v, y, _fit_windows(v, DEFAULT_MAX_SWEEPS), DEFAULT_MAX_POINTS, max_dv)
    z_path = simulate_trial(v[:fit.starts[-1] + 1], params, z0, max_dv)
    x = fit.to_x(params, z_path[fit.starts])
    return _from_jacobian(fit, x, fit.jacobian(x), fit.residuals(x), params)


def _from_jacobian(fit, x, jacobian, residuals, params):
    """Return the assessment from the output fit's Jacobian and residuals at ``x``."""
    rows, unknowns = jacobian.shape
    norms = np.linalg.norm(jacobian, axis=0)
    condition, covariance = math.inf, None
    if rows > unknowns and np.all(norms > 0.0):
        singular, basis = np.linalg.svd(jacobian / norms, full_matrices=False)[1:]
        condition = float(singular[0] / singular[-1])
        if condition < _SINGULAR:
            variance = float(residuals @ residuals) / (rows - unknowns)
            covariance = variance * ((basis.T / singular ** 2) @ basis) / np.outer(norms, norms)
    if covariance is None:
        ci95 = {name: math.inf for name in PARAMETER_NAMES}
        undetermined, correlations = PARAMETER_NAMES, ()
    else:
        gain = _to_parameters(fit, params, unknowns)
        ci95 = dict(zip(PARAMETER_NAMES, _Z95 * _deviations(gain @ covariance @ gain.T)))
        own = covariance[:len(PARAMETER_NAMES), :len(PARAMETER_NAMES)]
        undetermined = _undetermined(x, _Z95 * _deviations(own))
        correlations = _strong_correlations(own)
    return Identifiability(ci95=ci95, undetermined=undetermined,
                           at_bounds=_bounds_reached(fit, params), correlations=correlations,
                           condition=condition)
