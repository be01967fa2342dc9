"""Pairing of displacement samples with the voltage that produced them."""

from hvi_ros.core.identification.results import IdentificationError
import numpy as np

__all__ = ['align_sequence', 'align_zero_order_hold']

_BLOCK = 1 << 16


def align_sequence(t_displacement, voltage, displacement, lag=1):
    """
    Pair samples by their order: voltage ``k`` with displacement ``k + lag``.

    For records of a lockstep simulation, in which every sample has exactly
    one message on each topic and the displacement measured after the
    voltage of sample ``k`` is the ``k + lag``-th. Pairs with a non-finite
    member are dropped.

    Parameters
    ----------
    t_displacement : array_like
        Displacement time stamps (any unit).
    voltage : array_like
        Voltage samples in order [V].
    displacement : array_like
        Displacement samples in order [m].
    lag : int, optional
        Samples by which the displacement follows its voltage, >= 0.

    Returns
    -------
    t : numpy.ndarray
        Time stamps of the kept displacement samples.
    v : numpy.ndarray
        Voltage of each pair [V].
    y : numpy.ndarray
        Displacement of each pair [m].

    Raises
    ------
    IdentificationError
        If no pair can be formed or the lengths of stamps and samples differ.

    """
    t_displacement = np.asarray(t_displacement)
    voltage = np.asarray(voltage, dtype=float)
    displacement = np.asarray(displacement, dtype=float)
    if t_displacement.shape != displacement.shape:
        raise IdentificationError('time stamps and samples must have the same length')
    count = min(voltage.size, displacement.size - lag)
    if lag < 0 or count <= 0:
        raise IdentificationError(f'no voltage sample has a displacement {lag} samples later')
    t, v, y = t_displacement[lag:lag + count], voltage[:count], displacement[lag:lag + count]
    keep = np.isfinite(v) & np.isfinite(y)
    return t[keep], v[keep], y[keep]


def align_zero_order_hold(t_voltage, voltage, t_displacement, displacement):
    """
    Pair each displacement sample with the voltage held when it was taken.

    The drive is piecewise constant (the amplifier holds each commanded
    voltage until the next one), and a displacement measured at time ``t``
    is the response to the voltage applied before it. So each displacement
    sample is paired with the latest voltage stamped strictly before it; a
    voltage stamped at the same instant or later has not acted yet (in a
    bag stamped with simulated time, the voltage computed from a measurement
    carries that measurement's stamp). Displacement samples with no earlier
    voltage have no cause in the record and are dropped.

    Parameters
    ----------
    t_voltage : array_like
        Voltage time stamps (any unit, e.g. ns), sorted or not.
    voltage : array_like
        Voltage samples [V].
    t_displacement : array_like
        Displacement time stamps, same unit.
    displacement : array_like
        Displacement samples [m].

    Returns
    -------
    t : numpy.ndarray
        Time stamps of the kept displacement samples.
    v : numpy.ndarray
        Voltage held at each of them [V].
    y : numpy.ndarray
        The kept displacement samples [m].

    Raises
    ------
    IdentificationError
        If the arrays' lengths disagree or no displacement sample follows a
        voltage.

    """
    t_voltage = np.asarray(t_voltage)
    voltage = np.asarray(voltage, dtype=float)
    t_displacement = np.asarray(t_displacement)
    displacement = np.asarray(displacement, dtype=float)
    if t_voltage.shape != voltage.shape or t_displacement.shape != displacement.shape:
        raise IdentificationError('time stamps and samples must have the same length')
    if voltage.size == 0:
        raise IdentificationError('no voltage samples')
    if np.any(t_voltage[1:] < t_voltage[:-1]):
        order = np.argsort(t_voltage, kind='stable')
        t_voltage, voltage = t_voltage[order], voltage[order]
    if not np.any(t_displacement[1:] < t_displacement[:-1]):
        # Sorted stamps: those up to the first voltage lead, and the rest
        # are looked up a block at a time, without a full-size index array.
        first = int(np.searchsorted(t_displacement, t_voltage[0], side='right'))
        if first == t_displacement.size:
            raise IdentificationError('no displacement sample after the first voltage')
        held = np.empty(t_displacement.size - first)
        for start in range(first, t_displacement.size, _BLOCK):
            stamps = t_displacement[start:start + _BLOCK]
            held[start - first:start - first + stamps.size] = voltage[
                np.searchsorted(t_voltage, stamps, side='left') - 1]
        return t_displacement[first:], held, displacement[first:]
    held = np.searchsorted(t_voltage, t_displacement, side='left') - 1
    keep = held >= 0
    if not np.any(keep):
        raise IdentificationError('no displacement sample after the first voltage')
    return t_displacement[keep], voltage[held[keep]], displacement[keep]
