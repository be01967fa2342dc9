"""
The paper's analytical identification, eqs. (3)-(14), with the errata.

It differentiates the measured loop, so it degrades with sensor noise (README, Methods).
"""

from hvi_ros.core.bouc_wen import DEFAULT_MAX_DV
from hvi_ros.core.identification.excitation import (
    _check_record, _fit_windows, _rising_samples, _settled_loops, _steps,
)
from hvi_ros.core.identification.line import fit_line
from hvi_ros.core.identification.output_fit import (
    _OutputFit, DEFAULT_MAX_POINTS, DEFAULT_MAX_SWEEPS,
)
from hvi_ros.core.identification.results import _make_params, IdentificationError
from hvi_ros.core.identification.scoring import score
import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ['identify_paper']


def _secant_slopes(v, z, segment, window):
    """Return secant slopes dz/dv over about ``window`` volts on each segment, and their ``z``."""
    # Offsetting each segment keeps a pair from reaching into another one.
    spacing = 2.0 * (np.ptp(v) + window) + 1.0
    u = segment * spacing
    u += v
    partner = np.searchsorted(u, u + window, side='left')
    # Each array is let go once used: a long record holds few at a time.
    del u
    i = np.flatnonzero(partner < v.size)
    j = partner[i]
    del partner
    same = segment[j] == segment[i]
    i, j = i[same], j[same]
    del same
    slopes = z[j]
    slopes -= z[i]
    steps = v[j]
    steps -= v[i]
    slopes /= steps
    del steps
    middle = z[i]
    middle += z[j]
    middle *= 0.5
    return slopes, middle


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


def _hysteresis_estimate(s_rise, z_rise, bins, zero_band, iterations=4):
    """
    Return ``(A, beta, gamma, n)`` from rising-branch slopes ``s`` at ``z``, eqs. (6)-(14).

    ``n`` (log-linear fit) and ``A``, ``beta + gamma``, ``gamma - beta`` (eq. 6
    by least squares) are updated alternately, from ``A`` at ``z = 0``.
    """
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
    z = v * -k_v
    z += y
    z -= y0
    z_first = float(z[0])
    rising, segment = _rising_samples(v)
    v_rise, z_rise = v[rising], z[rising]
    # Only the rising branches' slopes count from here: a long record holds less.
    del z, rising
    window = np.ptp(v) / 60.0 if window is None else float(window)
    slopes, z_mid = _secant_slopes(v_rise, z_rise, segment, window)
    del v_rise, z_rise, segment
    a, beta, gamma, n = _hysteresis_estimate(slopes, z_mid, bins, zero_band)
    return _make_params(k_v, a, beta, gamma, n, y0), z_first


def _first_k_v(v, y, offset_run, loops):
    """Return ``k_v`` by eqs. (3)-(5) with an offset run, else the LS line's slope."""
    if offset_run is None:
        return fit_line(v[loops], y[loops]).k_v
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


def _offset_for(v, y, k_v, loops):
    """
    Return ``y0``: the mean of ``y - k_v v`` over the settled loops, weighted by voltage travel.

    A loop is point symmetric, so ``z`` averages to zero over it in voltage.
    """
    v, y = v[loops], y[loops]
    steps = _steps(v)
    linear_part = v * -k_v
    linear_part += y
    weighted = np.dot(steps, linear_part[:-1]) + np.dot(steps, linear_part[1:])
    return float(weighted / (2.0 * np.sum(steps)))


_K_V_GRID = np.linspace(-0.5, 0.5, 21)
"""Relative changes of the line-fit ``k_v`` scanned for a single run."""


def _scan_k_v(v, y, k_line, fit, loops, window, bins, zero_band):
    """
    Return the ``k_v`` near ``k_line`` whose analytical estimate fits the output best.

    A +-50 % grid on the first fit window, refined by a bounded scalar search.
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
        y0 = _offset_for(v, y, k_v, loops)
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

    ``k_v`` from the two-offset protocol if ``offset_run`` is given, else from
    the loop's line refined by a scan; dz/dv from secants binned in ``z``;
    ``A``, ``n`` (log fit, no sign assumed) and ``beta``, ``gamma`` from
    eqs. (6)-(14), ``n`` and the rest updated alternately.

    Parameters
    ----------
    v, y : array_like
        Voltage [V] and measured displacement [m].
    offset_run : tuple of array_like, optional
        ``(v2, y2)``: the same drive shifted by a constant, from the same state.
    k_v : float, optional
        A known ``k_v`` [m/V] instead of estimating it.
    scan_k_v : bool, optional
        For a single run, scan ``k_v`` (True) or keep the line's slope.
    window : float, optional
        Voltage step of the secant slopes [V]; defaults to 1/60 of the span.
    bins : int, optional
        Number of ``|z|`` bins on each side of zero.
    zero_band : float, optional
        Half-width of the band around ``z = 0`` for the first ``A``, of ``max|z|``.
    max_dv : float, optional
        Integration sub-step [V].

    Returns
    -------
    IdentificationResult
        The estimate, its ``z0`` at the first sample and its output errors.

    """
    v, y = _check_record(v, y)
    if k_v is not None and offset_run is not None:
        raise ValueError('give either offset_run or k_v, not both')
    loops = _settled_loops(v)
    if k_v is None:
        k_v = _first_k_v(v, y, offset_run, loops)
        if offset_run is None and scan_k_v:
            fit = _OutputFit(v, y, _fit_windows(v, DEFAULT_MAX_SWEEPS), DEFAULT_MAX_POINTS,
                             max_dv)
            k_v = _scan_k_v(v, y, k_v, fit, loops, window, bins, zero_band)
    params, z0 = _paper_estimate(v, y, float(k_v), _offset_for(v, y, float(k_v), loops),
                                 window, bins, zero_band)
    return score(v, y, params, z0, 'paper', max_dv)
