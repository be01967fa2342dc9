"""
Simulated piezo plant standing for the paper's hybrid vibration isolator.

One sample of the plant, in this order:

1. the amplifier clamps the drive command to ``[v_min, v_max]`` (a
   non-finite command holds the previously applied voltage) and holds the
   result over the coming sample interval;
2. the Bouc-Wen model of :mod:`hvi_ros.core.bouc_wen` gives the quasi-static
   stack displacement ``y_s`` at that voltage;
3. an optional first-order creep element ``c' = (creep_gain y_s - c) / tau``
   adds to ``y_s``;
4. a linear second-order mode with unit DC gain,
   ``x'' + 2 zeta w x' + w^2 x = w^2 (y_s + c)``, carries the stack
   displacement to the output. Creep and mode together are one linear
   system driven by ``y_s``, discretized exactly for ``y_s`` held over the
   interval (zero-order hold) with one matrix exponential;
5. an external displacement disturbance (floor motion at the isolator) adds
   to the output.

The returned displacement is the one at the END of the interval, so a loop
that feeds it back sees it one sample later, as a real sampled loop does.
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.bouc_wen import bouc_wen_step, BoucWenParams, DEFAULT_MAX_DV
from hvi_ros.core.quantities import check_quantities, quantity
from hvi_ros.core.stepper import require_finite, state_value, Stepper
import numpy as np

__all__ = ['PiezoPlant', 'PlantParams', 'linear_discretization', 'plant_step']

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
    The simulated piezo plant: stack, amplifier, creep, output mode and sample period, SI units.

    Parameters
    ----------
    hysteresis : BoucWenParams
        Quasi-static voltage-to-displacement model of the stack.
    v_min, v_max : float, optional
        Amplifier output limits [V], ``v_min < v_max``.
    natural_frequency_hz : float, optional
        Natural frequency of the output mode [Hz], > 0.
    damping_ratio : float, optional
        Damping ratio of the output mode [-], >= 0.
    creep_gain : float, optional
        Creep as a fraction of the quasi-static displacement [-], >= 0;
        0 turns creep off.
    creep_time_constant_s : float, optional
        Time constant of the creep [s], > 0.
    dt : float, optional
        Sample period [s], > 0.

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
        """
        Return the Bouc-Wen coefficients, amplifier limits and linear part of the kernel.

        Returns
        -------
        numpy.ndarray
            ``[k_v, A, beta, gamma, n, y0, max_dv, v_min, v_max, Ad (9,
            row-major), Bd (3)]`` as float64, with ``Ad`` and ``Bd`` from
            :func:`linear_discretization`.

        """
        ad, bd = linear_discretization(self.natural_frequency_hz, self.damping_ratio,
                                       self.creep_gain, self.creep_time_constant_s, self.dt)
        return np.concatenate([self.hysteresis.coeffs(),
                               [DEFAULT_MAX_DV, self.v_min, self.v_max],
                               ad.ravel(), bd])


def linear_discretization(natural_frequency_hz, damping_ratio, creep_gain,
                          creep_time_constant_s, dt):
    """
    Discretize the creep element and the output mode for zero-order hold.

    With ``s = [c, x, x']`` driven by the quasi-static displacement ``y_s``,

        c' = (creep_gain y_s - c) / tau,
        x'' = w^2 (y_s + c - x) - 2 zeta w x',

    becomes ``s[k+1] = Ad s[k] + Bd y_s[k]``, exact when ``y_s`` is held
    over each interval; both come from one matrix exponential of the
    augmented matrix ``[[A, B], [0, 0]] dt``.

    Parameters
    ----------
    natural_frequency_hz : float
        Natural frequency of the mode [Hz].
    damping_ratio : float
        Damping ratio of the mode [-].
    creep_gain : float
        Creep as a fraction of ``y_s`` [-].
    creep_time_constant_s : float
        Time constant of the creep [s].
    dt : float
        Sample period [s].

    Returns
    -------
    ad : numpy.ndarray
        3x3 state transition matrix.
    bd : numpy.ndarray
        Input vector of length 3.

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
    """
    Advance the plant by one sample and return its output displacement.

    Parameters
    ----------
    state : numpy.ndarray
        ``[v_applied, z, creep, x, x_dot]``: applied voltage [V], hysteretic
        displacement [m], creep [m], mode displacement [m] and velocity
        [m/s]; updated in place.
    coeffs : numpy.ndarray
        See :meth:`PlantParams.coeffs`.
    v_command : float
        Drive command held over the coming interval [V]; clamped to the
        amplifier limits, a non-finite value holds the applied voltage.
    disturbance : float
        External displacement added to the output [m]; a non-finite value
        adds nothing.

    Returns
    -------
    float
        Output displacement at the end of the interval [m].

    """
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
        """
        Put the plant at rest at a constant voltage.

        The voltage is clamped into the amplifier limits, the hysteretic
        displacement is ``z``, the creep has settled and the mode rests at
        the resulting static displacement.

        Parameters
        ----------
        voltage : float, optional
            Applied voltage [V].
        z : float, optional
            Hysteretic displacement of the stack there, its initial state
            (the ``z0`` of an identification) [m].

        """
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
        """
        Apply a drive command over one interval and return the output.

        Parameters
        ----------
        v_command : float
            Drive command [V].
        disturbance : float, optional
            External displacement added to the output [m].

        Returns
        -------
        float
            Output displacement at the end of the interval [m].

        """
        return plant_step(self.state, self.coeffs, float(v_command), float(disturbance))
