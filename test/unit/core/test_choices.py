"""Tests of the check of a value against its fixed choices."""

from hvi_ros.core.choices import require_choice
import pytest


def test_a_choice_is_returned_as_given():
    assert require_choice('mode', 'pi', ('pi', 'hybrid')) == 'pi'


@pytest.mark.parametrize('value', ['PI', '', None, 3])
def test_anything_else_is_refused_with_the_choices_and_the_value(value):
    with pytest.raises(ValueError) as error:
        require_choice('mode', value, ('pi', 'hybrid'))
    assert str(error.value) == f'mode must be one of pi, hybrid, got {value!r}'
