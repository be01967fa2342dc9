"""
The hybrid control law of eqs. (20)-(21) and its simpler modes.

The PI compares the measurement with the setpoint of its own instant, read
``measurement_delay`` samples back; the order of the slew window and the
clamp, and an invalid measurement, are in docs/models.md.
"""

import math

from hvi_ros.core._jit import njit
from hvi_ros.core.choices import require_choice
from hvi_ros.core.pi import pi_step, PIController
from hvi_ros.core.stepper import require_type
import numpy as np

__all__ = ['CONTROL_MODES', 'HybridControlLaw', 'MAX_MEASUREMENT_DELAY']

CONTROL_MODES = ('open_loop', 'feedforward', 'pi', 'hybrid')
"""Modes of the law, in the order of their codes in the kernel."""

MAX_MEASUREMENT_DELAY = 8.0
"""Largest ``measurement_delay`` the setpoint history covers [samples]."""

_HISTORY_SIZE = int(MAX_MEASUREMENT_DELAY) + 2
# coeffs: [mode, k_v, y0, v_min, v_max, max_step, delay]
# state: [v_last, head, y_d history (_HISTORY_SIZE)]
_MODE, _K_V, _Y0, _V_MIN, _V_MAX, _MAX_STEP, _DELAY = range(7)
_V_LAST, _HEAD, _HISTORY = 0, 1, 2


@njit
def _setpoint_back(state, head, delay):
    """Return the setpoint ``delay`` samples before the newest, interpolated."""
    whole = int(math.floor(delay))
    fraction = delay - whole
    newer = state[_HISTORY + (head - whole) % _HISTORY_SIZE]
    if fraction == 0.0:
        return newer
    older = state[_HISTORY + (head - whole - 1) % _HISTORY_SIZE]
    return newer + fraction * (older - newer)


@njit
def hybrid_step(state, coeffs, pi_state, pi_coeffs, y_d, v_ff, y_m, measurement_valid):
    """Return the drive of one sample; a non-finite ``y_d`` or used ``v_ff`` holds the last."""
    mode = int(coeffs[_MODE])
    v_last = state[_V_LAST]
    if not math.isfinite(y_d) or (mode in (1, 3) and not math.isfinite(v_ff)):
        return v_last
    head = (int(state[_HEAD]) + 1) % _HISTORY_SIZE
    state[_HEAD] = head
    state[_HISTORY + head] = y_d
    max_step = coeffs[_MAX_STEP]
    # The reach of the slew limit is the window of this sample.
    low, high = -math.inf, math.inf
    if max_step > 0.0:
        low, high = v_last - max_step, v_last + max_step
    k_v = coeffs[_K_V]
    if mode == 0:
        v = (y_d - coeffs[_Y0]) / k_v
    elif mode == 1:
        v = v_ff
    else:
        feedforward = v_ff if mode == 3 else 0.0
        valid = measurement_valid > 0.5 and math.isfinite(y_m)
        error = (_setpoint_back(state, head, coeffs[_DELAY]) - y_m) / k_v if valid else 0.0
        v = pi_step(pi_state, pi_coeffs, error, feedforward, 1.0 if valid else 0.0, low, high)
    v = min(max(v, low), high)
    # The clamp comes last, so the drive obeys limits changed at run time
    # at once, even when the slew limit would hold it outside them.
    v = min(max(v, coeffs[_V_MIN]), coeffs[_V_MAX])
    state[_V_LAST] = v
    return v


class HybridControlLaw:
    """
    The drive-voltage law of the hybrid controller, one sample at a time.

    ``ValueError`` names a value out of range.

    Parameters
    ----------
    mode : str
        One of ``CONTROL_MODES``.
    k_v : float
        Model gain from voltage to displacement [m/V], > 0.
    pi : PIParams
        PI gains and limits; its command limits are narrowed to the voltage's.
    v_min, v_max, y0 : float, optional
        Drive voltage limits [V] and model offset for ``open_loop`` [m].
    max_slew_rate : float, optional
        Largest rate of change of the drive [V/s]; 0 = none.
    measurement_delay : float, optional
        Age of the measurement against the newest setpoint [samples], 0 to
        ``MAX_MEASUREMENT_DELAY``: 0 offline and in lockstep.

    """

    def __init__(self, mode, k_v, pi, v_min=0.0, v_max=150.0, y0=0.0, max_slew_rate=0.0,
                 measurement_delay=0.0):
        require_choice('mode', mode, CONTROL_MODES)
        checks = [
            (math.isfinite(k_v) and k_v > 0.0, f'k_v must be > 0 m/V, got {k_v!r}'),
            (math.isfinite(v_min) and math.isfinite(v_max) and v_min < v_max,
             f'need finite v_min < v_max, got {v_min!r} and {v_max!r}'),
            (math.isfinite(y0), f'y0 must be finite, got {y0!r}'),
            (math.isfinite(max_slew_rate) and max_slew_rate >= 0.0,
             f'max_slew_rate must be >= 0 V/s, got {max_slew_rate!r}'),
            (isinstance(measurement_delay, (int, float)) and not isinstance(
                measurement_delay, bool) and 0.0 <= measurement_delay <= MAX_MEASUREMENT_DELAY,
             f'measurement_delay must be a number from 0 to {MAX_MEASUREMENT_DELAY:g} samples, '
             f'got {measurement_delay!r}'),
        ]
        for ok, reason in checks:
            if not ok:
                raise ValueError(reason)
        self.mode = mode
        pi = pi.replace(u_clamp_min=max(pi.u_clamp_min, v_min),
                        u_clamp_max=min(pi.u_clamp_max, v_max))
        self.pi = PIController(pi)
        self.coeffs = np.array([CONTROL_MODES.index(mode), k_v, y0, v_min, v_max,
                                max_slew_rate * pi.dt, measurement_delay], dtype=float)
        self.state = np.zeros(_HISTORY + _HISTORY_SIZE)
        self.reset()

    def reset(self, voltage=None, setpoint=0.0):
        """Rest at ``voltage`` [V] (``v_min``), PI reset, every past setpoint ``setpoint`` [m]."""
        self.pi.reset()
        self.state[:] = setpoint
        self.state[_HEAD] = 0.0
        self.state[_V_LAST] = self.coeffs[_V_MIN] if voltage is None else voltage

    @property
    def voltage(self):
        """Last drive voltage [V], where the next slew window is centred; set within the limits."""
        return float(self.state[_V_LAST])

    @voltage.setter
    def voltage(self, value):
        self.state[_V_LAST] = min(max(float(value), self.coeffs[_V_MIN]), self.coeffs[_V_MAX])

    def carry_state_from(self, old):
        """Continue from ``old``'s drive, setpoint history and PI, within these limits."""
        require_type(old, HybridControlLaw)
        self.state[:] = old.state
        self.voltage = old.voltage
        self.pi.carry_state_from(old.pi)

    @property
    def measurement_delay(self):
        """Age of the measurement relative to the newest setpoint [samples]."""
        return float(self.coeffs[_DELAY])

    def step(self, y_d, v_ff, y_m, measurement_valid=True):
        """Return the drive [V] for ``y_d``, ``y_m`` [m] and ``v_ff`` [V], within the limits."""
        return hybrid_step(self.state, self.coeffs, self.pi.state, self.pi.coeffs,
                           float(y_d), float(v_ff), float(y_m),
                           1.0 if measurement_valid else 0.0)
