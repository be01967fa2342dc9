"""
Compiled loops over one core kernel each, for the profile of the offline loop.

Each runs one kernel of :mod:`hvi_ros.core` alone over a whole input
sequence, as the closed loop calls it, so that the loop's time can be split
between its kernels.
"""

from hvi_ros.core._jit import njit
from hvi_ros.core.controller import hybrid_step
from hvi_ros.core.feedforward import inverse_feedforward_step
from hvi_ros.core.plant import plant_step
from hvi_ros.core.sensor import sensor_step

__all__ = ['dependent_powers', 'feedforward_only', 'law_only', 'plant_only', 'sensor_only']


@njit
def feedforward_only(state, coeffs, y_d, out):
    """Run the inverse feedforward over a setpoint sequence into ``out``."""
    for k in range(y_d.shape[0]):
        out[k] = inverse_feedforward_step(state, coeffs, y_d[k])


@njit
def sensor_only(state, coeffs, y, noise):
    """Run the sensor over an output sequence with its noise."""
    for k in range(y.shape[0]):
        sensor_step(state, coeffs, y[k], noise[k])


@njit
def law_only(state, coeffs, pi_state, pi_coeffs, y_d, v_ff, y_m):
    """Run the hybrid law and its PI over recorded inputs."""
    for k in range(y_d.shape[0]):
        hybrid_step(state, coeffs, pi_state, pi_coeffs, y_d[k], v_ff[k], y_m[k], 1.0)


@njit
def plant_only(state, coeffs, v):
    """Run the plant over a voltage sequence."""
    for k in range(v.shape[0]):
        plant_step(state, coeffs, v[k], 0.0)


@njit
def dependent_powers(count, n):
    """Return after ``count`` powers, each depending on the last: the latency of ``x ** n``."""
    # Each power needs the previous one, as the stages of an RK4 step do.
    x = 0.5
    for _ in range(count):
        x = 0.25 + 0.5 * x ** n
    return x
