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

:func:`identify` (:mod:`.selection`) runs both and chooses.
:func:`align_zero_order_hold` and :func:`align_sequence` (:mod:`.alignment`)
pair displacement samples with the voltage that produced them;
:mod:`.excitation` finds what a record excites; :mod:`.results` holds the
result types.
"""

from hvi_ros.core.identification.alignment import align_sequence, align_zero_order_hold
from hvi_ros.core.identification.excitation import reduce_path, turning_points
from hvi_ros.core.identification.nls import identify_nls
from hvi_ros.core.identification.output_fit import DEFAULT_MAX_POINTS, DEFAULT_MAX_SWEEPS
from hvi_ros.core.identification.paper_method import identify_paper
from hvi_ros.core.identification.results import (
    IdentificationError, IdentificationReport, IdentificationResult, MIN_SAMPLES,
)
from hvi_ros.core.identification.selection import identify

__all__ = [
    'DEFAULT_MAX_POINTS', 'DEFAULT_MAX_SWEEPS', 'IdentificationError',
    'IdentificationReport', 'IdentificationResult', 'MIN_SAMPLES', 'align_sequence',
    'align_zero_order_hold', 'identify', 'identify_nls', 'identify_paper', 'reduce_path',
    'turning_points',
]
