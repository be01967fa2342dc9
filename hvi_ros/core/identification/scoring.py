"""How well a parameter set reproduces a record: its output errors and its loop."""

import math

from hvi_ros.core.bouc_wen import monotonicity
from hvi_ros.core.identification.excitation import _settled_loops
from hvi_ros.core.identification.noise import noise_floor
from hvi_ros.core.identification.output_fit import simulate_trial
from hvi_ros.core.identification.results import IdentificationResult
import numpy as np

__all__ = ['score']


_BLOCK = 1 << 16


def _add_scaled(target, source, scale):
    """Add ``scale * source`` to ``target`` a block at a time, without a full-size temporary."""
    for start in range(0, target.size, _BLOCK):
        target[start:start + _BLOCK] += scale * source[start:start + _BLOCK]


def _rms(error):
    return float(math.sqrt(np.dot(error, error) / error.size))


def score(v, y, params, z0, method, max_dv, identifiability=None):
    """
    Simulate a parameter set over a record and return it as a result.

    Parameters
    ----------
    v, y : numpy.ndarray
        Voltage [V] and measured displacement [m].
    params, z0
        The parameters and their hysteretic state at the first sample [m].
    method : str
        Name of the method that found them.
    max_dv, identifiability
        Integration sub-step [V]; what the record determines of them, if known.

    Returns
    -------
    IdentificationResult
        Output errors, noise floor and monotonicity of the loop.

    """
    # The output error k_v v + y0 + z - y, built in place on z.
    error = simulate_trial(v, params, z0, max_dv)
    error += params.y0
    error -= y
    _add_scaled(error, v, params.k_v)
    if np.all(np.isfinite(error)):
        rms, worst = _rms(error), max(float(np.max(error)), -float(np.min(error)))
        steady, noise = _rms(error[_settled_loops(v)]), noise_floor(error)
    else:
        rms = worst = steady = math.inf
        noise = math.nan
    check = monotonicity(params, float(v.min()), float(v.max()), max_dv)
    return IdentificationResult(params=params, z0=float(z0), rms_error_m=rms,
                                max_error_m=worst, n_samples=int(v.size), method=method,
                                monotone=bool(check.is_monotone), min_slope=check.min_slope,
                                steady_rms_error_m=steady, noise_floor_m=noise,
                                identifiability=identifiability)
