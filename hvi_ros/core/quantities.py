"""
Documented fields of the parameter records: meaning, unit and bounds in one place.

The ROS layer declares the same text and range for the node parameter that
sets a field, so a node's check and the core's cannot drift apart.
"""

from dataclasses import field, fields
import math

__all__ = ['check_quantities', 'quantities', 'quantity']


def quantity(default, description, low=None, above=False, finite=True):
    """
    Return a dataclass field with its description and bounds.

    Parameters
    ----------
    default : float or int
        Default value; an int makes the field an integer.
    description : str
        What it is, the unit in brackets: ``'Sample period [s]'``.
    low : float or int, optional
        Lower bound, None for none.
    above : bool, optional
        True if the value must lie strictly above ``low``.
    finite : bool, optional
        False if a float may be infinite (never NaN).

    Returns
    -------
    dataclasses.Field
        The field, its bounds in ``metadata``.

    """
    return field(default=default, metadata={
        'description': description, 'low': low, 'above': above, 'finite': finite})


def quantities(record_type):
    """
    Return the fields of a record that :func:`quantity` made.

    Parameters
    ----------
    record_type : type
        A dataclass.

    Returns
    -------
    tuple of dataclasses.Field
        In declaration order.

    """
    return tuple(item for item in fields(record_type) if 'description' in item.metadata)


def _bound_text(meta):
    return f'{">" if meta["above"] else ">="} {meta["low"]:g}'


def check_quantities(record):
    """
    Check a record's documented fields; ``ValueError`` names the first of wrong kind or bounds.

    Parameters
    ----------
    record : object
        A dataclass instance, as in its ``__post_init__``.

    """
    for item in quantities(type(record)):
        value, meta = getattr(record, item.name), item.metadata
        if isinstance(item.default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f'{item.name} must be an integer, got {value!r}')
        elif (isinstance(value, bool) or not isinstance(value, (int, float))
              or math.isnan(value) or (meta['finite'] and math.isinf(value))):
            kind = 'a finite number' if meta['finite'] else 'a number'
            raise ValueError(f'{item.name} must be {kind}, got {value!r}')
        low = meta['low']
        if low is not None and (value <= low if meta['above'] else value < low):
            raise ValueError(f'{item.name} must be {_bound_text(meta)}, got {value!r}')
