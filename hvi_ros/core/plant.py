"""
Simulated piezo plant standing for the paper's hybrid vibration isolator.

Amplifier clamp and hold, the Bouc-Wen stack, creep and an output mode,
plus a disturbance; the output is the one at the end of the interval, so a
loop sees it one sample later (docs/models.md).
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.bouc_wen import bouc_wen_step, BoucWenParams, DEFAULT_MAX_DV
from hvi_ros.core.quantities import check_quantities, quantity
from hvi_ros.core.stepper import require_finite, state_value, Stepper
import numpy as np

__all__ = ['PiezoPlant', 'PlantParams', 'linear_discretization']

# Layout of the kernel arrays: the state is [v_applied, z, creep, x, x_dot],
# whose first two entries are the Bouc-Wen state; the coefficients are the
# Bouc-Wen coefficients, the amplifier limits, then Ad (3x3, row-major) and
# Bd (3) of the linear part acting on [creep, x, x_dot].
_STATE_SIZE = 5
_BW_SIZE = 7
_V_MIN, _V_MAX, _AD, _BD = 7, 8, 9, 18


@dataclass(frozen=True)
class PlantParams:
    """
    The simulated plant: stack, amplifier, creep, output mode and sample period, SI units.

    Parameters
    ----------
    hysteresis : BoucWenParams
        Quasi-static voltage-to-displacement model of the stack.
    v_min, v_max : float, optional
        Amplifier output limits [V].
    natural_frequency_hz, damping_ratio : float, optional
        Of the output mode, of unit DC gain [Hz, -].
    creep_gain, creep_time_constant_s : float, optional
        Creep as a fraction of the quasi-static displacement (0 = none) [-]
        and its time constant [s].
    dt : float, optional
        Sample period [s].

    """

    hysteresis: BoucWenParams
    v_min: float = 0.0
    v_max: float = 150.0
    natural_frequency_hz: float = quantity(3000.0, 'Natural frequency of the output mode [Hz]',
                                           low=0.0, above=True)
    damping_ratio: float = quantity(0.2, 'Damping ratio of the output mode [-]', low=0.0)
    creep_gain: float = quantity(
        0.0, 'Creep as a fraction of the quasi-static displacement; 0 = none [-]', low=0.0)
    creep_time_constant_s: float = quantity(1.0, 'Time constant of the creep [s]', low=0.0,
                                            above=True)
    dt: float = quantity(1e-4, 'Sample period [s]', low=0.0, above=True)

    def __post_init__(self):
        """Check the values; raise ``ValueError`` with the reason."""
        if not isinstance(self.hysteresis, BoucWenParams):
            raise ValueError('hysteresis must be BoucWenParams, got '
                             f'{type(self.hysteresis).__name__}')
        require_finite(self, ('v_min', 'v_max'))
        check_quantities(self)
        if not self.v_min < self.v_max:
            raise ValueError(f'need v_min < v_max, got {self.v_min!r} and {self.v_max!r}')

    def coeffs(self):
        """Return the kernel's coefficients, with :func:`linear_discretization`'s."""
        ad, bd = linear_discretization(self.natural_frequency_hz, self.damping_ratio,
                                       self.creep_gain, self.creep_time_constant_s, self.dt)
        return np.concatenate([self.hysteresis.coeffs(),
                               [DEFAULT_MAX_DV, self.v_min, self.v_max],
                               ad.ravel(), bd])


def linear_discretization(natural_frequency_hz, damping_ratio, creep_gain,
                          creep_time_constant_s, dt):
    """
    Discretize creep and output mode, driven by the quasi-static ``y_s``, for zero-order hold.

    Parameters
    ----------
    natural_frequency_hz, damping_ratio : float
        Of the mode [Hz, -].
    creep_gain, creep_time_constant_s : float
        Creep as a fraction of ``y_s`` [-] and its time constant [s].
    dt : float
        Sample period [s].

    Returns
    -------
    ad : numpy.ndarray
        3x3 transition matrix of ``s = [c, x, x']``.
    bd : numpy.ndarray
        Input vector: ``s[k+1] = Ad s[k] + Bd y_s[k]``.

    """
    omega = 2.0 * math.pi * natural_frequency_hz
    rate = 1.0 / creep_time_constant_s
    augmented = np.zeros((4, 4))
    augmented[0, 0] = -rate
    augmented[0, 3] = creep_gain * rate
    augmented[1, 2] = 1.0
    augmented[2, 0] = omega ** 2
    augmented[2, 1] = -omega ** 2
    augmented[2, 2] = -2.0 * damping_ratio * omega
    augmented[2, 3] = omega ** 2
    # Imported here: of the processes that import this module, only those that
    # build a plant need scipy (a node's start-up is 0.2 s shorter without it).
    import scipy.linalg

    discrete = scipy.linalg.expm(augmented * dt)
    return discrete[:3, :3].copy(), discrete[:3, 3].copy()


@njit
def plant_step(state, coeffs, v_command, disturbance):
    """Apply ``v_command`` over one interval; return the output at its end plus ``disturbance``."""
    if math.isfinite(v_command):
        v = min(max(v_command, coeffs[_V_MIN]), coeffs[_V_MAX])
    else:
        v = state[0]
    y_s = bouc_wen_step(state[0:2], coeffs[0:_BW_SIZE], v)
    c, x, x_dot = state[2], state[3], state[4]
    for row in range(3):
        a = _AD + 3 * row
        state[2 + row] = (coeffs[a] * c + coeffs[a + 1] * x + coeffs[a + 2] * x_dot
                          + coeffs[_BD + row] * y_s)
    if math.isfinite(disturbance):
        return state[3] + disturbance
    return state[3]


class PiezoPlant(Stepper):
    """Simulated piezo plant stepped one sample at a time, built from :class:`PlantParams`."""

    params_type = PlantParams
    state_size = _STATE_SIZE

    def reset(self, voltage=0.0, z=0.0):
        """Rest at ``voltage`` [V], clamped, and hysteretic state ``z`` [m], creep settled."""
        p = self.params
        v = min(max(float(voltage), p.v_min), p.v_max)
        y_s = p.hysteresis.k_v * v + p.hysteresis.y0 + float(z)
        creep = p.creep_gain * y_s
        self.state[:] = (v, float(z), creep, y_s + creep, 0.0)

    applied_voltage = state_value(0, 'Voltage the amplifier applies over the current '
                                     'interval [V].')
    displacement = state_value(3, 'Output at the end of the last interval, without the '
                                  'disturbance [m].')

    def step(self, v_command, disturbance=0.0):
        """Apply ``v_command`` [V] over one interval; return the output at its end [m]."""
        return plant_step(self.state, self.coeffs, float(v_command), float(disturbance))
