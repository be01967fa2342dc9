"""
Unit sanity of a record: is it in metres and volts, and if not, in what.

The limits and the choice of the likely unit are in docs/identification_report.md.
"""

from dataclasses import dataclass
import itertools
import math

__all__ = ['DISPLACEMENT_SPAN_LIMIT_M', 'K_V_RANGE', 'UnitCheck', 'check_units']

DISPLACEMENT_SPAN_LIMIT_M = 1e-3
"""Largest plausible displacement span of a piezo stack [m]."""

K_V_RANGE = (1e-10, 1e-5)
"""Plausible range of ``k_v`` [m/V]."""

_TYPICAL_K_V = 1e-7
_TYPICAL_SPAN_M = 1e-5
# Factor to metres (or volts) of each way the values may have been recorded.
_DISPLACEMENT_UNITS = (
    (1.0, None), (1e-6, 'micrometres'), (1e-9, 'nanometres'), (1e-3, 'millimetres'),
    (1e6, '1e6 times too small, as if converted from micrometres twice'),
)
_VOLTAGE_UNITS = ((1.0, None), (1e3, 'kilovolts'), (1e-3, 'millivolts'))


@dataclass(frozen=True)
class UnitCheck:
    """
    Whether a record's displacement and voltage look like metres and volts.

    Parameters
    ----------
    displacement_span_m, k_v : float
        Span read as metres [m]; the gain checked with [m/V], NaN if none.
    problems : tuple of str
        What is implausible, one sentence each.
    likely : str
        The likely units, or empty.

    """

    displacement_span_m: float
    k_v: float
    problems: tuple
    likely: str

    @property
    def plausible(self):
        """Tell whether the record looks like metres and volts."""
        return not self.problems

    def to_dict(self):
        """Return the check as plain JSON-ready values."""
        return {'plausible': self.plausible,
                'displacement_span_m': float(self.displacement_span_m),
                'k_v': float(self.k_v) if math.isfinite(self.k_v) else None,
                'problems': list(self.problems),
                'likely': self.likely}


def _in_range(span, k_v):
    return span <= DISPLACEMENT_SPAN_LIMIT_M and K_V_RANGE[0] <= k_v <= K_V_RANGE[1]


def _likely(span, k_v):
    """Return the description of the unit change that makes the record plausible."""
    candidates = []
    pairs = itertools.product(_DISPLACEMENT_UNITS, _VOLTAGE_UNITS)
    for (to_m, y_unit), (to_v, v_unit) in pairs:
        changes = (y_unit is not None) + (v_unit is not None)
        gain = k_v * to_m / to_v
        if changes and _in_range(span * to_m, gain):
            distance = (abs(math.log10(gain / _TYPICAL_K_V))
                        + abs(math.log10(span * to_m / _TYPICAL_SPAN_M)))
            candidates.append((changes, distance, y_unit, v_unit, gain))
    if not candidates:
        return ''
    _, _, y_unit, v_unit, gain = min(candidates, key=lambda candidate: candidate[:2])
    parts = [f'the displacement looks {"like " if not y_unit[0].isdigit() else ""}{y_unit}'
             if y_unit else '', f'the voltage looks like {v_unit}' if v_unit else '']
    return ' and '.join(part for part in parts if part) + (
        f' (k_v would be {gain * 1e6:.3g} um/V)')


def check_units(displacement_span, k_v):
    """
    Check that a record's displacement span and gain are plausible in SI units.

    Parameters
    ----------
    displacement_span : float
        Span of the displacement as recorded (meant as metres).
    k_v : float or None
        Identified gain (meant as m/V); None checks the span alone.

    Returns
    -------
    UnitCheck
        The problems found and the likely units.

    """
    span = float(displacement_span)
    gain = math.nan if k_v is None else float(k_v)
    problems = []
    if span > DISPLACEMENT_SPAN_LIMIT_M:
        problems.append(f'the displacement spans {span:.3g} m, above '
                        f'{DISPLACEMENT_SPAN_LIMIT_M * 1e3:g} mm')
    if k_v is not None and not K_V_RANGE[0] <= gain <= K_V_RANGE[1]:
        problems.append(f'k_v = {gain:.3g} m/V is outside {K_V_RANGE[0]:g} to '
                        f'{K_V_RANGE[1]:g} m/V')
    likely = _likely(span, gain if k_v is not None else _TYPICAL_K_V) if problems else ''
    return UnitCheck(displacement_span_m=span, k_v=gain, problems=tuple(problems),
                     likely=likely)
