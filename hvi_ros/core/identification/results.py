"""Results of an identification and the error type of the identification."""

from dataclasses import dataclass

from hvi_ros.core.bouc_wen import BoucWenParams

__all__ = ['IdentificationError', 'IdentificationReport', 'IdentificationResult', 'MIN_SAMPLES']


MIN_SAMPLES = 20
"""Fewest samples any method accepts."""


class IdentificationError(ValueError):
    """The data cannot support an identification; the message says why."""


@dataclass(frozen=True)
class IdentificationResult:
    """
    Parameters identified by one method and how well they fit (the report's ``results``).

    Parameters
    ----------
    params : BoucWenParams
        Identified parameters (SI).
    z0 : float
        Hysteretic displacement at the first sample [m].
    rms_error_m, max_error_m, steady_rms_error_m, noise_floor_m : float
        Output error: RMS, largest, RMS over settled loops, noise floor [m].
    n_samples : int
        Number of samples of the record.
    method : str
        ``'paper'`` or ``'nls'``.
    monotone, min_slope : bool, float
        Whether the loop is monotone over the voltage span; its smallest slope [m/V].
    identifiability : Identifiability or None, optional
        From the fit's own Jacobian, where the method has it.

    """

    params: BoucWenParams
    z0: float
    rms_error_m: float
    max_error_m: float
    n_samples: int
    method: str
    monotone: bool
    min_slope: float
    steady_rms_error_m: float
    noise_floor_m: float
    identifiability: object = None

    def to_dict(self):
        """Return the result as plain JSON-ready values (SI units)."""
        return {
            'params': self.params.to_dict(), 'z0': float(self.z0),
            'rms_error_m': float(self.rms_error_m), 'max_error_m': float(self.max_error_m),
            'n_samples': int(self.n_samples), 'method': self.method,
            'monotone': bool(self.monotone), 'min_slope': float(self.min_slope),
            'steady_rms_error_m': float(self.steady_rms_error_m),
            'noise_floor_m': float(self.noise_floor_m),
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
        Result of the nonlinear fit; None if not run or failed.
    chosen, reason : str
        ``'paper'`` or ``'nls'``, and why.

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
