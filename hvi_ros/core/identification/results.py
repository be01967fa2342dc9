"""Results of an identification, and the checks every method makes of its record."""

from dataclasses import dataclass
import math

from hvi_ros.core.bouc_wen import BoucWenParams, monotonicity, simulate_output
import numpy as np

__all__ = ['IdentificationError', 'IdentificationReport', 'IdentificationResult', 'MIN_SAMPLES']


MIN_SAMPLES = 20
"""Fewest samples any method accepts."""


class IdentificationError(ValueError):
    """The data cannot support an identification; the message says why."""


@dataclass(frozen=True)
class IdentificationResult:
    """
    Parameters identified by one method and how well they fit the data.

    Parameters
    ----------
    params : BoucWenParams
        Identified parameters (SI).
    z0 : float
        Hysteretic displacement at the first sample [m].
    rms_error_m : float
        RMS of the model output minus the data over all samples [m].
    max_error_m : float
        Largest absolute model output error over all samples [m].
    n_samples : int
        Number of samples of the record.
    method : str
        ``'paper'`` or ``'nls'``.
    monotone : bool
        Whether the identified loop is monotone over the data's voltage span.

    """

    params: BoucWenParams
    z0: float
    rms_error_m: float
    max_error_m: float
    n_samples: int
    method: str
    monotone: bool

    def to_dict(self):
        """
        Return the result as plain JSON-ready values (SI units).

        Returns
        -------
        dict
            ``params`` (dict), ``z0``, ``rms_error_m``, ``max_error_m``,
            ``n_samples``, ``method``, ``monotone``.

        """
        return {
            'params': self.params.to_dict(), 'z0': float(self.z0),
            'rms_error_m': float(self.rms_error_m), 'max_error_m': float(self.max_error_m),
            'n_samples': int(self.n_samples), 'method': self.method,
            'monotone': bool(self.monotone),
        }


@dataclass(frozen=True)
class IdentificationReport:
    """
    Results of both methods and which one was chosen.

    Parameters
    ----------
    paper : IdentificationResult
        Result of the analytical method.
    nls : IdentificationResult or None
        Result of the nonlinear fit; None if it was not run or failed.
    chosen : str
        ``'paper'`` or ``'nls'``.
    reason : str
        Why that method was chosen (e.g. why the fit was rejected).

    """

    paper: IdentificationResult
    nls: object
    chosen: str
    reason: str

    @property
    def result(self):
        """Return the result of the chosen method."""
        return self.nls if self.chosen == 'nls' else self.paper


def _make_params(k_v, a, beta, gamma, n, y0):
    try:
        return BoucWenParams(k_v=float(k_v), A=float(a), beta=float(beta), gamma=float(gamma),
                             n=float(n), y0=float(y0))
    except ValueError as error:
        raise IdentificationError(f'identified parameters are invalid: {error}') from None


def _result(v, y, params, z0, method, max_dv):
    error = simulate_output(v, params, z0=z0, max_dv=max_dv) - y
    finite = np.all(np.isfinite(error))
    rms = float(np.sqrt(np.mean(error ** 2))) if finite else math.inf
    worst = float(np.max(np.abs(error))) if finite else math.inf
    check = monotonicity(params, float(v.min()), float(v.max()), max_dv)
    return IdentificationResult(params=params, z0=float(z0), rms_error_m=rms,
                                max_error_m=worst, n_samples=int(v.size), method=method,
                                monotone=bool(check.is_monotone))
