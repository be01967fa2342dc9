"""
Identification of the Bouc-Wen parameters from a voltage/displacement record.

:func:`identify` runs the paper's method and the output fit and chooses;
:func:`judge` says what the choice is worth (docs/identification_report.md).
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
