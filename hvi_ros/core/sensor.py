"""
Capacitive displacement sensor: bandwidth, offset, noise, range, resolution.

Low-pass (exact for the displacement held over a sample), offset, white
noise, clamp to the range, rounding to the resolution, in this order.
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.quantities import check_quantities, quantity
from hvi_ros.core.stepper import state_value, Stepper
import numpy as np

__all__ = ['CapacitiveSensor', 'SensorParams']

_NOISE_RMS, _OFFSET, _DECAY, _RANGE_MIN, _RANGE_MAX, _RESOLUTION = range(6)


@dataclass(frozen=True)
class SensorParams:
    """
    Parameters of the capacitive sensor, SI units.

    Parameters
    ----------
    noise_rms_m, resolution_m : float, optional
        RMS of the white noise and quantization step (0 = none) [m].
    bandwidth_hz : float, optional
        Cut-off of the first-order low-pass [Hz]; ``inf`` = no filter.
    offset_m, range_min_m, range_max_m : float, optional
        Offset of the reading and the measuring range [m].
    seed : int, optional
        Seed of the noise generator.
    dt : float, optional
        Sample period [s].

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
        """Return the kernel's coefficients, the low-pass as ``exp(-2 pi bandwidth dt)``."""
        decay = math.exp(-2.0 * math.pi * self.bandwidth_hz * self.dt)
        return np.array([self.noise_rms_m, self.offset_m, decay, self.range_min_m,
                         self.range_max_m, self.resolution_m], dtype=float)


@njit
def sensor_step(state, coeffs, y_true, noise):
    """Return ``y_true`` measured with the normal draw ``noise``; if not finite, the last."""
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
        """Re-seed the noise and settle the filter at a true ``displacement`` [m]."""
        displacement = float(displacement)
        if not math.isfinite(displacement):
            raise ValueError(f'displacement must be finite, got {displacement!r}')
        self._rng = np.random.default_rng(self.params.seed)
        self.state[0] = displacement
        # The noise-free reading of the settled filter.
        sensor_step(self.state, self.coeffs, displacement, 0.0)

    def draw_noise(self, count):
        """Return the standard normal draws of the next ``count`` samples, in one block."""
        return self._rng.standard_normal(count)

    def carry_state_from(self, old):
        """Continue from the filter and the noise sequence of ``old``."""
        super().carry_state_from(old)
        self._rng.bit_generator.state = old._rng.bit_generator.state

    output = state_value(1, 'Last measured displacement [m].')
    saturated = state_value(2, 'Whether the last measurement was clamped to the range.', bool)

    def step(self, y_true):
        """Measure the true displacement ``y_true`` [m] once, drawing one noise value."""
        return sensor_step(self.state, self.coeffs, float(y_true),
                           self._rng.standard_normal())
