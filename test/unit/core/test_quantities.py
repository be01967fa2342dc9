"""Documented record fields: the check of their kind and bounds."""

from dataclasses import dataclass
import math

from hvi_ros.core.quantities import check_quantities, quantities, quantity
import pytest


@dataclass(frozen=True)
class _Record:
    rate_hz: float = quantity(10.0, 'A rate [Hz]', low=0.0, above=True)
    gain: float = quantity(0.5, 'A gain [-]', low=0.0)
    cutoff_hz: float = quantity(math.inf, 'A cut-off; .inf = none [Hz]', low=0.0, above=True,
                                finite=False)
    offset_m: float = quantity(0.0, 'An offset [m]')
    count: int = quantity(3, 'A count [-]', low=1)
    plain: float = 1.0

    def __post_init__(self):
        check_quantities(self)


def test_only_documented_fields_are_quantities_in_their_order():
    assert [item.name for item in quantities(_Record)] == [
        'rate_hz', 'gain', 'cutoff_hz', 'offset_m', 'count']
    assert quantities(_Record)[0].metadata['description'] == 'A rate [Hz]'


def test_values_on_the_inclusive_bound_and_infinite_where_allowed_are_accepted():
    record = _Record(gain=0.0, cutoff_hz=math.inf, offset_m=-1e-3, count=1, plain=math.nan)
    assert record.gain == 0.0 and record.count == 1


@pytest.mark.parametrize('changes, words', [
    ({'rate_hz': 0.0}, 'rate_hz must be > 0, got 0.0'),
    ({'gain': -1e-12}, 'gain must be >= 0, got -1e-12'),
    ({'gain': math.nan}, 'gain must be a finite number'),
    ({'offset_m': math.inf}, 'offset_m must be a finite number'),
    ({'offset_m': True}, 'offset_m must be a finite number'),
    ({'offset_m': '1'}, 'offset_m must be a finite number'),
    ({'cutoff_hz': math.nan}, 'cutoff_hz must be a number, got nan'),
    ({'cutoff_hz': 0.0}, 'cutoff_hz must be > 0'),
    ({'count': 2.0}, 'count must be an integer'),
    ({'count': True}, 'count must be an integer'),
    ({'count': 0}, 'count must be >= 1, got 0'),
])
def test_values_outside_their_kind_or_bounds_are_refused_by_name(changes, words):
    with pytest.raises(ValueError, match=words.replace('(', r'\(').replace('+', r'\+')):
        _Record(**changes)
