"""The output-error objective: the model's simulated output against the measured one."""

from hvi_ros.core.bouc_wen import BoucWenModel, BoucWenParams, simulate_hysteresis
from hvi_ros.core.identification.excitation import reduce_path
from hvi_ros.core.identification.results import _make_params
import numpy as np

__all__ = ['DEFAULT_MAX_POINTS', 'DEFAULT_MAX_SWEEPS', 'K_V_FLOOR', 'N_BOUNDS', 'simulate_trial']


DEFAULT_MAX_POINTS = 10000
"""Samples the output fit compares, over all its windows."""


DEFAULT_MAX_SWEEPS = 100
"""Voltage travel budget of the output fit, in traversals of the span."""


N_BOUNDS = (0.05, 20.0)
"""Bounds of the exponent ``n`` in the output fit."""


K_V_FLOOR = 1e-9
"""Lower bound of ``k_v`` in the output fit, in units of the data's slope scale."""


def simulate_trial(v, params, z0, max_dv):
    """
    Return ``z`` along a path, NaN from where a trial diverges, alike with either kernels.

    Compiled kernels go on in inf there, Python kernels (a node's) raise.

    Parameters
    ----------
    v, params, z0, max_dv
        Voltage [V], trial parameters, state at the first sample [m], sub-step [V].

    Returns
    -------
    numpy.ndarray
        ``z`` at each sample [m].

    """
    try:
        return simulate_hysteresis(v, params, z0=z0, max_dv=max_dv)
    except (ArithmeticError, ValueError):
        pass
    model = BoucWenModel(params, max_dv)
    model.reset(v[0], z0)
    z = np.full(v.size, np.nan)
    try:
        for k, voltage in enumerate(v):
            model.step(voltage)
            z[k] = model.z
    except (ArithmeticError, ValueError):
        pass
    return z


class _OutputFit:
    """
    Residuals and Jacobian of the scaled output fit over the fit windows.

    Unknowns ``[k_v/S, A/S, b/S, g/S, n, y0/Y, z0_1/Y, ...]`` (``S`` the slope
    scale, ``Y`` the span, ``b = beta Z^n``, ``g = gamma Z^n``, ``Z = Y/10``).
    """

    def __init__(self, v, y, windows, max_points, max_dv):
        kept = [start + reduce_path(v[start:stop], max_points / len(windows))
                for start, stop in windows]
        self.starts = np.array([start for start, _ in windows])
        self.paths = [v[index] for index in kept]
        self.v = np.concatenate(self.paths)
        self.data = np.concatenate([y[index] for index in kept])
        self.rows = np.cumsum([0] + [path.size for path in self.paths])
        self.y_scale = float(np.ptp(y))
        self.slope_scale = self.y_scale / float(np.ptp(v))
        self.z_scale = 0.1 * self.y_scale
        self.max_dv = max_dv
        self._last = None

    def to_x(self, params, z0s):
        """Return the scaled unknowns for parameters and window initial states."""
        s, zz = self.slope_scale, self.z_scale ** params.n
        return np.array([params.k_v / s, params.A / s, params.beta * zz / s,
                         params.gamma * zz / s, params.n, params.y0 / self.y_scale]
                        + [z0 / self.y_scale for z0 in z0s])

    def from_x(self, x):
        """Return the parameters and the first window's initial state [m]."""
        s, zz = self.slope_scale, self.z_scale ** x[4]
        params = _make_params(x[0] * s, x[1] * s, x[2] * s / zz, x[3] * s / zz, x[4],
                              x[5] * self.y_scale)
        return params, float(x[6] * self.y_scale)

    def _z(self, x):
        """Scaled hysteresis at the kept samples of every window."""
        # The solver asks for the Jacobian at the point it just evaluated.
        if self._last is not None and np.array_equal(self._last[0], x):
            return self._last[1]
        s, zz = self.slope_scale, self.z_scale ** x[4]
        params = BoucWenParams(k_v=1.0, A=x[1] * s, beta=x[2] * s / zz, gamma=x[3] * s / zz,
                               n=x[4])
        # Trial parameters may diverge; residuals() bounds what comes out.
        with np.errstate(over='ignore', invalid='ignore'):
            z = np.concatenate([
                simulate_trial(path, params, z0 * self.y_scale, self.max_dv)
                for path, z0 in zip(self.paths, x[6:])]) / self.y_scale
        self._last = (x.copy(), z)
        return z

    def residuals(self, x):
        """Return the scaled output errors at the kept samples."""
        with np.errstate(over='ignore', invalid='ignore'):
            model = x[0] * self.slope_scale * self.v / self.y_scale + x[5] + self._z(x)
            r = model - self.data / self.y_scale
        # A diverging trial (a shape coefficient of the wrong sign) gives
        # huge or non-finite errors; bounded ones make the solver step back.
        return np.where(np.isfinite(r), np.clip(r, -1e3, 1e3), 1e3)

    def jacobian(self, x):
        """Return d(residuals)/dx: k_v and y0 exactly, the rest by differences."""
        jac = np.zeros((self.v.size, x.size))
        jac[:, 0] = self.slope_scale * self.v / self.y_scale
        jac[:, 5] = 1.0
        base = self._z(x)
        # Differences of diverging trials are not finite; they are zeroed below.
        with np.errstate(over='ignore', invalid='ignore'):
            for column in (1, 2, 3, 4):
                step = 1e-7 * max(abs(x[column]), 0.1)
                trial = x.copy()
                trial[column] += step
                jac[:, column] = (self._z(trial) - base) / step
            # The windows are independent: one trial moves every initial state.
            step = 1e-7 * max(float(np.max(np.abs(x[6:]))), 0.1)
            trial = x.copy()
            trial[6:] += step
            shifted = (self._z(trial) - base) / step
        for k in range(x.size - 6):
            rows = slice(self.rows[k], self.rows[k + 1])
            jac[rows, 6 + k] = shifted[rows]
        return np.where(np.isfinite(jac), jac, 0.0)

    def cost(self, x):
        """Return the sum of squared scaled errors."""
        return float(np.sum(self.residuals(x) ** 2))
