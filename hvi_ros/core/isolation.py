"""
The example platform's outer isolation loop and its measurements: a model, free of ROS.

The loop commands every leg the predicted floor motion, negated, so the
legs' linearity is the isolation; docs/models.md gives the mechanics.
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.prediction import SetpointPredictor
from hvi_ros.core.stepper import require_type, Stepper
import numpy as np
import scipy.linalg

__all__ = [
    'IsolationLaw', 'PassiveStage', 'PassiveStageParams', 'attenuation_db', 'fit_tones',
    'response_delay', 'transmissibility',
]


@dataclass(frozen=True)
class PassiveStageParams:
    """
    The passive mounts of the payload, SI units.

    Parameters
    ----------
    natural_frequency_hz, damping_ratio : float
        Of the payload on its mounts [Hz, -], > 0 and >= 0.
    dt : float
        Sample period [s], > 0.

    """

    natural_frequency_hz: float
    damping_ratio: float
    dt: float

    def __post_init__(self):
        """Check the values; raise ``ValueError`` with the reason."""
        checks = ((self.natural_frequency_hz > 0.0, 'natural_frequency_hz must be > 0 Hz'),
                  (self.damping_ratio >= 0.0, 'damping_ratio must be >= 0'),
                  (self.dt > 0.0, 'dt must be > 0 s'))
        for name in ('natural_frequency_hz', 'damping_ratio', 'dt'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'{name} must be finite, got {getattr(self, name)!r}')
        for ok, reason in checks:
            if not ok:
                raise ValueError(f'{reason}, got {self!r}')

    def coeffs(self):
        """Return ``T(s)`` held over a sample, ``[Ad (2x2, row-major), Bd, C]`` of ``[q, q']``."""
        omega = 2.0 * math.pi * self.natural_frequency_hz
        damping = 2.0 * self.damping_ratio * omega
        augmented = np.zeros((3, 3))
        augmented[0, 1] = 1.0
        augmented[1, 0] = -omega ** 2
        augmented[1, 1] = -damping
        augmented[1, 2] = 1.0
        discrete = scipy.linalg.expm(augmented * self.dt)
        return np.concatenate([discrete[:2, :2].ravel(), discrete[:2, 2], [omega ** 2, damping]])


def transmissibility(frequency_hz, natural_frequency_hz, damping_ratio):
    """
    Return the passive stage's transmissibility ``|T(j 2 pi f)|``.

    Parameters
    ----------
    frequency_hz : float or array_like
        Frequency [Hz].
    natural_frequency_hz, damping_ratio : float
        As :class:`PassiveStageParams`.

    Returns
    -------
    float or numpy.ndarray
        Payload amplitude per base amplitude [-].

    """
    s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
    omega = 2.0 * np.pi * natural_frequency_hz
    damping = 2.0 * damping_ratio * omega
    return np.abs((damping * s + omega ** 2) / (s ** 2 + damping * s + omega ** 2))


@njit
def passive_stage_step(state, coeffs, w):
    """Advance ``[q, q']`` by a base motion ``w``; return the payload's, of before the step."""
    x_p = coeffs[6] * state[0] + coeffs[7] * state[1]
    q, q_dot = state[0], state[1]
    state[0] = coeffs[0] * q + coeffs[1] * q_dot + coeffs[4] * w
    state[1] = coeffs[2] * q + coeffs[3] * q_dot + coeffs[5] * w
    return x_p


class PassiveStage(Stepper):
    """The payload on its passive mounts (a :class:`PassiveStageParams`), stepped per sample."""

    params_type = PassiveStageParams
    state_size = 2

    def reset(self, displacement=0.0):
        """Rest the payload on a base standing at ``displacement`` [m]."""
        omega = 2.0 * math.pi * self.params.natural_frequency_hz
        self.state[:] = (displacement / omega ** 2, 0.0)

    def step(self, w):
        """Advance one sample of base motion ``w`` [m]; return the payload displacement [m]."""
        return passive_stage_step(self.state, self.coeffs, float(w))


class IsolationLaw:
    """
    The outer loop's command: the measured floor, predicted across the latency, cancelled.

    Parameters
    ----------
    horizon : float
        Latency from a command to the legs' motion [samples].
    order : int, optional
        Degree of the predicting polynomial.
    max_command : float, optional
        Largest command magnitude [m], > 0.

    """

    def __init__(self, horizon, order=2, max_command=5e-6):
        if not (math.isfinite(max_command) and max_command > 0.0):
            raise ValueError(f'max_command must be > 0 m, got {max_command!r}')
        self._predictor = SetpointPredictor(horizon, order)
        self.max_command = float(max_command)

    def reset(self):
        """Forget the floor history."""
        self._predictor.reset()

    def carry_state_from(self, old):
        """Continue from the floor history of ``old``."""
        self._predictor.carry_state_from(require_type(old, IsolationLaw)._predictor)

    def step(self, floor):
        """Return the command [m] for the measured ``floor`` [m], added to every leg's rest."""
        command = -self._predictor.step(float(floor))
        return min(max(command, -self.max_command), self.max_command)


def fit_tones(t, y, frequencies_hz, origin=None):
    """
    Return the offset of a signal and the phasor of each tone, by least squares.

    Parameters
    ----------
    t, y : array_like
        Sample times [s], of any spacing, and samples; ``ValueError`` if too few.
    frequencies_hz : sequence of float
        The tones [Hz], distinct and > 0.
    origin : float, optional
        Time the phases refer to [s]; ``t[0]`` by default.

    Returns
    -------
    offset : float
        Mean value, in the unit of ``y``.
    phasors : numpy.ndarray
        ``p`` of each tone in ``y = offset + sum Re(p exp(j 2 pi f (t - origin)))``.

    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    frequencies = np.asarray(frequencies_hz, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or t.size <= 2 * frequencies.size + 1:
        raise ValueError(f'need 1-D t and y of one size above {2 * frequencies.size + 1}, got '
                         f'{t.shape} and {y.shape}')
    phase = 2.0 * np.pi * np.outer(t - (t[0] if origin is None else origin), frequencies)
    design = np.column_stack([np.ones_like(t), np.cos(phase), np.sin(phase)])
    coefficients, *_ = np.linalg.lstsq(design, y, rcond=None)
    count = frequencies.size
    return float(coefficients[0]), coefficients[1:1 + count] - 1j * coefficients[1 + count:]


def response_delay(command, response, frequencies_hz, weights=None):
    """
    Return the delay of a response behind its command, from their phasors.

    Parameters
    ----------
    command, response : array_like of complex
        Phasors at the tones, of the same time origin.
    frequencies_hz : sequence of float
        The tones [Hz].
    weights : array_like, optional
        Weight of each tone; the command's amplitudes by default.

    Returns
    -------
    float
        Weighted mean of ``-arg(response / command) / (2 pi f)`` [s].

    """
    ratio = np.asarray(response, dtype=complex) / np.asarray(command, dtype=complex)
    delays = -np.angle(ratio) / (2.0 * np.pi * np.asarray(frequencies_hz, dtype=float))
    weights = np.abs(command) if weights is None else np.asarray(weights, dtype=float)
    return float(np.sum(weights * delays) / np.sum(weights))


def attenuation_db(amplitude, reference):
    """
    Return an amplitude against a reference, in dB.

    Parameters
    ----------
    amplitude, reference : float or array_like
        Amplitudes, > 0.

    Returns
    -------
    float or numpy.ndarray
        ``20 log10(amplitude / reference)``.

    """
    return 20.0 * np.log10(np.asarray(amplitude, dtype=float) / np.asarray(reference, float))
