"""
The verdict on an identification: accept it, offer its linear part, or refuse it.

Linear when a straight line fits as well (no hysteresis resolved); the
measures and the order of the reasons are in docs/identification_report.md.
"""

from dataclasses import dataclass
import math

from hvi_ros.core.bouc_wen import BoucWenParams, DEFAULT_MAX_DV
from hvi_ros.core.identification.delay import scan_delay
from hvi_ros.core.identification.excitation import rest_segments, turning_points
from hvi_ros.core.identification.identifiability import assess_identifiability
from hvi_ros.core.identification.line import fit_line, LineFit
from hvi_ros.core.identification.noise import noise_floor
from hvi_ros.core.identification.output_fit import N_BOUNDS
from hvi_ros.core.identification.units import check_units
import numpy as np

__all__ = [
    'ACCEPTED', 'LINEAR', 'LINEAR_RATIO', 'MAX_RMS_OF_SPAN', 'MIN_OVERLAP', 'MIN_REVERSALS',
    'MIN_SIGNAL_TO_NOISE', 'NOISE_WARNING', 'REFUSED', 'Verdict', 'data_refusals',
    'describe_excitation', 'judge', 'noise_reason',
]

ACCEPTED, LINEAR, REFUSED = 'accepted', 'linear', 'refused'
"""The three verdicts."""

MIN_OVERLAP = 0.5
"""Smallest fraction of the record in which both signals must exist."""

MIN_REVERSALS = 2
"""Fewest voltage reversals: less than that is not a whole loop."""

MIN_SIGNAL_TO_NOISE = 3.0
"""Smallest ratio of the displacement's RMS spread to its noise floor."""

MAX_RMS_OF_SPAN = 0.1
"""Largest fit RMS error as a fraction of the output span."""

LINEAR_RATIO = 1.05
"""A line whose RMS error is within this factor of the model's resolves all there is."""

NOISE_WARNING = 2.0
"""Fit RMS error above this many noise floors draws a warning."""

OVERLAP_WARNING = 0.95
"""Both signals over less of the record than this draws a warning."""


def _um(value):
    return f'{value * 1e6:.4g} um'


def describe_excitation(v, t=None, overlap=1.0):
    """
    Describe what a record's drive excites: span, reversals, overlap and rests.

    Parameters
    ----------
    v : array_like
        Voltage samples [V].
    t, overlap : optional
        Time of each sample [s], for the rests; fraction of the record both signals cover.

    Returns
    -------
    dict
        The ``excitation`` of the report (times None without ``t``).

    """
    v = np.asarray(v, dtype=float)
    rests = []
    for start, stop in rest_segments(v):
        begin = float(t[start]) if t is not None else None
        rests.append({
            'start_sample': start, 'samples': stop - start, 'voltage': float(v[start]),
            'start_s': begin,
            'duration_s': float(t[stop - 1] - t[start]) if t is not None else None,
        })
    return {'voltage_min': float(np.min(v)), 'voltage_max': float(np.max(v)),
            'reversals': int(turning_points(v).size), 'overlap_fraction': float(overlap),
            'rests': rests,
            'lead_in_s': rests[0]['duration_s'] if rests and rests[0]['start_sample'] == 0
            else (0.0 if t is not None else None)}


def _coverage_reasons(excitation):
    reasons = []
    if excitation['overlap_fraction'] < MIN_OVERLAP:
        reasons.append(
            f'the voltage and the displacement both exist over only '
            f'{excitation["overlap_fraction"]:.0%} of the record (at least '
            f'{MIN_OVERLAP:.0%} needed): record both topics over the whole run')
    if excitation['reversals'] < MIN_REVERSALS:
        reasons.append(f'the voltage reverses only {excitation["reversals"]} time(s): less '
                       f'than a whole loop ({MIN_REVERSALS} reversals at least)')
    return reasons


def noise_reason(y):
    """
    Return the reason to refuse a displacement that is mostly noise, if it is.

    Parameters
    ----------
    y : array_like
        Displacement [m] of the aligned record.

    Returns
    -------
    str or None
        The reason, or None if its spread exceeds ``MIN_SIGNAL_TO_NOISE`` noise floors.

    """
    spread = float(np.std(y))
    noise = noise_floor(y)
    if spread >= MIN_SIGNAL_TO_NOISE * noise:
        return None
    return (f'the displacement does not follow the voltage: its spread ({_um(spread)} RMS) '
            f'is within {MIN_SIGNAL_TO_NOISE:g} times its noise floor ({_um(noise)}), so it '
            f'is mostly noise: is it the right topic, and was the sensor on?')


def _unit_reasons(units):
    if units.plausible:
        return []
    text = ' and '.join(units.problems)
    hint = f': {units.likely}' if units.likely else ''
    return [f'{text}, almost certainly a unit mistake{hint}']


def data_refusals(v, y, overlap=1.0):
    """
    Return the reasons to refuse a record that need no model (units, coverage, noise).

    Parameters
    ----------
    v, y : array_like
        Voltage [V] and displacement [m] of the aligned record.
    overlap : float, optional
        Fraction of the record in which both signals exist.

    Returns
    -------
    list of str
        The reasons, most basic first; empty if none.

    """
    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    if v.size < 3 or not np.ptp(v) > 0.0:
        return []
    response = noise_reason(y)
    slope = fit_line(v, y).k_v
    units = check_units(np.ptp(y), slope if slope > 0.0 and not response else None)
    return (_unit_reasons(units) + _coverage_reasons(describe_excitation(v, None, overlap))
            + ([response] if response else []))


@dataclass(frozen=True)
class Verdict:
    """
    What an identification is worth, and the model it offers (fields as in the report).

    Parameters
    ----------
    status : str
        :data:`ACCEPTED`, :data:`LINEAR` or :data:`REFUSED`.
    reasons, warnings : tuple of str
        Why it was refused (for linear: why only the line), and what is doubtful.
    params, judged : BoucWenParams
        The model offered, and the hysteresis model the measures are of.
    z0, v_start : float
        The offered state at the first sample [m], and the voltage there [V].
    fit, monotonicity, excitation : dict
        The measures of the fit, the loop and the drive.
    identifiability, units, line, delay
        Identifiability, UnitCheck, LineFit, and DelayScan or None.

    """

    status: str
    reasons: tuple
    warnings: tuple
    params: BoucWenParams
    judged: BoucWenParams
    z0: float
    v_start: float
    fit: dict
    identifiability: object
    monotonicity: dict
    excitation: dict
    units: object
    line: LineFit
    delay: object = None

    @property
    def accepted(self):
        """Tell whether the offered model may be used (accepted or linear)."""
        return self.status != REFUSED

    def summary(self):
        """Return the verdict in one line, as ``hvi-identify`` prints it."""
        fit = self.fit
        if self.status == REFUSED:
            return 'refused: ' + '; '.join(self.reasons)
        if self.status == LINEAR:
            return (f'linear: {self.reasons[0]}; offered: k_v = {self.params.k_v * 1e6:.4g} '
                    f'um/V, y0 = {_um(self.params.y0)}, z = 0')
        delay = ''
        if self.delay is not None and self.delay.samples:
            delay = f'; with an input delay of {self.delay.samples} samples'
        return (f'accepted (fit RMS {_um(fit["rms_error_m"])} = {fit["rms_of_span"]:.2%} of '
                f'the {_um(fit["span_m"])} span, {fit["rms_over_noise"]:.2f} times the noise '
                f'floor; monotone over {self.monotonicity["voltage_min"]:.4g} to '
                f'{self.monotonicity["voltage_max"]:.4g} V; every parameter determined'
                f'{delay})')

    def to_dict(self):
        """Return the verdict as plain JSON-ready values (SI units)."""
        return {
            'status': self.status, 'accepted': self.accepted, 'summary': self.summary(),
            'reasons': list(self.reasons), 'warnings': list(self.warnings),
            'offered': {'params': self.params.to_dict(), 'z0': float(self.z0),
                        'v_start': float(self.v_start)},
            'fit': {name: float(value) for name, value in self.fit.items()},
            'identifiability': self.identifiability.to_dict(),
            'monotonicity': dict(self.monotonicity),
            'excitation': dict(self.excitation),
            'units': self.units.to_dict(),
            'line': self.line.to_dict(),
            'delay': None if self.delay is None else self.delay.to_dict(),
        }


def _identifiability_reasons(identifiability):
    reasons = []
    for name, bound in identifiability.at_bounds.items():
        side = 'lower' if name == 'k_v' or bound == min(N_BOUNDS) else 'upper'
        reasons.append(f'{name} sits on its {side} bound {bound:.3g}: the fit wants it '
                       f"beyond the model's range")
    undetermined = [name for name in identifiability.undetermined
                    if name not in identifiability.at_bounds]
    if undetermined:
        names = ', '.join(undetermined)
        verb = 'is' if len(undetermined) == 1 else 'are'
        reasons.append(f'{names} {verb} not determined by the data (95 % intervals too wide; '
                       f'Jacobian condition {identifiability.condition:.3g})')
    return reasons


def judge(v, y, report, *, t=None, overlap=1.0, excitation=None, max_dv=DEFAULT_MAX_DV):
    """
    Judge an identification and choose the model it offers.

    Parameters
    ----------
    v, y : array_like
        Voltage [V] and displacement [m] of the aligned record.
    report : IdentificationReport
        The identification of that record.
    t, overlap, excitation : optional
        As for :func:`describe_excitation`, or its result made before.
    max_dv : float, optional
        Integration sub-step [V].

    Returns
    -------
    Verdict
        Status, reasons, warnings, the offered model and every measure.

    """
    v = np.asarray(v, dtype=float)
    y = np.asarray(y, dtype=float)
    result = report.result
    span = float(np.ptp(y))
    if excitation is None:
        excitation = describe_excitation(v, t, overlap)
    overlap = excitation['overlap_fraction']
    response = noise_reason(y)
    delay = None
    if not response and result.rms_error_m > NOISE_WARNING * result.noise_floor_m:
        # The fit leaves more than noise: a delay may be what it lacks, and
        # if one pays, the refit on that pairing is what is judged.
        delay = scan_delay(v, y, result, max_dv)
        if delay.samples:
            v, y, result = v[:-delay.samples], y[delay.samples:], delay.refined
    params = result.params
    line = fit_line(v, y)
    # The gain of a fit to noise says nothing about units.
    units = check_units(span, None if response else params.k_v)
    identifiability = (result.identifiability
                       or assess_identifiability(v, y, params, result.z0, max_dv))
    fit = {'rms_error_m': result.rms_error_m, 'steady_rms_error_m': result.steady_rms_error_m,
           'span_m': span, 'rms_of_span': result.rms_error_m / span,
           'noise_floor_m': result.noise_floor_m,
           'rms_over_noise': result.rms_error_m / result.noise_floor_m
           if result.noise_floor_m > 0.0 else math.inf}
    monotonicity = {'monotone': result.monotone, 'min_slope': result.min_slope,
                    'voltage_min': excitation['voltage_min'],
                    'voltage_max': excitation['voltage_max']}

    reasons = _unit_reasons(units) + _coverage_reasons(excitation)
    is_linear = line.k_v > 0.0 and line.rms_error_m <= LINEAR_RATIO * result.rms_error_m
    if response:
        # A model of noise has no properties worth listing.
        reasons.append(response)
    elif fit['rms_of_span'] > MAX_RMS_OF_SPAN:
        reasons.append(f'the model misses the output by {fit["rms_of_span"]:.0%} of its span '
                       f'(fit RMS {_um(result.rms_error_m)} of {_um(span)})')
    elif not is_linear:
        if not result.monotone:
            reasons.append(
                f'the model is not monotone over the recorded {excitation["voltage_min"]:.4g} '
                f'to {excitation["voltage_max"]:.4g} V (its slope falls to '
                f'{result.min_slope * 1e6:.3g} um/V): it has no inverse, and the inverse '
                f'compensator refuses it')
        reasons += _identifiability_reasons(identifiability)

    offered, z0 = params, result.z0
    if reasons:
        status = REFUSED
    elif is_linear:
        status = LINEAR
        reasons = [f'no hysteresis is resolved: a straight line fits as well (RMS '
                   f'{_um(line.rms_error_m)} against {_um(result.rms_error_m)} for the '
                   f'hysteresis model)']
        offered = BoucWenParams(k_v=line.k_v, A=0.0, beta=0.0, gamma=0.0, n=1.0, y0=line.y0)
        z0 = 0.0
    else:
        status = ACCEPTED

    warnings = []
    if not response and fit['rms_over_noise'] > NOISE_WARNING:
        warnings.append(f'the fit error is {fit["rms_over_noise"]:.3g} times the noise floor: '
                        f'the record holds something the model lacks (dynamics, creep, a '
                        f'delay)')
    if MIN_OVERLAP <= overlap < OVERLAP_WARNING:
        warnings.append(f'the voltage and the displacement both exist over {overlap:.0%} of '
                        f'the record only')
    return Verdict(status=status, reasons=tuple(reasons), warnings=tuple(warnings),
                   params=offered, judged=params, z0=float(z0), v_start=float(v[0]), fit=fit,
                   identifiability=identifiability, monotonicity=monotonicity,
                   excitation=excitation, units=units, line=line, delay=delay)
