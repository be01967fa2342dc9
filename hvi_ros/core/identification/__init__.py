"""
Identification of the Bouc-Wen parameters from a voltage/displacement record.

Two methods:

* :func:`identify_paper` (:mod:`.paper_method`): the paper's analytical
  method, eqs. (3)-(14) with the errata (``n`` by a least-squares fit of
  ``ln|A - dz/dv|`` against ``ln|z|``, no sign assumption on
  ``beta + gamma``). It differentiates the measured loop, so it degrades with
  sensor noise.
* :func:`identify_nls` (:mod:`.nls`): nonlinear least squares of the whole
  simulated output (:mod:`.output_fit`) over ``(k_v, A, beta, gamma, n, y0)``
  and the unknown initial hysteretic state, started from the analytical
  estimate. This is the robust method.

:func:`identify` (:mod:`.selection`) runs both and chooses, and
:func:`judge` (:mod:`.verdict`) says what the chosen result is worth:
accepted, linear (only ``k_v`` and ``y0`` resolved) or refused, with the
reasons; it draws on :mod:`.identifiability` (confidence intervals, bounds,
correlations), :mod:`.noise` (the noise floor of a record) and :mod:`.units`
(unit sanity).
:func:`align_zero_order_hold` and :func:`align_sequence` (:mod:`.alignment`)
pair displacement samples with the voltage that produced them;
:mod:`.excitation` finds what a record excites (reversals, rests);
:mod:`.scoring` scores a parameter set against a record; :mod:`.delay`
scans an input delay the model lacks; :mod:`.results` holds the result
types.
"""

from hvi_ros.core.identification.alignment import align_sequence, align_zero_order_hold
from hvi_ros.core.identification.delay import DelayScan, scan_delay
from hvi_ros.core.identification.excitation import reduce_path, rest_segments, turning_points
from hvi_ros.core.identification.identifiability import assess_identifiability, Identifiability
from hvi_ros.core.identification.line import fit_line, LineFit
from hvi_ros.core.identification.nls import identify_nls
from hvi_ros.core.identification.noise import noise_floor
from hvi_ros.core.identification.output_fit import DEFAULT_MAX_POINTS, DEFAULT_MAX_SWEEPS
from hvi_ros.core.identification.paper_method import identify_paper
from hvi_ros.core.identification.results import (
    IdentificationError, IdentificationReport, IdentificationResult, MIN_SAMPLES,
)
from hvi_ros.core.identification.selection import identify
from hvi_ros.core.identification.units import check_units, UnitCheck
from hvi_ros.core.identification.verdict import (
    ACCEPTED, data_refusals, describe_excitation, judge, LINEAR, noise_reason, REFUSED, Verdict,
)

__all__ = [
    'ACCEPTED', 'DEFAULT_MAX_POINTS', 'DEFAULT_MAX_SWEEPS', 'DelayScan', 'IdentificationError',
    'IdentificationReport', 'IdentificationResult', 'Identifiability', 'LINEAR', 'LineFit',
    'MIN_SAMPLES', 'REFUSED', 'UnitCheck', 'Verdict', 'align_sequence',
    'align_zero_order_hold', 'assess_identifiability', 'check_units', 'data_refusals',
    'describe_excitation',
    'fit_line', 'identify', 'identify_nls', 'identify_paper', 'judge', 'noise_floor',
    'noise_reason',
    'reduce_path', 'rest_segments', 'scan_delay', 'turning_points',
]
