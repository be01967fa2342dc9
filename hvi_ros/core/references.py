"""
Reference signals: sine, triangle, steps, chirp and multisine.

They take a time [s], scalar or array, return its shape and check nothing;
:func:`make_reference` checks.
"""

import inspect
import math
import numbers

from hvi_ros.core.choices import require_choice
import numpy as np

__all__ = [
    'CHIRP_METHODS', 'REFERENCE_KINDS', 'Reference', 'chirp', 'make_reference', 'multisine',
    'paper_test_voltage', 'schroeder_phases', 'sine', 'steps', 'triangle',
]

CHIRP_METHODS = ('linear', 'logarithmic')
"""Sweep laws accepted by :func:`chirp`."""


def _time(t):
    return np.asarray(t, dtype=float)


def _same_shape(t, values):
    """Return a float for scalar ``t``, an array otherwise."""
    return float(values) if np.ndim(t) == 0 else values


def sine(t, amplitude, offset=0.0, frequency_hz=60.0, phase=0.0):
    """
    Return ``offset + amplitude sin(2 pi f t + phase)``.

    Parameters
    ----------
    t : float or array_like
        Time [s].
    amplitude, offset : float
        Peak amplitude and mean value [unit of the output]; ``offset`` optional.
    frequency_hz, phase : float, optional
        Frequency [Hz] and phase at ``t = 0`` [rad].

    Returns
    -------
    float or numpy.ndarray
        The signal at ``t``.

    """
    values = offset + amplitude * np.sin(2.0 * math.pi * frequency_hz * _time(t) + phase)
    return _same_shape(t, values)


def triangle(t, amplitude, offset=0.0, frequency_hz=1.0):
    """
    Return a symmetric triangle wave in phase with :func:`sine`: constant-rate ramps.

    Parameters
    ----------
    t, amplitude, offset, frequency_hz
        As for :func:`sine`.

    Returns
    -------
    float or numpy.ndarray
        The signal at ``t``.

    """
    cycle = np.mod(frequency_hz * _time(t) + 0.25, 1.0)
    return _same_shape(t, offset + amplitude * (1.0 - 4.0 * np.abs(cycle - 0.5)))


def steps(t, levels, step_duration):
    """
    Return a piecewise-constant signal cycling through levels.

    Parameters
    ----------
    t : float or array_like
        Time [s]; 1e-9 steps before a boundary counts as after it.
    levels : sequence of float
        Levels held one after the other [unit of the output].
    step_duration : float
        How long each level is held [s].

    Returns
    -------
    float or numpy.ndarray
        The level at ``t``.

    """
    levels = np.asarray(levels, dtype=float)
    # A hair of slack so that times computed as k dt switch on the sample
    # that lands on a boundary despite rounding (0.3 / 0.1 < 3 in floats).
    position = _time(t) / step_duration + 1e-9
    index = np.floor(position).astype(np.int64) % levels.size
    return _same_shape(t, levels[index])


def chirp(t, amplitude, offset, f0_hz, f1_hz, duration, method='linear'):
    """
    Return a sine whose frequency sweeps from ``f0_hz`` to ``f1_hz`` over ``duration``.

    Constant frequency before and after the sweep; phase 0 at ``t = 0``.

    Parameters
    ----------
    t, amplitude, offset
        As for :func:`sine`; ``offset`` is required.
    f0_hz, f1_hz : float
        Start and end frequencies [Hz]; > 0 for the logarithmic sweep.
    duration : float
        Sweep time [s], > 0.
    method : str, optional
        One of ``CHIRP_METHODS``, else ``ValueError``.

    Returns
    -------
    float or numpy.ndarray
        The signal at ``t``.

    """
    require_choice('chirp method', method, CHIRP_METHODS)
    time = _time(t)
    inside = np.clip(time, 0.0, duration)
    if method == 'linear':
        sweep = f0_hz * inside + 0.5 * (f1_hz - f0_hz) * inside ** 2 / duration
    else:
        ratio = f1_hz / f0_hz
        if ratio == 1.0:
            sweep = f0_hz * inside
        else:
            sweep = f0_hz * duration / math.log(ratio) * (ratio ** (inside / duration) - 1.0)
    # Constant frequency outside the sweep: f0 before it, f1 after it.
    cycles = sweep + f0_hz * np.minimum(time, 0.0) + f1_hz * np.maximum(time - duration, 0.0)
    return _same_shape(t, offset + amplitude * np.sin(2.0 * math.pi * cycles))


def schroeder_phases(amplitudes):
    """
    Return Schroeder's phases, which keep a multisine's crest factor low (IEEE TIT 16(1), 1970).

    Parameters
    ----------
    amplitudes : sequence of float
        Amplitudes of the components, in order of frequency.

    Returns
    -------
    numpy.ndarray
        ``phi_k = -2 pi sum_{l < k} (k - l) p_l`` [rad], ``p_l`` the power share of ``l``.

    """
    power = np.asarray(amplitudes, dtype=float) ** 2
    share = power / power.sum() if power.sum() > 0.0 else np.full(power.size, 1.0 / power.size)
    k = np.arange(power.size)
    return np.array([-2.0 * math.pi * np.sum((j - k[:j]) * share[:j]) for j in k])


def multisine(t, amplitudes, frequencies_hz, offset=0.0, phases=None):
    """
    Return a sum of sines, with Schroeder phases unless phases are given.

    Parameters
    ----------
    t : float or array_like
        Time [s].
    amplitudes, frequencies_hz : sequence of float
        Amplitude [unit of the output] and frequency [Hz] of each component.
    offset : float, optional
        Mean value [unit of the output].
    phases : sequence of float, optional
        Phase of each component [rad].

    Returns
    -------
    float or numpy.ndarray
        The signal at ``t``.

    """
    amplitudes = np.asarray(amplitudes, dtype=float)
    frequencies = np.asarray(frequencies_hz, dtype=float)
    phases = schroeder_phases(amplitudes) if phases is None else np.asarray(phases, float)
    time = _time(t)
    arguments = 2.0 * math.pi * np.multiply.outer(time, frequencies) + phases
    return _same_shape(t, offset + np.sin(arguments) @ amplitudes)


def paper_test_voltage(t):
    """
    Return the paper's test drive, "60 Hz and 90 V sinusoidal": ``60 - 45 cos(2 pi 60 t)``.

    Parameters
    ----------
    t : float or array_like
        Time [s].

    Returns
    -------
    float or numpy.ndarray
        Drive voltage [V].

    """
    return sine(t, amplitude=45.0, offset=60.0, frequency_hz=60.0, phase=-0.5 * math.pi)


def _finite(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    return float(value)


def _non_negative(name, value):
    value = _finite(name, value)
    if value < 0.0:
        raise ValueError(f'{name} must be >= 0, got {value!r}')
    return value


def _positive(name, value):
    value = _finite(name, value)
    if value <= 0.0:
        raise ValueError(f'{name} must be > 0, got {value!r}')
    return value


def _vector(name, values, check):
    if np.ndim(values) != 1 or len(values) == 0:
        raise ValueError(f'{name} must be a non-empty sequence of numbers, got {values!r}')
    return tuple(check(f'{name}[{k}]', value) for k, value in enumerate(values))


def _triangle_params(amplitude, offset=0.0, frequency_hz=1.0):
    return {'amplitude': _non_negative('amplitude', amplitude),
            'offset': _finite('offset', offset),
            'frequency_hz': _non_negative('frequency_hz', frequency_hz)}


def _sine_params(amplitude, offset=0.0, frequency_hz=60.0, phase=0.0):
    return {**_triangle_params(amplitude, offset, frequency_hz), 'phase': _finite('phase', phase)}


def _steps_params(levels, step_duration):
    return {'levels': _vector('levels', levels, _finite),
            'step_duration': _positive('step_duration', step_duration)}


def _chirp_params(amplitude, offset, f0_hz, f1_hz, duration, method='linear'):
    check = _positive if method == 'logarithmic' else _non_negative
    return {'amplitude': _non_negative('amplitude', amplitude),
            'offset': _finite('offset', offset),
            'f0_hz': check('f0_hz', f0_hz), 'f1_hz': check('f1_hz', f1_hz),
            'duration': _positive('duration', duration),
            'method': require_choice('method', method, CHIRP_METHODS)}


def _multisine_params(amplitudes, frequencies_hz, offset=0.0, phases=None):
    params = {'amplitudes': _vector('amplitudes', amplitudes, _non_negative),
              'frequencies_hz': _vector('frequencies_hz', frequencies_hz, _non_negative),
              'offset': _finite('offset', offset)}
    if len(params['frequencies_hz']) != len(params['amplitudes']):
        raise ValueError('amplitudes and frequencies_hz must have the same length, got '
                         f'{len(params["amplitudes"])} and {len(params["frequencies_hz"])}')
    if phases is not None:
        params['phases'] = _vector('phases', phases, _finite)
        if len(params['phases']) != len(params['amplitudes']):
            raise ValueError('phases must have one value per component, got '
                             f'{len(params["phases"])} for {len(params["amplitudes"])}')
    return params


_KINDS = {
    'sine': (sine, _sine_params),
    'triangle': (triangle, _triangle_params),
    'steps': (steps, _steps_params),
    'chirp': (chirp, _chirp_params),
    'multisine': (multisine, _multisine_params),
}

REFERENCE_KINDS = tuple(_KINDS)
"""Kinds accepted by :func:`make_reference`."""


class Reference:
    """
    A checked reference signal, callable on time; build it with :func:`make_reference`.

    Parameters
    ----------
    kind : str
        One of :data:`REFERENCE_KINDS`.
    params : dict
        Checked keyword arguments of the kind's function.

    """

    def __init__(self, kind, params):
        self.kind = kind
        self.params = dict(params)
        self._function = _KINDS[kind][0]

    def __call__(self, t):
        """Return the signal at the time ``t`` [s]."""
        return self._function(t, **self.params)

    def __repr__(self):
        """Return the kind and parameters."""
        arguments = ', '.join(f'{key}={value!r}' for key, value in self.params.items())
        return f'make_reference({self.kind!r}, {arguments})'


def make_reference(kind, **kwargs):
    """
    Check a reference kind and its parameters and return the signal.

    Parameters
    ----------
    kind : str
        One of :data:`REFERENCE_KINDS`.
    **kwargs
        Arguments of the kind's function except ``t``; ``ValueError`` if one is
        unknown, missing or invalid.

    Returns
    -------
    Reference
        Callable ``r(t)``.

    """
    if kind not in _KINDS:
        raise ValueError(f'unknown reference kind {kind!r}; expected one of {REFERENCE_KINDS}')
    checker = _KINDS[kind][1]
    accepted = inspect.signature(checker).parameters
    unknown = sorted(set(kwargs) - set(accepted))
    missing = [name for name, parameter in accepted.items()
               if parameter.default is inspect.Parameter.empty and name not in kwargs]
    if unknown or missing:
        raise ValueError(f'a {kind} reference takes {", ".join(accepted)}; '
                         f'unknown: {", ".join(unknown) or "none"}, '
                         f'missing: {", ".join(missing) or "none"}')
    return Reference(kind, checker(**kwargs))
