"""
The outer isolation loop of the example platform, and its measurements: a model, free of ROS.

The mechanics, deliberately simple (a model to show what linear legs buy an
isolation loop, not a platform's design):

* the floor moves the platform's base by ``x_b(t)``, a sum of tones;
* each leg is a piezo stack standing on the base, in series with a passive
  mount (spring and damper) that carries the payload; the stacks are far
  stiffer than the mounts, so each stack's top is at ``x_b + y_i``, with
  ``y_i`` the stack's extension (its plant's ``displacement``);
* the payload is rigid and moves in heave only, on identical mounts: it
  sees the mean ``w = x_b + mean(y_i)`` through the passive stage's
  transmissibility ``T(s) = (2 zeta w_n s + w_n^2) / (s^2 + 2 zeta w_n s +
  w_n^2)`` (:class:`PassiveStage`, discretized exactly for ``w`` held over
  each sample). Rocking, the mounts' differences and the stacks'
  compliance are left out;
* a base sensor measures ``x_b`` and a payload sensor the payload's
  displacement ``x_p``, both with white noise.

The outer loop (:class:`IsolationLaw`) cancels the floor before it reaches
the mounts: every leg is commanded ``y_d,i = rest_i - x_b(t + tau)``, the
measured floor predicted across the loop's latency ``tau`` by the
polynomial predictor of :mod:`hvi_ros.core.prediction`. Then ``x_p = T (x_b
+ mean(y_i))`` and the payload vibration, in dB against the passive stage
alone (legs at rest), is ``20 log10 |x_b + y| / |x_b|`` at each tone: the
legs' tracking error, the latency left over and the noise. The legs are
open loop with respect to the outer loop, so their linearity is the
isolation. (A loop closed on the payload sensor would correct the legs'
error too, within its bandwidth; that is not what this example shows.)

:func:`fit_tones` fits an offset and one phasor per tone to samples taken
at arbitrary times (least squares), so it works on the time stamps of
real-time messages as well as on a uniform grid; on a grid spanning whole
periods of every tone it equals the DFT. :func:`response_delay` reads a
latency from the phasors of a command and of the motion that follows it.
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
    'passive_stage_step', 'response_delay', 'transmissibility',
]


@dataclass(frozen=True)
class PassiveStageParams:
    """
    The passive mounts of the payload, SI units.

    Parameters
    ----------
    natural_frequency_hz : float
        Natural frequency of the payload on its mounts [Hz], > 0.
    damping_ratio : float
        Damping ratio [-], >= 0.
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
        """
        Return the exact zero-order-hold discretization as the kernel's coefficients.

        Returns
        -------
        numpy.ndarray
            ``[Ad (2x2, row-major), Bd (2), C (2)]`` of the state
            ``[q, q']`` with ``q'' = w - w_n^2 q - 2 zeta w_n q'`` and
            ``x_p = w_n^2 q + 2 zeta w_n q'``, i.e. ``T(s)`` in
            controllable form.

        """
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
        Payload amplitude per amplitude at the mounts' base [-].

    """
    s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
    omega = 2.0 * np.pi * natural_frequency_hz
    damping = 2.0 * damping_ratio * omega
    return np.abs((damping * s + omega ** 2) / (s ** 2 + damping * s + omega ** 2))


@njit
def passive_stage_step(state, coeffs, w):
    """
    Advance the passive stage by one sample and return the payload displacement.

    Parameters
    ----------
    state : numpy.ndarray
        ``[q, q']``; updated in place.
    coeffs : numpy.ndarray
        See :meth:`PassiveStageParams.coeffs`.
    w : float
        Displacement of the mounts' base over the coming sample [m].

    Returns
    -------
    float
        Payload displacement at the start of the sample [m] (the state
        before the step: the payload answers the base only through the
        mounts' dynamics).

    """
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
        """
        Put the payload at rest on a base that stands at a displacement.

        Parameters
        ----------
        displacement : float, optional
            Base (and payload) displacement [m].

        """
        omega = 2.0 * math.pi * self.params.natural_frequency_hz
        self.state[:] = (displacement / omega ** 2, 0.0)

    def step(self, w):
        """
        Advance one sample.

        Parameters
        ----------
        w : float
            Displacement of the mounts' base [m].

        Returns
        -------
        float
            Payload displacement [m].

        """
        return passive_stage_step(self.state, self.coeffs, float(w))


class IsolationLaw:
    """
    The outer loop's command: the measured floor, predicted across the latency, cancelled.

    Parameters
    ----------
    horizon : float
        Latency from a command to the legs' motion at the mounts [samples],
        0 to :data:`~hvi_ros.core.prediction.MAX_PREDICTION_HORIZON`.
    order : int, optional
        Degree of the predicting polynomial.
    max_command : float, optional
        Largest command magnitude [m] (the legs' share of their stroke).

    Raises
    ------
    ValueError
        If a value is out of range, with the reason.

    """

    def __init__(self, horizon, order=2, max_command=5e-6):
        if not (math.isfinite(max_command) and max_command > 0.0):
            raise ValueError(f'max_command must be > 0 m, got {max_command!r}')
        self._predictor = SetpointPredictor(horizon, order)
        self.max_command = float(max_command)

    def reset(self):
        """Forget the floor history (the next prediction starts from rest)."""
        self._predictor.reset()

    def carry_state_from(self, old):
        """
        Continue from the floor history of ``old``, a law built from other parameters.

        Parameters
        ----------
        old : IsolationLaw
            The law whose floor history is taken over.

        """
        self._predictor.carry_state_from(require_type(old, IsolationLaw)._predictor)

    def step(self, floor):
        """
        Return the command of one sample, added to every leg's rest setpoint.

        Parameters
        ----------
        floor : float
            Measured floor displacement [m].

        Returns
        -------
        float
            ``-x_b`` predicted at the horizon, within ``+-max_command`` [m].

        """
        command = -self._predictor.step(float(floor))
        return min(max(command, -self.max_command), self.max_command)


def fit_tones(t, y, frequencies_hz, origin=None):
    """
    Return the offset of a signal and the phasor of each tone in it.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    y : array_like
        Samples.
    frequencies_hz : sequence of float
        The tones [Hz], distinct and > 0.
    origin : float, optional
        Time the phases refer to [s]; defaults to ``t[0]``. Give two
        signals the same origin to compare their phases.

    Returns
    -------
    offset : float
        Mean value, in the unit of ``y``.
    phasors : numpy.ndarray
        Complex amplitude ``p`` of each tone, ``y = offset + sum Re(p exp(j 2 pi f
        (t - origin)))``: ``abs(p)`` is the peak amplitude.

    Raises
    ------
    ValueError
        If the arrays differ in size or are too short for the fit.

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
        Phasors at the tones, fitted from the same time origin.
    frequencies_hz : sequence of float
        The tones [Hz].
    weights : array_like, optional
        Weight of each tone; defaults to the command's amplitudes.

    Returns
    -------
    float
        The weighted mean of ``-arg(response / command) / (2 pi f)`` [s],
        each phase taken within half a period.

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
        ``20 log10(amplitude / reference)``; negative is less vibration.

    """
    return 20.0 * np.log10(np.asarray(amplitude, dtype=float) / np.asarray(reference, float))
