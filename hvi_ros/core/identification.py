"""
Identification of the Bouc-Wen parameters from a voltage/displacement record.

Two methods:

* ``identify_paper``: the paper's analytical method, eqs. (3)-(14) with the
  errata (``n`` by a least-squares fit of ``ln|A - dz/dv|`` against
  ``ln|z|``, no sign assumption on ``beta + gamma``). It differentiates the
  measured loop, so it degrades with sensor noise.
* ``identify_nls``: nonlinear least squares of the whole simulated output
  over ``(k_v, A, beta, gamma, n, y0)`` and the unknown initial hysteretic
  state, started from the analytical estimate. This is the robust method.

``identify`` runs both and chooses. ``align_zero_order_hold`` pairs
displacement samples with the voltage that produced them.
"""

from dataclasses import dataclass
import math

from hvi_ros.core.bouc_wen import (
    BoucWenParams, DEFAULT_MAX_DV, monotonicity, simulate_hysteresis, simulate_output,
)
import numpy as np
from scipy.optimize import least_squares, minimize_scalar

__all__ = [
    'DEFAULT_MAX_POINTS', 'DEFAULT_MAX_SWEEPS', 'IdentificationError',
    'IdentificationReport', 'IdentificationResult', 'MIN_SAMPLES', 'align_sequence',
    'align_zero_order_hold', 'identify', 'identify_nls', 'identify_paper', 'reduce_path',
    'turning_points',
]

MIN_SAMPLES = 20
"""Fewest samples any method accepts."""

DEFAULT_MAX_POINTS = 10000
"""Samples the output fit compares, over all its windows."""

DEFAULT_MAX_SWEEPS = 100
"""Voltage travel budget of the output fit, in traversals of the span."""

_METHODS = ('nls', 'paper')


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


def align_sequence(t_displacement, voltage, displacement, lag=1):
    """
    Pair samples by their order: voltage ``k`` with displacement ``k + lag``.

    For records of a lockstep simulation, in which every sample has exactly
    one message on each topic and the displacement measured after the
    voltage of sample ``k`` is the ``k + lag``-th. Pairs with a non-finite
    member are dropped.

    Parameters
    ----------
    t_displacement : array_like
        Displacement time stamps (any unit).
    voltage : array_like
        Voltage samples in order [V].
    displacement : array_like
        Displacement samples in order [m].
    lag : int, optional
        Samples by which the displacement follows its voltage, >= 0.

    Returns
    -------
    t : numpy.ndarray
        Time stamps of the kept displacement samples.
    v : numpy.ndarray
        Voltage of each pair [V].
    y : numpy.ndarray
        Displacement of each pair [m].

    Raises
    ------
    IdentificationError
        If no pair can be formed or the lengths of stamps and samples differ.

    """
    t_displacement = np.asarray(t_displacement)
    voltage = np.asarray(voltage, dtype=float)
    displacement = np.asarray(displacement, dtype=float)
    if t_displacement.shape != displacement.shape:
        raise IdentificationError('time stamps and samples must have the same length')
    count = min(voltage.size, displacement.size - lag)
    if lag < 0 or count <= 0:
        raise IdentificationError(f'no voltage sample has a displacement {lag} samples later')
    t, v, y = t_displacement[lag:lag + count], voltage[:count], displacement[lag:lag + count]
    keep = np.isfinite(v) & np.isfinite(y)
    return t[keep], v[keep], y[keep]


def align_zero_order_hold(t_voltage, voltage, t_displacement, displacement):
    """
    Pair each displacement sample with the voltage held when it was taken.

    The drive is piecewise constant (the amplifier holds each commanded
    voltage until the next one), and a displacement measured at time ``t``
    is the response to the voltage applied before it. So each displacement
    sample is paired with the latest voltage stamped strictly before it; a
    voltage stamped at the same instant or later has not acted yet (in a
    bag stamped with simulated time, the voltage computed from a measurement
    carries that measurement's stamp). Displacement samples with no earlier
    voltage have no cause in the record and are dropped.

    Parameters
    ----------
    t_voltage : array_like
        Voltage time stamps (any unit, e.g. ns), sorted or not.
    voltage : array_like
        Voltage samples [V].
    t_displacement : array_like
        Displacement time stamps, same unit.
    displacement : array_like
        Displacement samples [m].

    Returns
    -------
    t : numpy.ndarray
        Time stamps of the kept displacement samples.
    v : numpy.ndarray
        Voltage held at each of them [V].
    y : numpy.ndarray
        The kept displacement samples [m].

    Raises
    ------
    IdentificationError
        If the arrays' lengths disagree or no displacement sample follows a
        voltage.

    """
    t_voltage = np.asarray(t_voltage)
    voltage = np.asarray(voltage, dtype=float)
    t_displacement = np.asarray(t_displacement)
    displacement = np.asarray(displacement, dtype=float)
    if t_voltage.shape != voltage.shape or t_displacement.shape != displacement.shape:
        raise IdentificationError('time stamps and samples must have the same length')
    if voltage.size == 0:
        raise IdentificationError('no voltage samples')
    order = np.argsort(t_voltage, kind='stable')
    t_voltage, voltage = t_voltage[order], voltage[order]
    held = np.searchsorted(t_voltage, t_displacement, side='left') - 1
    keep = held >= 0
    if not np.any(keep):
        raise IdentificationError('no displacement sample after the first voltage')
    return t_displacement[keep], voltage[held[keep]], displacement[keep]


def turning_points(v):
    """
    Return the indices of the voltage reversals of a path.

    A reversal is the sample where the voltage stops moving one way and
    starts moving the other; samples that repeat the previous voltage do not
    count as a direction.

    Parameters
    ----------
    v : array_like
        Voltage samples [V].

    Returns
    -------
    numpy.ndarray
        Sorted indices of the extreme samples, first and last sample
        excluded.

    """
    dv = np.diff(np.asarray(v, dtype=float))
    moving = np.flatnonzero(dv)
    direction = np.sign(dv[moving])
    change = np.flatnonzero(direction[1:] != direction[:-1])
    return moving[change] + 1


def reduce_path(v, max_points):
    """
    Return sample indices that keep every voltage reversal of a path.

    The Bouc-Wen model is rate-independent: its state after a monotone
    stretch of voltage depends only on the stretch's end points. So
    simulating only the kept samples gives exactly (to the integrator's
    sub-step) the same output at those samples as simulating all of them,
    provided every reversal is kept. In between, samples are kept at an
    even stride so that about ``max_points`` remain (more if there are more
    reversals than that).

    Parameters
    ----------
    v : array_like
        Voltage samples [V].
    max_points : int
        Target number of kept samples.

    Returns
    -------
    numpy.ndarray
        Sorted unique indices, including the first and last sample.

    """
    v = np.asarray(v, dtype=float)
    reversals = turning_points(v)
    stride = max(1, math.ceil(v.size / max(int(max_points) - reversals.size, 1)))
    kept = np.concatenate([np.arange(0, v.size, stride), reversals, [v.size - 1]])
    return np.unique(kept)


def _fit_windows(v, max_sweeps):
    """
    Split a record into windows whose total voltage travel fits a budget.

    Returns ``(start, stop)`` index pairs. A record within the budget is one
    window. Otherwise windows of equal travel are spread evenly over the
    record, each starting at a reversal (the first at sample 0), so the fit
    sees every part of a changing drive at a bounded simulation cost.
    """
    travel = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(v)))])
    budget = max_sweeps * np.ptp(v)
    if travel[-1] <= budget:
        return [(0, v.size)]
    count = max(1, min(8, int(max_sweeps // 4)))
    length = budget / count
    reversals = turning_points(v)
    windows = []
    for k in range(count):
        target = k * (travel[-1] - length) / max(count - 1, 1)
        if k == 0:
            start = 0
        else:
            later = reversals[travel[reversals] >= target]
            if later.size == 0:
                break
            start = int(later[0])
        stop = int(np.searchsorted(travel, travel[start] + length, side='right'))
        if windows and start < windows[-1][1]:
            start = windows[-1][1]
        if stop - start >= MIN_SAMPLES:
            windows.append((start, min(stop, v.size)))
    return windows


def _check_record(v, y):
    """Return ``v`` and ``y`` as float arrays, or raise with the reason."""
    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    if v.ndim != 1 or v.shape != y.shape:
        raise IdentificationError(
            f'voltage and displacement must be 1-D of equal length, got shapes '
            f'{v.shape} and {y.shape}')
    if v.size < MIN_SAMPLES:
        raise IdentificationError(f'too few samples: {v.size} < {MIN_SAMPLES}')
    bad = np.count_nonzero(~np.isfinite(v)) + np.count_nonzero(~np.isfinite(y))
    if bad:
        raise IdentificationError(f'{bad} non-finite sample(s); drop them first')
    if not np.ptp(v) > 0.0:
        raise IdentificationError('the voltage is constant')
    if not np.ptp(y) > 0.0:
        raise IdentificationError('the displacement is constant')
    if turning_points(v).size == 0:
        raise IdentificationError('the voltage never reverses, so there is no loop')
    return v, y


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


def _rising_samples(v):
    """
    Return the samples of the rising branches and a segment id for each.

    A rising segment runs from a minimum of the path to the next maximum,
    both included; repeated voltages (a held drive) stay in their segment.
    """
    bounds = np.concatenate([[0], turning_points(v), [v.size - 1]])
    starts, stops = bounds[:-1], bounds[1:]
    up = v[stops] > v[starts]
    starts, stops = starts[up], stops[up]
    lengths = stops - starts + 1
    segment = np.repeat(np.arange(starts.size), lengths)
    offsets = np.arange(segment.size) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    return np.repeat(starts, lengths) + offsets, segment


def _secant_slopes(v, z, segment, window):
    """
    Return secant slopes dz/dv over about ``window`` volts on each segment.

    Each sample is paired with the first later sample of the same segment
    at least ``window`` volts higher. The secant slope, assigned to the mean
    ``z`` of the pair, is second-order accurate in the window, and its noise
    falls as ``1 / window``. Returns the slopes and their ``z``.
    """
    # Offsetting each segment keeps a pair from reaching into another one.
    spacing = 2.0 * (np.ptp(v) + window) + 1.0
    u = v + spacing * segment
    partner = np.searchsorted(u, u + window, side='left')
    valid = partner < v.size
    i = np.flatnonzero(valid)
    j = partner[valid]
    same = segment[j] == segment[i]
    i, j = i[same], j[same]
    return (z[j] - z[i]) / (v[j] - v[i]), 0.5 * (z[i] + z[j])


def _bin_by_z(z, w, bins):
    """Average ``w`` and ``|z|`` in equal-width bins of ``|z|``; return means and counts."""
    magnitude = np.abs(z)
    edges = np.linspace(magnitude.min(), magnitude.max(), bins + 1)
    which = np.clip(np.searchsorted(edges, magnitude, side='right') - 1, 0, bins - 1)
    count = np.bincount(which, minlength=bins).astype(float)
    full = count > 0
    mean_z = np.bincount(which, magnitude, bins)[full] / count[full]
    mean_w = np.bincount(which, w, bins)[full] / count[full]
    return mean_z, mean_w, count[full]


def _settled_loops(v):
    """
    Return the slice of the record over its settled whole loops.

    From one reversal to a later one of the same kind (maximum to maximum or
    minimum to minimum) the hysteresis runs whole loops. A record that
    starts from an unknown state settles onto its loop within about a
    half cycle, so the loops start at the second reversal when at least a
    whole loop follows it. Falls back to the whole record.
    """
    reversals = turning_points(v)
    if reversals.size >= 4:
        reversals = reversals[1:]
    if reversals.size < 3:
        return slice(None)
    last = reversals[(reversals.size - 1) // 2 * 2]
    return slice(int(reversals[0]), int(last) + 1)


def _first_k_v(v, y, offset_run):
    """Return ``k_v`` by eqs. (3)-(5) with an offset run, else the LS line's slope."""
    if offset_run is None:
        loops = _settled_loops(v)
        return float(np.polyfit(v[loops], y[loops], 1)[0])
    v2, y2 = (np.asarray(a, dtype=float) for a in offset_run)
    if v2.shape != v.shape or y2.shape != y.shape:
        raise IdentificationError('the offset run must have as many samples as the record')
    if not (np.all(np.isfinite(v2)) and np.all(np.isfinite(y2))):
        raise IdentificationError('the offset run has non-finite samples')
    shift = v2 - v
    q = float(np.mean(shift))
    if not abs(q) > 1e-9 * np.ptp(v) or np.ptp(shift) > 1e-6 * abs(q):
        raise IdentificationError(
            'the offset run must be the same voltage shifted by a constant q != 0')
    return float(np.mean(y2 - y) / q)


def _offset_for(v, y, k_v):
    """
    Return ``y0`` as the mean of ``y - k_v v`` over the settled loops.

    The mean is weighted by voltage travel: a Bouc-Wen loop is point
    symmetric about its centre (the slope law is unchanged by reversing
    both ``z`` and the direction), so ``z`` averages to zero over a loop in
    voltage, whatever the drive's time course and sampling.
    """
    loops = _settled_loops(v)
    v, y = v[loops], y[loops]
    steps = np.abs(np.diff(v))
    travel = np.concatenate([steps, [0.0]]) + np.concatenate([[0.0], steps])
    return float(np.sum(travel * (y - k_v * v)) / np.sum(travel))


def _fit_exponent(mean_z, mean_w, count):
    """Return ``n`` of binned ``w = c z^n``, z > 0, by the log-linear fit of eqs. (8)-(10)."""
    sign = 1.0 if np.sum(count * mean_w) >= 0.0 else -1.0
    usable = (sign * mean_w > 0.0) & (mean_z > 0.0)
    if np.count_nonzero(usable) < 3:
        raise IdentificationError('too few usable rising-branch points with z > 0 to fit n')
    # The error of ln|w| is that of w divided by |w|, hence the weights.
    n = float(np.polyfit(np.log(mean_z[usable]), np.log(sign * mean_w[usable]), 1,
                         w=np.abs(mean_w[usable]) * np.sqrt(count[usable]))[0])
    if not n > 0.0:
        raise IdentificationError(f'the log-linear fit gave n = {n:.3g} <= 0')
    return n


def _fit_slope_law(z, s, weights, n):
    """Weighted least-squares ``(A, beta + gamma, gamma - beta)`` of eq. (6) for ``n``."""
    power = np.abs(z) ** n
    design = np.column_stack([np.ones_like(z), -power * (z > 0.0), -power * (z < 0.0)])
    solution = np.linalg.lstsq(design * weights[:, None], s * weights, rcond=None)[0]
    return tuple(float(value) for value in solution)


def _hysteresis_estimate(v, z, window, bins, zero_band, iterations=4):
    """
    Return ``(A, beta, gamma, n)`` from the decomposed hysteresis, eqs. (6)-(14).

    ``A`` starts as the slope at ``z = 0`` (eq. 7). Then, alternately, ``n``
    comes from the log-linear fit with the current ``A`` and ``A``,
    ``beta + gamma`` and ``gamma - beta`` from the least-squares solution of
    eq. (6) over the binned rising-branch slopes for that ``n`` (eqs. 9 and
    12 solved jointly, which removes the bias of reading ``A`` off a finite
    band around ``z = 0``).
    """
    rising, segment = _rising_samples(v)
    s_rise, z_rise = _secant_slopes(v[rising], z[rising], segment, window)
    positive, negative = z_rise > 0.0, z_rise < 0.0
    if np.count_nonzero(positive) < 3 or np.count_nonzero(negative) < 3:
        raise IdentificationError(
            'the hysteresis z = y - k_v v - y0 does not change sign on a rising branch')

    near = np.abs(z_rise) <= zero_band * np.max(np.abs(z_rise))
    if np.count_nonzero(near) < 4:
        near = np.argsort(np.abs(z_rise))[:4]
    a = float(np.polyfit(z_rise[near], s_rise[near], 1)[1])

    # Binned slopes on each side of zero, z signed again.
    above = _bin_by_z(z_rise[positive], s_rise[positive], bins)
    below = _bin_by_z(z_rise[negative], s_rise[negative], bins)
    z_bins = np.concatenate([above[0], -below[0]])
    s_bins = np.concatenate([above[1], below[1]])
    weights = np.sqrt(np.concatenate([above[2], below[2]]))
    for _ in range(iterations):
        n = _fit_exponent(above[0], a - above[1], above[2])
        a, sum_coefficient, difference_coefficient = _fit_slope_law(
            z_bins, s_bins, weights, n)
    # Eqs. (13)-(14).
    beta = 0.5 * (sum_coefficient - difference_coefficient)
    gamma = 0.5 * (sum_coefficient + difference_coefficient)
    return a, beta, gamma, n


def _paper_estimate(v, y, k_v, y0, window, bins, zero_band):
    """Return the paper's parameters and ``z0`` for a given linear part."""
    z = y - k_v * v - y0
    window = np.ptp(v) / 60.0 if window is None else float(window)
    a, beta, gamma, n = _hysteresis_estimate(v, z, window, bins, zero_band)
    return _make_params(k_v, a, beta, gamma, n, y0), float(z[0])


class _OutputFit:
    """
    Residuals and Jacobian of the scaled output fit over the fit windows.

    Unknowns ``x = [k_v/S, A/S, b/S, g/S, n, y0/Y, z0_1/Y, ...]``, one
    initial state per window, with ``S`` the data's slope scale, ``Y`` its
    displacement range, and ``b = beta Z^n``, ``g = gamma Z^n`` the shape
    coefficients as slopes at ``|z| = Z = Y/10``: this keeps the unknowns of
    order one and decouples ``n`` from ``beta`` and ``gamma``.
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
                simulate_hysteresis(path, params, z0=z0 * self.y_scale, max_dv=self.max_dv)
                for path, z0 in zip(self.paths, x[6:])]) / self.y_scale
        self._last = (x.copy(), z)
        return z

    def residuals(self, x):
        """Return the scaled output errors at the kept samples."""
        model = x[0] * self.slope_scale * self.v / self.y_scale + x[5] + self._z(x)
        r = model - self.data / self.y_scale
        # A diverging trial (a shape coefficient of the wrong sign) gives
        # huge or non-finite errors; bounded ones make the solver step back.
        return np.clip(np.nan_to_num(r, nan=1e3), -1e3, 1e3)

    def jacobian(self, x):
        """Return d(residuals)/dx: k_v and y0 exactly, the rest by differences."""
        jac = np.zeros((self.v.size, x.size))
        jac[:, 0] = self.slope_scale * self.v / self.y_scale
        jac[:, 5] = 1.0
        base = self._z(x)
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


_K_V_GRID = np.linspace(-0.5, 0.5, 21)
"""Relative changes of the line-fit ``k_v`` scanned for a single run."""


def _scan_k_v(v, y, k_line, fit, window, bins, zero_band):
    """
    Return the ``k_v`` near ``k_line`` whose analytical estimate fits best.

    The estimate for each trial ``k_v`` is made on the first fit window (to
    keep the scan cheap) and scored by its output error on the reduced
    path; a grid of +-50 % in 5 % steps is refined by a bounded scalar
    search around its best point.
    """
    if not k_line > 0.0:
        raise IdentificationError(
            f'the line through the loop has slope {k_line:.3g} m/V: the output does not '
            f'rise with the voltage')
    first = slice(fit.starts[0], fit.starts[1] if fit.starts.size > 1 else v.size)
    # Worse than any fit, whose errors are clipped, yet finite for the search.
    failed = 1e7 * fit.v.size
    failures = []

    def cost(k_v):
        y0 = _offset_for(v, y, k_v)
        try:
            params, _ = _paper_estimate(v[first], y[first], k_v, y0, window, bins, zero_band)
        except IdentificationError as error:
            failures.append(str(error))
            return failed
        return fit.cost(fit.to_x(params, y[fit.starts] - k_v * v[fit.starts] - y0))

    grid = k_line * (1.0 + _K_V_GRID)
    costs = np.array([cost(k_v) for k_v in grid])
    best = int(np.argmin(costs))
    if costs[best] >= failed:
        raise IdentificationError(
            f'no k_v within 50 % of the line fit gives a usable estimate: {failures[0]}')
    bounds = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    refined = minimize_scalar(cost, bounds=bounds, method='bounded',
                              options={'xatol': 1e-4 * abs(k_line)})
    return float(refined.x) if refined.fun < costs[best] else float(grid[best])


def identify_paper(v, y, *, offset_run=None, k_v=None, scan_k_v=True, window=None,
                   bins=20, zero_band=0.1, max_dv=DEFAULT_MAX_DV):
    """
    Identify the Bouc-Wen parameters with the paper's analytical method.

    ``k_v`` comes from the two-offset protocol of eqs. (3)-(5) when a second
    run ``v + q`` is given. A single run has only the least-squares straight
    line through the loop (the paper's Fig. 4 decomposition), whose slope is
    biased by the hysteresis' own mean slope ``cov(z, v) / var(v)``: for a
    stack-like loop it reads ``k_v`` about 20 % low, and the analysis below
    then fails or returns nonsense. So, unless ``scan_k_v`` is False, ``k_v``
    is scanned within +-50 % of the line's slope and the value whose
    analytical estimate best reproduces the measured output is kept.
    ``y0`` is the mean of ``y - k_v v`` over whole loops, weighted by voltage
    travel.

    With ``z = y - k_v v - y0``, dz/dv is estimated on the rising branches
    by secants over ``window`` volts and averaged in bins of ``z``; then

    * ``A`` (eq. 7) starts as the slope at ``z = 0``, the intercept of a
      line fit of dz/dv against ``z`` over ``|z| < zero_band max|z|``;
    * ``n`` (eqs. 8-10, corrected) is the slope of a weighted least-squares
      fit of ``ln|A - dz/dv|`` against ``ln z`` over ``z > 0``, with the
      sign of ``A - dz/dv`` taken from the data (no sign assumption);
    * ``A``, ``beta + gamma`` (from ``z > 0``, eq. 9) and ``gamma - beta``
      (from ``z < 0``, eq. 12) are then the least-squares solution of
      eq. (6) for that ``n``; ``n`` and these are updated alternately a few
      times, which removes the bias of reading ``A`` off a finite band;
    * ``beta`` and ``gamma`` follow from eqs. (13)-(14).

    On clean data this recovers the parameters to a fraction of a percent.
    It differentiates the measurement, so it degrades with sensor noise:
    averaging the secants in bins keeps it within a few percent at 20 nm
    RMS on a 28 um stroke (the printed point-by-point formulas collapse
    there), but at 100 nm some of its errors reach tens of percent.

    Parameters
    ----------
    v : array_like
        Voltage samples [V].
    y : array_like
        Measured displacement [m].
    offset_run : tuple of array_like, optional
        ``(v2, y2)``: the same drive shifted by a constant ``q`` and its
        measured displacement, started from the same state.
    k_v : float, optional
        A known ``k_v`` [m/V] instead of estimating it.
    scan_k_v : bool, optional
        For a single run, scan ``k_v`` (True) or keep the line's slope.
    window : float, optional
        Voltage step of the secant slopes [V]; defaults to 1/60 of the span.
    bins : int, optional
        Number of ``|z|`` bins on each side of zero.
    zero_band : float, optional
        Half-width of the band around ``z = 0`` for the first ``A``, as a
        fraction of ``max|z|``.
    max_dv : float, optional
        Integration sub-step [V].

    Returns
    -------
    IdentificationResult
        The estimate, ``z0`` from the decomposition at the first sample, and
        its output error over all samples.

    Raises
    ------
    IdentificationError
        If the record is too short, non-finite, constant, without reversal,
        or its hysteresis never changes sign on a rising branch.
    ValueError
        If both ``offset_run`` and ``k_v`` are given.

    """
    v, y = _check_record(v, y)
    if k_v is not None and offset_run is not None:
        raise ValueError('give either offset_run or k_v, not both')
    if k_v is None:
        k_v = _first_k_v(v, y, offset_run)
        if offset_run is None and scan_k_v:
            fit = _OutputFit(v, y, _fit_windows(v, DEFAULT_MAX_SWEEPS), DEFAULT_MAX_POINTS,
                             max_dv)
            k_v = _scan_k_v(v, y, k_v, fit, window, bins, zero_band)
    params, z0 = _paper_estimate(v, y, float(k_v), _offset_for(v, y, float(k_v)), window,
                                 bins, zero_band)
    return _result(v, y, params, z0, 'paper', max_dv)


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
    v : array_like
        Voltage samples [V].
    y : array_like
        Measured displacement [m].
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
    z_path = simulate_hysteresis(v[:fit.starts[-1] + 1], initial, z0=z0, max_dv=max_dv)
    x0 = fit.to_x(initial, z_path[fit.starts])
    lower = np.full(x0.size, -np.inf)
    upper = np.full(x0.size, np.inf)
    lower[0], lower[4], upper[4] = 1e-9, 0.05, 20.0
    x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)
    try:
        solution = least_squares(fit.residuals, x0, jac=fit.jacobian, bounds=(lower, upper),
                                 x_scale='jac', max_nfev=max_nfev)
    except (ValueError, np.linalg.LinAlgError) as error:
        raise IdentificationError(f'the nonlinear fit failed: {error}') from None
    if solution.status < 0 or not np.all(np.isfinite(solution.x)):
        raise IdentificationError(f'the nonlinear fit failed: {solution.message}')
    params, z_first = fit.from_x(solution.x)
    return _result(v, y, params, z_first, 'nls', max_dv)


def identify(v, y, method='nls', *, offset_run=None, max_dv=DEFAULT_MAX_DV, **nls_options):
    """
    Identify the parameters with both methods and choose one.

    The analytical estimate is computed first. With ``method='nls'`` the
    nonlinear fit is started from it and chosen unless it fails or fits the
    output worse; then the analytical estimate is chosen and the report
    says why.

    Parameters
    ----------
    v : array_like
        Voltage samples [V].
    y : array_like
        Measured displacement [m].
    method : {'nls', 'paper'}, optional
        Preferred method.
    offset_run : tuple of array_like, optional
        Second run for the paper's ``k_v`` protocol (see ``identify_paper``).
    max_dv : float, optional
        Integration sub-step [V].
    **nls_options
        Further keyword arguments of ``identify_nls``.

    Returns
    -------
    IdentificationReport
        Both results and the choice.

    Raises
    ------
    IdentificationError
        If the data cannot support the analytical estimate.
    ValueError
        If the method is unknown.

    """
    if method not in _METHODS:
        raise ValueError(f'method must be one of {", ".join(_METHODS)}, got {method!r}')
    paper = identify_paper(v, y, offset_run=offset_run, max_dv=max_dv)
    if method == 'paper':
        return IdentificationReport(paper=paper, nls=None, chosen='paper',
                                    reason='the paper method was requested')
    try:
        nls = identify_nls(v, y, paper.params, z0=paper.z0, max_dv=max_dv, **nls_options)
    except IdentificationError as error:
        return IdentificationReport(paper=paper, nls=None, chosen='paper',
                                    reason=f'{error}; falling back to the paper method')
    if not nls.rms_error_m <= paper.rms_error_m:
        return IdentificationReport(
            paper=paper, nls=nls, chosen='paper',
            reason=f'the nonlinear fit does not fit the whole record better than the paper '
                   f'estimate (RMS {nls.rms_error_m:.4g} m against {paper.rms_error_m:.4g} m)')
    return IdentificationReport(paper=paper, nls=nls, chosen='nls',
                                reason='the nonlinear fit has the smaller output error')
