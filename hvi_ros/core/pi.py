"""
PI feedback of the hybrid controller, eq. (20), with limits and anti-windup.

``u = v_ff + p e + I``, ``e`` in volts (eq. (21)), clamped inside the PI to
the limits and the sample's window; names, order and anti-windup follow
control_toolbox's ``Pid`` (docs/models.md).
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.choices import require_choice
from hvi_ros.core.stepper import ParamsRecord, require_type, state_value, Stepper
import numpy as np

__all__ = ['ANTIWINDUP_STRATEGIES', 'PIController', 'PIParams']

ANTIWINDUP_STRATEGIES = ('none', 'back_calculation', 'conditional_integration')
"""Accepted values of ``antiwindup_strategy``; the index is the kernel's code."""

_NONE, _BACK_CALCULATION, _CONDITIONAL = range(3)
_P, _I, _I_MIN, _I_MAX, _U_MIN, _U_MAX, _STRATEGY, _TRACKING, _DT = range(9)
_INTEGRAL, _COMMAND, _SATURATED, _ERROR = range(4)


@dataclass(frozen=True)
class PIParams(ParamsRecord):
    """
    Gains, limits and anti-windup of the PI controller, SI units.

    Parameters
    ----------
    p, i : float
        Proportional gain on the error in volts [-] and integral gain [1/s], >= 0.
    i_clamp_min, i_clamp_max, u_clamp_min, u_clamp_max : float, optional
        Limits of the integral and of the command, feedforward included [V]; may be infinite.
    antiwindup_strategy : str, optional
        One of :data:`ANTIWINDUP_STRATEGIES`.
    tracking_time_constant, dt : float, optional
        Back-calculation time constant, >= 0 (0 selects ``p / i``), and sample period [s].

    """

    p: float
    i: float
    i_clamp_min: float = -math.inf
    i_clamp_max: float = math.inf
    u_clamp_min: float = -math.inf
    u_clamp_max: float = math.inf
    antiwindup_strategy: str = 'back_calculation'
    tracking_time_constant: float = 0.0
    dt: float = 1e-4

    def __post_init__(self):
        """Check the values; raise ``ValueError`` with the reason."""
        for name in ('p', 'i', 'tracking_time_constant', 'dt'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f'{name} must be a finite number, got {value!r}')
            if value < 0.0:
                raise ValueError(f'{name} must be >= 0, got {value!r}')
        if self.dt == 0.0:
            raise ValueError('dt must be > 0 s, got 0')
        for low, high in (('i_clamp_min', 'i_clamp_max'), ('u_clamp_min', 'u_clamp_max')):
            for name in (low, high):
                value = getattr(self, name)
                if not isinstance(value, (int, float)) or math.isnan(value):
                    raise ValueError(f'{name} must be a number, got {value!r}')
            if getattr(self, low) > getattr(self, high):
                raise ValueError(f'need {low} <= {high}, got {getattr(self, low)!r} and '
                                 f'{getattr(self, high)!r}')
        require_choice('antiwindup_strategy', self.antiwindup_strategy, ANTIWINDUP_STRATEGIES)

    @property
    def effective_tracking_time_constant(self):
        """Back-calculation time constant in use, never below ``dt`` [s]."""
        tracking = self.tracking_time_constant
        if tracking == 0.0 and self.i > 0.0:
            tracking = self.p / self.i
        return max(tracking, self.dt)

    def coeffs(self):
        """Return the kernel's coefficients, the strategy as its index."""
        return np.array([self.p, self.i, self.i_clamp_min, self.i_clamp_max,
                         self.u_clamp_min, self.u_clamp_max,
                         ANTIWINDUP_STRATEGIES.index(self.antiwindup_strategy),
                         self.effective_tracking_time_constant, self.dt], dtype=float)


@njit
def pi_step(state, coeffs, error, feedforward, integrate, low, high):
    """Return the command in ``[low, high]``; integrate ``error`` unless ``integrate`` is 0.0."""
    if not (math.isfinite(error) and math.isfinite(feedforward)):
        return state[_COMMAND]
    u_min, u_max = coeffs[_U_MIN], coeffs[_U_MAX]
    low = min(max(low, u_min), u_max)
    high = max(min(high, u_max), u_min)
    integral = state[_INTEGRAL]
    unclamped = feedforward + coeffs[_P] * error + integral
    command = min(max(unclamped, low), high)
    excess = unclamped - command
    if integrate != 0.0:
        i_gain, dt = coeffs[_I], coeffs[_DT]
        strategy = coeffs[_STRATEGY]
        updated = integral
        if strategy == _BACK_CALCULATION:
            if i_gain != 0.0:
                updated = integral + dt * (i_gain * error - excess / coeffs[_TRACKING])
        elif strategy == _CONDITIONAL:
            if not (excess != 0.0 and error * excess > 0.0):
                updated = integral + dt * i_gain * error
        else:
            updated = integral + dt * i_gain * error
        # An overflowing step (huge error) is dropped rather than kept as inf.
        if math.isfinite(updated):
            state[_INTEGRAL] = min(max(updated, coeffs[_I_MIN]), coeffs[_I_MAX])
    state[_COMMAND] = command
    state[_SATURATED] = 1.0 if excess != 0.0 else 0.0
    state[_ERROR] = error
    return command


class PIController(Stepper):
    """PI controller stepped one sample at a time, built from :class:`PIParams`."""

    params_type = PIParams
    state_size = 4

    def reset(self, integral=0.0):
        """Set the integral term to ``integral`` [V], clamped, and the held command to it."""
        integral = float(integral)
        if not math.isfinite(integral):
            raise ValueError(f'integral must be finite, got {integral!r}')
        p = self.params
        integral = min(max(integral, p.i_clamp_min), p.i_clamp_max)
        self.state[:] = (integral, min(max(integral, p.u_clamp_min), p.u_clamp_max), 0.0, 0.0)

    integral = state_value(_INTEGRAL, 'Integral term [V].')
    command = state_value(_COMMAND, 'Last valid command [V].')
    error = state_value(_ERROR, 'Error of the last valid command; 0 if it did not integrate.')
    saturated = state_value(_SATURATED, 'Whether the last valid command was clamped to its '
                            'limits.', bool)

    def set_params(self, params):
        """Change gains and limits at run time; the integral absorbs a change of ``p``."""
        new = PIController(require_type(params, PIParams))
        new.carry_state_from(self)
        self.params, self.coeffs = new.params, new.coeffs
        self.state[:] = new.state

    def carry_state_from(self, old):
        """Continue from ``old`` with :meth:`set_params`'s bumpless transfer."""
        super().carry_state_from(old)
        p = self.params
        integral = self.integral + (old.params.p - p.p) * float(self.state[_ERROR])
        self.state[_INTEGRAL] = min(max(integral, p.i_clamp_min), p.i_clamp_max)
        self.state[_COMMAND] = min(max(self.command, p.u_clamp_min), p.u_clamp_max)

    def step(self, error, feedforward=0.0, integrate=True, low=-math.inf, high=math.inf):
        """Return the command [V] for ``error`` and ``feedforward`` [V], within ``[low, high]``."""
        return pi_step(self.state, self.coeffs, float(error), float(feedforward),
                       1.0 if integrate else 0.0, float(low), float(high))
