"""
What the parameter records and the stepped objects of the core share.

A record's ``coeffs()`` packs it into the float64 array a kernel reads.
"""

from dataclasses import replace
import math

import numpy as np

__all__ = ['ParamsRecord', 'Stepper', 'require_finite', 'require_type', 'state_value']


def require_finite(record, names):
    """
    Check that fields of a record are finite numbers, else raise ``ValueError`` naming one.

    Parameters
    ----------
    record : object
        The record, e.g. a dataclass in its ``__post_init__``.
    names : iterable of str
        Names of the fields to check.

    """
    for name in names:
        value = getattr(record, name)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f'{name} must be a finite number, got {value!r}')


def require_type(params, kind):
    """
    Return ``params`` if it is a ``kind``, else raise ``ValueError``.

    Parameters
    ----------
    params : object
        The object given.
    kind : type
        The class it must be.

    Returns
    -------
    object
        ``params``.

    """
    if not isinstance(params, kind):
        raise ValueError(f'params must be {kind.__name__}, got {type(params).__name__}')
    return params


def state_value(index, doc, kind=float):
    """
    Return a read-only property giving one entry of a stepped object's state.

    Parameters
    ----------
    index : int
        Index in ``self.state``.
    doc : str
        Docstring of the property, with the unit.
    kind : type, optional
        ``float``, or ``bool`` for a 0.0/1.0 flag.

    Returns
    -------
    property
        ``kind(self.state[index])``.

    """
    return property(lambda self: kind(self.state[index]), doc=doc)


class ParamsRecord:
    """Base of the frozen parameter dataclasses: checked copies."""

    def replace(self, **changes):
        """Return a copy with the parameters ``**changes`` changed, checked."""
        return replace(self, **changes)


class Stepper:
    """
    Base of the objects that step a kernel: parameters, coefficients, state.

    A subclass names its record in ``params_type``, its state's length in
    ``state_size``, and defines ``reset()``, which the constructor calls.
    """

    params_type = ParamsRecord
    state_size = 0

    def __init__(self, params):
        """
        Take a parameter record, its coefficients and a reset state.

        Parameters
        ----------
        params : ParamsRecord
            An instance of ``params_type``, else ``ValueError``.

        """
        self.params = require_type(params, self.params_type)
        self.coeffs = params.coeffs()
        self.state = np.zeros(self.state_size)
        self.reset()

    def carry_state_from(self, old):
        """Continue from the state of ``old``, of the same class and other parameters."""
        require_type(old, type(self))
        self.state[:] = old.state
