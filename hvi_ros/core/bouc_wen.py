"""
Bouc-Wen hysteresis of the piezo stack, eqs. (1), (2) and (6) of the paper.

``y = k_v v + y0 + z``, ``z`` integrated in voltage by RK4 (the model is
rate-independent); docs/models.md gives the scheme. SI units.
"""

from dataclasses import asdict, dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.stepper import ParamsRecord, require_finite, state_value
import numpy as np

# The kernels on packed arrays (bouc_wen_step, advance_z, integrate_branch,
# step_limit) serve the core's other kernels and are not part of the API.
__all__ = [
    'BoucWenModel', 'BoucWenParams', 'DEFAULT_MAX_DV', 'Monotonicity', 'STEP_ACCURACY',
    'hysteresis_slope', 'monotonicity', 'simulate_hysteresis', 'simulate_output',
]

DEFAULT_MAX_DV = 2.0
"""Largest voltage sub-step of the integrator [V]."""

STEP_ACCURACY = 0.05
"""Bound on ``h L`` of one RK4 sub-step, see ``step_limit``."""

_PARAM_NAMES = ('k_v', 'A', 'beta', 'gamma', 'n', 'y0')


@dataclass(frozen=True)
class BoucWenParams(ParamsRecord):
    """
    Parameters of the Bouc-Wen output model, SI units.

    Parameters
    ----------
    k_v, A : float
        Linear gain, > 0, and slope of ``z`` at ``z = 0`` [m/V].
    beta, gamma, n : float
        Shape coefficients [m^(1-n)/V] and exponent [-], > 0.
    y0 : float, optional
        Displacement at zero voltage and zero hysteresis [m].

    """

    k_v: float
    A: float
    beta: float
    gamma: float
    n: float
    y0: float = 0.0

    def __post_init__(self):
        """Check the values; raise ``ValueError`` with the reason."""
        require_finite(self, _PARAM_NAMES)
        if self.k_v <= 0.0:
            raise ValueError(f'k_v must be > 0 m/V, got {self.k_v!r}')
        if self.n <= 0.0:
            raise ValueError(f'n must be > 0, got {self.n!r}')

    def coeffs(self):
        """Return the kernels' coefficients ``[k_v, A, beta, gamma, n, y0]``."""
        return np.array([getattr(self, name) for name in _PARAM_NAMES], dtype=float)

    def to_dict(self):
        """Return the parameters as a dict of floats by field name."""
        return {key: float(value) for key, value in asdict(self).items()}

    @classmethod
    def from_dict(cls, values):
        """Build parameters from a mapping, ignoring unrelated keys; ``y0`` is optional."""
        missing = [name for name in _PARAM_NAMES[:5] if name not in values]
        if missing:
            raise ValueError(f'missing Bouc-Wen parameter(s): {", ".join(missing)}')
        return cls(**{name: float(values[name]) for name in _PARAM_NAMES if name in values})

    @classmethod
    def from_micrometres(cls, k_v, A, beta, gamma, n, y0=0.0):
        """Build SI parameters from the paper's micrometre-based units."""
        shape_scale = 1e-6 ** (1.0 - n)
        return cls(k_v=k_v * 1e-6, A=A * 1e-6, beta=beta * shape_scale,
                   gamma=gamma * shape_scale, n=n, y0=y0 * 1e-6)


@njit
def hysteresis_slope(z, direction, a, beta, gamma, n):
    """
    Return dz/dv of eq. (6) on the branch of a direction.

    Parameters
    ----------
    z, direction : float
        Hysteretic displacement [m] and sign of the voltage change, +1.0 or -1.0.
    a, beta, gamma, n : float
        Bouc-Wen parameters (SI).

    Returns
    -------
    float
        dz/dv [m/V].

    """
    # The paper's sgn(x) is +1 for x >= 0.
    branch = 1.0 if direction * z >= 0.0 else -1.0
    return a - (gamma + beta * branch) * abs(z) ** n


@njit
def _slope_in(z, direction, a, beta, gamma, n, k_v):
    s = hysteresis_slope(z, direction, a, beta, gamma, n)
    # In the output y = k_v v + z, dz/dy = s / (k_v + s); k_v = 0 means in v.
    return s if k_v == 0.0 else s / (k_v + s)


@njit
def _rk4(z, h, direction, a, beta, gamma, n, k_v):
    k1 = _slope_in(z, direction, a, beta, gamma, n, k_v)
    k2 = _slope_in(z + 0.5 * h * k1, direction, a, beta, gamma, n, k_v)
    k3 = _slope_in(z + 0.5 * h * k2, direction, a, beta, gamma, n, k_v)
    k4 = _slope_in(z + h * k3, direction, a, beta, gamma, n, k_v)
    return z + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0


@njit
def integrate_branch(z, h, steps, direction, a, beta, gamma, n, k_v):
    """Integrate ``z`` on a branch, in ``v`` (``k_v = 0``) or in ``y``, split where it is 0."""
    for _ in range(steps):
        z_next = _rk4(z, h, direction, a, beta, gamma, n, k_v)
        if z != 0.0 and (z_next > 0.0) != (z > 0.0) and z_next != 0.0:
            # The slope is close to A near zero, so a secant step finds it.
            fraction = z / (z - z_next)
            z_zero = _rk4(z, fraction * h, direction, a, beta, gamma, n, k_v)
            z_next = _rk4(z_zero, (1.0 - fraction) * h, direction, a, beta, gamma, n, k_v)
        z = z_next
    return z


@njit
def step_limit(z, a, beta, gamma, n, max_dv):
    """Return the largest voltage sub-step from ``z`` with ``h L <= STEP_ACCURACY``."""
    scale = max(abs(z), abs(a) * max_dv, 1e-300)
    lipschitz = (abs(beta) + abs(gamma)) * n * scale ** (n - 1.0)
    if lipschitz * max_dv <= STEP_ACCURACY:
        return max_dv
    return max(STEP_ACCURACY / lipschitz, max_dv / 64.0)


@njit
def advance_z(z, dv, a, beta, gamma, n, max_dv):
    """Integrate the hysteretic displacement ``z`` over a voltage increment ``dv``."""
    if dv == 0.0:
        return z
    direction = 1.0 if dv > 0.0 else -1.0
    steps = int(math.ceil(abs(dv) / step_limit(z, a, beta, gamma, n, max_dv)))
    return integrate_branch(z, dv / steps, steps, direction, a, beta, gamma, n, 0.0)


@njit
def bouc_wen_step(state, coeffs, v):
    """Advance ``state = [v, z]`` to the voltage ``v``; return ``k_v v + y0 + z`` [m]."""
    z = advance_z(state[1], v - state[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4],
                  coeffs[6])
    state[0] = v
    state[1] = z
    return coeffs[0] * v + coeffs[5] + z


@njit
def _simulate(v, coeffs, v_start, z_start, out_z):
    state = np.empty(2)
    state[0] = v_start
    state[1] = z_start
    for i in range(v.shape[0]):
        bouc_wen_step(state, coeffs, v[i])
        out_z[i] = state[1]


def _model_coeffs(params, max_dv):
    if not max_dv > 0.0:
        raise ValueError(f'max_dv must be > 0 V, got {max_dv!r}')
    return np.append(params.coeffs(), float(max_dv))


def simulate_hysteresis(v, params, z0=0.0, v0=None, max_dv=DEFAULT_MAX_DV):
    """
    Return the hysteretic displacement along a voltage sequence.

    Parameters
    ----------
    v : array_like
        Voltage samples [V].
    params : BoucWenParams
        Model parameters.
    z0, v0 : float, optional
        State before the first sample [m, V]; ``v0`` defaults to ``v[0]``.
    max_dv : float, optional
        Largest integration sub-step [V].

    Returns
    -------
    numpy.ndarray
        ``z`` at each sample [m].

    """
    v = np.ascontiguousarray(v, dtype=float)
    out = np.empty_like(v)
    if v.size:
        start = v[0] if v0 is None else float(v0)
        _simulate(v, _model_coeffs(params, max_dv), start, float(z0), out)
    return out


def simulate_output(v, params, z0=0.0, v0=None, max_dv=DEFAULT_MAX_DV):
    """
    Return the model output ``y = k_v v + y0 + z`` along a voltage sequence.

    Parameters
    ----------
    v, params, z0, v0, max_dv
        As for :func:`simulate_hysteresis`.

    Returns
    -------
    numpy.ndarray
        Output displacement at each sample [m].

    """
    v = np.asarray(v, dtype=float)
    return params.k_v * v + params.y0 + simulate_hysteresis(v, params, z0, v0, max_dv)


class BoucWenModel:
    """
    Bouc-Wen model stepped one voltage sample at a time.

    Parameters
    ----------
    params : BoucWenParams
        Model parameters.
    max_dv : float, optional
        Largest integration sub-step [V].

    """

    def __init__(self, params, max_dv=DEFAULT_MAX_DV):
        self.params = params
        self.coeffs = _model_coeffs(params, max_dv)
        self.state = np.zeros(2)

    def reset(self, v=0.0, z=0.0):
        """Set the voltage ``v`` [V] and the hysteretic displacement ``z`` [m]."""
        self.state[:] = (v, z)

    z = state_value(1, 'Hysteretic displacement [m].')

    def step(self, v):
        """Apply a voltage sample ``v`` [V] and return the output displacement [m]."""
        return bouc_wen_step(self.state, self.coeffs, float(v))


@dataclass(frozen=True)
class Monotonicity:
    """
    Whether the voltage-to-output loop is monotone over a voltage span.

    Parameters
    ----------
    min_slope : float
        Smallest ``dy/dv`` on any branch in the span [m/V].
    z_min, z_max : float
        Range of the hysteretic displacement over the span [m].

    """

    min_slope: float
    z_min: float
    z_max: float

    @property
    def is_monotone(self):
        """Tell whether the output rises with the voltage on every branch."""
        return self.min_slope > 0.0


def monotonicity(params, v_min, v_max, max_dv=DEFAULT_MAX_DV):
    """
    Check whether ``y(v)`` is monotone, hence invertible, over a voltage span.

    Parameters
    ----------
    params : BoucWenParams
        Model parameters.
    v_min, v_max : float
        Voltage span [V], ``v_min < v_max``, else ``ValueError``.
    max_dv : float, optional
        Largest integration sub-step [V].

    Returns
    -------
    Monotonicity
        Smallest slope and the range of ``z``.

    """
    if not v_min < v_max:
        raise ValueError(f'need v_min < v_max, got {v_min!r} and {v_max!r}')
    sweep = np.linspace(v_min, v_max, 2001)
    cycle = np.concatenate([sweep, sweep[::-1], sweep, sweep[::-1]] * 2)
    z = simulate_hysteresis(cycle, params, 0.0, v_min, max_dv)
    z_min, z_max = min(float(z.min()), 0.0), max(float(z.max()), 0.0)
    slopes = [params.k_v + hysteresis_slope(z_end, direction, params.A, params.beta,
                                            params.gamma, params.n)
              for z_end in (z_min, 0.0, z_max) for direction in (1.0, -1.0)]
    return Monotonicity(min_slope=min(slopes), z_min=z_min, z_max=z_max)
