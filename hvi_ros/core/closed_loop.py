"""
Offline closed loop: plant, sensor, feedforward and control law in one run.

One sample ``k`` runs the same kernels in the same order as the ROS graph in
lockstep:

1. the reference gives the setpoint ``y_d[k]``;
2. the feedforward compensator turns it into ``v_ff[k]``;
3. the sensor measures the plant output ``y[k]`` as ``y_m[k]``;
4. the control law returns the drive voltage ``v[k]``;
5. the plant holds ``v[k]`` over the interval and returns ``y[k + 1]``.

The result keeps ``y_a[k] = y[k + 1]``: the output at the end of the interval
whose command was computed for ``y_d[k]``. Metrics compare ``y_a`` with
``y_d`` sample by sample, so the loop's one-sample transport delay, which no
controller can remove, is not counted as hysteresis error.
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.controller import hybrid_step, HybridControlLaw
from hvi_ros.core.feedforward import (
    inverse_feedforward_step, InverseFeedforward, paper_feedforward_step, PaperFeedforward,
)
from hvi_ros.core.metrics import summarize
from hvi_ros.core.plant import PiezoPlant, plant_step
from hvi_ros.core.sensor import CapacitiveSensor, sensor_step
import numpy as np

__all__ = [
    'ClosedLoopResult', 'FEEDFORWARD_METHODS', 'LoopElements', 'build_loop', 'run_closed_loop',
]

FEEDFORWARD_METHODS = ('none', 'paper', 'inverse')
"""Feedforward compensators, in the order of their codes in the kernel."""


@njit
def _run(y_d, disturbance, noise, plant_state, plant_coeffs, sensor_state, sensor_coeffs,
         ff_code, ff_state, ff_coeffs, law_state, law_coeffs, pi_state, pi_coeffs,
         out_y, out_y_m, out_v, out_v_ff):
    y = plant_state[3]
    for k in range(y_d.shape[0]):
        if ff_code == 1:
            v_ff = paper_feedforward_step(ff_state, ff_coeffs, y_d[k])
        elif ff_code == 2:
            v_ff = inverse_feedforward_step(ff_state, ff_coeffs, y_d[k])
        else:
            v_ff = math.nan
        y_m = sensor_step(sensor_state, sensor_coeffs, y, noise[k])
        v = hybrid_step(law_state, law_coeffs, pi_state, pi_coeffs, y_d[k], v_ff, y_m, 1.0)
        y = plant_step(plant_state, plant_coeffs, v, disturbance[k])
        out_y[k] = y
        out_y_m[k] = y_m
        out_v[k] = v
        out_v_ff[k] = v_ff


@dataclass
class LoopElements:
    """
    The step objects of one loop, as the ROS nodes hold them.

    Parameters
    ----------
    plant : PiezoPlant
        Simulated plant.
    sensor : CapacitiveSensor
        Displacement sensor.
    feedforward : PaperFeedforward or InverseFeedforward or None
        Compensator, None for none.
    law : HybridControlLaw
        Control law.

    """

    plant: PiezoPlant
    sensor: CapacitiveSensor
    feedforward: object
    law: HybridControlLaw


def build_loop(plant_params, sensor_params, model, pi_params, feedforward='inverse',
               mode='hybrid', v_start=None, setpoint_delay=1, max_slew_rate=0.0):
    """
    Build the step objects of a loop, at rest at a starting voltage.

    Parameters
    ----------
    plant_params : PlantParams
        The simulated plant (its hysteresis is the truth).
    sensor_params : SensorParams
        The sensor.
    model : BoucWenParams
        The controller's (identified) model.
    pi_params : PIParams
        PI gains and limits.
    feedforward : str, optional
        One of ``FEEDFORWARD_METHODS``.
    mode : str, optional
        Control mode, one of ``CONTROL_MODES``.
    v_start : float, optional
        Voltage everything rests at before the first sample [V]; defaults
        to the plant's ``v_min``.
    setpoint_delay : int, optional
        See :class:`HybridControlLaw`.
    max_slew_rate : float, optional
        See :class:`HybridControlLaw` [V/s].

    Returns
    -------
    LoopElements
        Plant, sensor, feedforward and law, reset.

    Raises
    ------
    ValueError
        If the feedforward method is unknown or a part refuses its values.

    """
    if feedforward not in FEEDFORWARD_METHODS:
        raise ValueError(f'feedforward must be one of {", ".join(FEEDFORWARD_METHODS)}, '
                         f'got {feedforward!r}')
    v_min, v_max = plant_params.v_min, plant_params.v_max
    v_start = v_min if v_start is None else float(v_start)
    plant = PiezoPlant(plant_params)
    plant.reset(v_start)
    sensor = CapacitiveSensor(sensor_params)
    sensor.reset(plant.state[3])
    compensator = {'none': None, 'paper': PaperFeedforward,
                   'inverse': InverseFeedforward}[feedforward]
    if compensator is not None:
        compensator = compensator(model, v_min, v_max)
        compensator.reset(v=v_start)
    law = HybridControlLaw(mode, model.k_v, pi_params, v_min, v_max, model.y0,
                           max_slew_rate=max_slew_rate, setpoint_delay=setpoint_delay)
    y_rest = model.k_v * v_start + model.y0
    law.reset(voltage=v_start, setpoint=y_rest)
    if mode == 'pi':
        # Pure PI: the integral carries the whole drive, so it starts there.
        law.pi.reset(integral=v_start)
    return LoopElements(plant, sensor, compensator, law)


@dataclass
class ClosedLoopResult:
    """
    Time series of one closed-loop run.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s].
    y_d : numpy.ndarray
        Setpoint [m].
    y_a : numpy.ndarray
        True output at the end of each sample's interval [m].
    y_m : numpy.ndarray
        Measured displacement used by the law at each sample [m].
    v : numpy.ndarray
        Drive voltage [V].
    v_ff : numpy.ndarray
        Feedforward voltage [V] (NaN without feedforward).

    """

    t: np.ndarray
    y_d: np.ndarray
    y_a: np.ndarray
    y_m: np.ndarray
    v: np.ndarray
    v_ff: np.ndarray

    def metrics(self, settle_time=0.0):
        """
        Return the paper's metrics after a settling time.

        Parameters
        ----------
        settle_time : float, optional
            Samples before this time [s] are left out.

        Returns
        -------
        dict
            ``max_error_m``, ``nonlinearity_pct``, ``rms_error_m`` and
            ``hysteresis_width_m`` (of ``y_a`` against ``v``).

        """
        keep = self.t >= settle_time
        return summarize(self.y_d[keep], self.y_a[keep], v=self.v[keep])


def run_closed_loop(elements, y_d, dt, disturbance=None, noise=None):
    """
    Run a loop over a setpoint sequence with the compiled kernels.

    The step objects in ``elements`` are advanced, exactly as stepping them
    one sample at a time would.

    Parameters
    ----------
    elements : LoopElements
        The loop, from :func:`build_loop`.
    y_d : array_like
        Setpoint at each sample [m].
    dt : float
        Sample period [s], for the time axis.
    disturbance : array_like, optional
        Displacement added to the plant output at each sample [m].
    noise : array_like, optional
        Standard normal draws of the sensor, one per sample; by default
        drawn from the sensor's own generator, as stepping it would.

    Returns
    -------
    ClosedLoopResult
        The run's time series.

    """
    y_d = np.ascontiguousarray(y_d, dtype=float)
    count = y_d.size
    disturbance = (np.zeros(count) if disturbance is None
                   else np.ascontiguousarray(disturbance, dtype=float))
    if noise is None:
        noise = elements.sensor.draw_noise(count)
    noise = np.ascontiguousarray(noise, dtype=float)
    if disturbance.size != count or noise.size != count:
        raise ValueError('disturbance and noise need one value per setpoint sample')
    ff = elements.feedforward
    ff_code = 0 if ff is None else (1 if isinstance(ff, PaperFeedforward) else 2)
    ff_state = np.zeros(3) if ff is None else ff.state
    ff_coeffs = np.zeros(9) if ff is None else ff.coeffs
    out = [np.empty(count) for _ in range(4)]
    law = elements.law
    _run(y_d, disturbance, noise, elements.plant.state, elements.plant.coeffs,
         elements.sensor.state, elements.sensor.coeffs, ff_code, ff_state, ff_coeffs,
         law.state, law.coeffs, law.pi.state, law.pi.coeffs, *out)
    return ClosedLoopResult(np.arange(count) * dt, y_d, *out)
