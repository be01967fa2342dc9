"""Pairing of displacement samples with the voltage that produced them."""

from hvi_ros.core.identification.results import IdentificationError
import numpy as np

__all__ = ['align_sequence', 'align_zero_order_hold']

_BLOCK = 1 << 16


def align_sequence(t_displacement, voltage, displacement, lag=1):
    """
    Pair samples by order, voltage ``k`` with displacement ``k + lag`` (lockstep records).

    Parameters
    ----------
    t_displacement, voltage, displacement : array_like
        Displacement stamps (any unit), voltage [V] and displacement [m] in order.
    lag : int, optional
        Samples by which the displacement follows its voltage.

    Returns
    -------
    t, v, y : numpy.ndarray
        Stamps, voltage and displacement of the finite pairs.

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
    Pair each displacement sample with the latest voltage stamped strictly before it.

    Parameters
    ----------
    t_voltage, voltage : array_like
        Voltage stamps (any unit, sorted or not) and samples [V].
    t_displacement, displacement : array_like
        Displacement stamps (same unit) and samples [m].

    Returns
    -------
    t, v, y : numpy.ndarray
        Kept displacement stamps, the voltage held at each, the samples.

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
