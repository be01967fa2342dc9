"""
Capacitive displacement sensor: bandwidth, offset, noise, range, resolution.

One sample, in this order: a first-order low-pass of the true displacement
(discretized exactly for the displacement held over the sample period that
ends at this sample, so a wide bandwidth adds no delay), plus the
offset, plus white noise of the given RMS, clamped to the measuring range,
rounded to the nearest multiple of the resolution.

The default range, -25 um to 75 um, is the 100 um span of a capacitive
probe of 0.1 mm measuring range with its zero placed so that the stack's
0-30 um stroke and some negative travel fit.

Noise is not drawn in the kernel: :class:`CapacitiveSensor` draws one
standard normal value per sample from ``numpy.random.default_rng(seed)``,
and an offline loop passes ``default_rng(seed).standard_normal(N)``, which
is the same sequence.
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.quantities import check_quantities, quantity
from hvi_ros.core.stepper import state_value, Stepper
import numpy as np

__all__ = ['CapacitiveSensor', 'SensorParams', 'sensor_step']

_NOISE_RMS, _OFFSET, _DECAY, _RANGE_MIN, _RANGE_MAX, _RESOLUTION = range(6)


@dataclass(frozen=True)
class SensorParams:
    """
    Parameters of the capacitive sensor, SI units.

    Parameters
    ----------
    noise_rms_m : float, optional
        RMS of the white measurement noise [m], >= 0.
    resolution_m : float, optional
        Quantization step [m], >= 0; 0 means no quantization.
    bandwidth_hz : float, optional
        Cut-off frequency of the first-order low-pass [Hz], > 0; ``inf``
        means no filtering.
    offset_m : float, optional
        Constant offset added to the measurement [m].
    range_min_m, range_max_m : float, optional
        Measuring range [m], ``range_min_m < range_max_m``.
    seed : int, optional
        Seed of the noise generator, >= 0.
    dt : float, optional
        Sample period [s], > 0.

    """

    noise_rms_m: float = quantity(5e-9, 'RMS of the white measurement noise [m]', low=0.0)
    resolution_m: float = quantity(1e-9, 'Quantization step; 0 = none [m]', low=0.0)
    bandwidth_hz: float = quantity(
        20000.0, 'Cut-off frequency of the first-order low-pass; .inf = no filter [Hz]',
        low=0.0, above=True, finite=False)
    offset_m: float = quantity(0.0, 'Constant offset of the reading [m]')
    range_min_m: float = quantity(-25e-6, 'Lower end of the measuring range, < range_max_m [m]')
    range_max_m: float = quantity(75e-6, 'Upper end of the measuring range, > range_min_m [m]')
    seed: int = quantity(0, 'Seed of the noise generator [-]', low=0)
    dt: float = quantity(1e-4, 'Sample period [s]', low=0.0, above=True)

    def __post_init__(self):
        """Check the values; raise ``ValueError`` with the reason."""
        check_quantities(self)
        if not self.range_min_m < self.range_max_m:
            raise ValueError('need range_min_m < range_max_m, got '
                             f'{self.range_min_m!r} and {self.range_max_m!r}')

    def coeffs(self):
        """
        Return the noise, offset, low-pass, range and resolution of the kernel.

        Returns
        -------
        numpy.ndarray
            ``[noise_rms, offset, decay, range_min, range_max, resolution]``
            as float64, with ``decay = exp(-2 pi bandwidth dt)`` the pole of
            the discretized low-pass.

        """
        decay = math.exp(-2.0 * math.pi * self.bandwidth_hz * self.dt)
        return np.array([self.noise_rms_m, self.offset_m, decay, self.range_min_m,
                         self.range_max_m, self.resolution_m], dtype=float)


@njit
def sensor_step(state, coeffs, y_true, noise):
    """
    Measure one sample of the displacement.

    Parameters
    ----------
    state : numpy.ndarray
        ``[y_filtered, output, saturated]``: low-pass state [m], last
        measurement [m] and 1.0 if it was clamped to the range, else 0.0;
        updated in place.
    coeffs : numpy.ndarray
        See :meth:`SensorParams.coeffs`.
    y_true : float
        True displacement [m]; a non-finite value holds the state and
        returns the last measurement.
    noise : float
        Standard normal draw for this sample.

    Returns
    -------
    float
        Measured displacement [m].

    """
    if not math.isfinite(y_true):
        return state[1]
    decay = coeffs[_DECAY]
    state[0] = decay * state[0] + (1.0 - decay) * y_true
    y = state[0] + coeffs[_OFFSET] + coeffs[_NOISE_RMS] * noise
    low, high = coeffs[_RANGE_MIN], coeffs[_RANGE_MAX]
    state[2] = 1.0 if (y < low or y > high) else 0.0
    y = min(max(y, low), high)
    resolution = coeffs[_RESOLUTION]
    if resolution > 0.0:
        y = math.floor(y / resolution + 0.5) * resolution
    state[1] = y
    return y


class CapacitiveSensor(Stepper):
    """Capacitive displacement sensor sampled one value at a time, from :class:`SensorParams`."""

    params_type = SensorParams
    state_size = 3

    def reset(self, displacement=0.0):
        """
        Re-seed the noise and settle the filter at a displacement.

        Parameters
        ----------
        displacement : float, optional
            True displacement the filter has settled at [m].

        Raises
        ------
        ValueError
            If the displacement is not finite.

        """
        displacement = float(displacement)
        if not math.isfinite(displacement):
            raise ValueError(f'displacement must be finite, got {displacement!r}')
        self._rng = np.random.default_rng(self.params.seed)
        self.state[0] = displacement
        # The noise-free reading of the settled filter.
        sensor_step(self.state, self.coeffs, displacement, 0.0)

    def draw_noise(self, count):
        """
        Draw the standard normal values of the next samples in one block.

        Parameters
        ----------
        count : int
            Number of samples, >= 0; the noise of later calls of ``step``
            follows on after them.

        Returns
        -------
        numpy.ndarray
            The values ``step`` would have drawn for those samples.

        """
        return self._rng.standard_normal(count)

    def carry_state_from(self, old):
        """
        Continue from the filter and the noise sequence of ``old``.

        Parameters
        ----------
        old : CapacitiveSensor
            The sensor whose state and noise generator state are taken over.

        """
        super().carry_state_from(old)
        self._rng.bit_generator.state = old._rng.bit_generator.state

    output = state_value(1, 'Last measured displacement [m].')
    saturated = state_value(2, 'Whether the last measurement was clamped to the range.', bool)

    def step(self, y_true):
        """
        Measure the true displacement once.

        One noise value is drawn per call, also when ``y_true`` is not
        finite, so the sequence stays aligned with an offline run.

        Parameters
        ----------
        y_true : float
            True displacement [m].

        Returns
        -------
        float
            Measured displacement [m].

        """
        return sensor_step(self.state, self.coeffs, float(y_true),
                           self._rng.standard_normal())
