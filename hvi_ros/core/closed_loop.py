"""
Offline closed loop: plant, sensor, feedforward and control law in one compiled run.

A sample runs the kernels in the lockstep graph's order; every series is
of the sample's instant, as eqs. (22)-(23) pair them (docs/models.md).
"""

from dataclasses import dataclass
import math

from hvi_ros.core._jit import njit
from hvi_ros.core.choices import require_choice
from hvi_ros.core.controller import hybrid_step, HybridControlLaw
from hvi_ros.core.feedforward import (
    inverse_feedforward_step, InverseFeedforward, paper_feedforward_step, PaperFeedforward,
)
from hvi_ros.core.metrics import tracking_metrics
from hvi_ros.core.plant import PiezoPlant, plant_step
from hvi_ros.core.prediction import predicted_setpoint, SetpointPredictor
from hvi_ros.core.sensor import CapacitiveSensor, sensor_step
import numpy as np

__all__ = [
    'ClosedLoopResult', 'FEEDFORWARD_METHODS', 'LoopElements', 'build_loop', 'run_closed_loop',
]

FEEDFORWARD_METHODS = ('none', 'paper', 'inverse')
"""Feedforward compensators, in the order of their codes in the kernel."""


@njit
def _run(y_d, preview, disturbance, noise, plant_state, plant_coeffs, sensor_state,
         sensor_coeffs, ff_code, prediction_state, prediction_coeffs, ff_state, ff_coeffs,
         law_state, law_coeffs, pi_state, pi_coeffs, out_y, out_y_m, out_v, out_v_ff):
    y = plant_state[3]
    for k in range(y_d.shape[0]):
        v_ff = math.nan
        if ff_code != 0:
            target = predicted_setpoint(prediction_state, prediction_coeffs, y_d[k], preview[k])
            if ff_code == 1:
                v_ff = paper_feedforward_step(ff_state, ff_coeffs, target)
            else:
                v_ff = inverse_feedforward_step(ff_state, ff_coeffs, target)
        y_m = sensor_step(sensor_state, sensor_coeffs, y, noise[k])
        v = hybrid_step(law_state, law_coeffs, pi_state, pi_coeffs, y_d[k], v_ff, y_m, 1.0)
        out_y[k] = y
        out_y_m[k] = y_m
        out_v[k] = v
        out_v_ff[k] = v_ff
        y = plant_step(plant_state, plant_coeffs, v, disturbance[k])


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
        Compensator, if any.
    law : HybridControlLaw
        Control law.

    """

    plant: PiezoPlant
    sensor: CapacitiveSensor
    feedforward: object
    law: HybridControlLaw


def build_loop(plant_params, sensor_params, model, pi_params, feedforward='inverse',
               mode='hybrid', v_start=None, measurement_delay=0.0, max_slew_rate=0.0,
               prediction_samples=0.0, prediction_order=2, plant_z0=0.0, model_z0=0.0):
    """
    Build the step objects of a loop, at rest at a starting voltage.

    Parameters
    ----------
    plant_params, sensor_params : PlantParams, SensorParams
        The simulated plant (its hysteresis is the truth) and sensor.
    model, pi_params : BoucWenParams, PIParams
        The controller's identified model, and its PI gains and limits.
    feedforward, mode : str, optional
        One of ``FEEDFORWARD_METHODS`` and of ``CONTROL_MODES``.
    v_start : float, optional
        Rest voltage before the first sample [V]; the plant's ``v_min``.
    measurement_delay, max_slew_rate : float, optional
        As for :class:`HybridControlLaw` [samples, V/s].
    prediction_samples, prediction_order : float, int, optional
        As for :class:`InverseFeedforward`.
    plant_z0, model_z0 : float, optional
        Initial hysteretic state of the plant and of the compensator's model [m].

    Returns
    -------
    LoopElements
        Plant, sensor, feedforward and law, reset.

    """
    require_choice('feedforward', feedforward, FEEDFORWARD_METHODS)
    v_min, v_max = plant_params.v_min, plant_params.v_max
    v_start = v_min if v_start is None else float(v_start)
    plant = PiezoPlant(plant_params)
    plant.reset(v_start, plant_z0)
    sensor = CapacitiveSensor(sensor_params)
    sensor.reset(plant.state[3])
    compensator = {'none': None, 'paper': PaperFeedforward,
                   'inverse': InverseFeedforward}[feedforward]
    if compensator is not None:
        compensator = compensator(model, v_min, v_max, prediction_samples=prediction_samples,
                                  prediction_order=prediction_order)
        compensator.reset(v=v_start, z=model_z0)
    law = HybridControlLaw(mode, model.k_v, pi_params, v_min, v_max, model.y0,
                           max_slew_rate=max_slew_rate,
                           measurement_delay=measurement_delay)
    y_rest = model.k_v * v_start + model.y0
    law.reset(voltage=v_start, setpoint=y_rest)
    if mode == 'pi':
        # Pure PI: the integral carries the whole drive, so it starts there.
        law.pi.reset(integral=v_start)
    return LoopElements(plant, sensor, compensator, law)


@dataclass
class ClosedLoopResult:
    """
    Time series of one closed-loop run, all of each sample's instant.

    Parameters
    ----------
    t, y_d, y_a, y_m : numpy.ndarray
        Sample times [s]; setpoint, true output and its measurement [m].
    v, v_ff : numpy.ndarray
        Drive held over the next interval and feedforward (NaN if none) [V].

    """

    t: np.ndarray
    y_d: np.ndarray
    y_a: np.ndarray
    y_m: np.ndarray
    v: np.ndarray
    v_ff: np.ndarray

    def metrics(self, settle_time=0.0):
        """Return :func:`tracking_metrics` of the samples from ``settle_time`` [s] on."""
        keep = self.t >= settle_time
        return tracking_metrics(self.y_d[keep], self.y_a[keep], self.y_m[keep])


def run_closed_loop(elements, y_d, dt, disturbance=None, noise=None, preview=None):
    """
    Run a loop over a setpoint sequence, advancing its step objects as stepping would.

    Parameters
    ----------
    elements : LoopElements
        The loop, from :func:`build_loop`.
    y_d : array_like
        Setpoint of each sample [m].
    dt : float
        Sample period [s], for the time axis.
    disturbance : array_like, optional
        Displacement added to the plant's output [m].
    noise : array_like, optional
        The sensor's standard normal draws; by default its generator's.
    preview : array_like, optional
        Setpoint at the compensator's horizon where finite [m]; else predicted.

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
    preview = (np.full(count, math.nan) if preview is None
               else np.ascontiguousarray(preview, dtype=float))
    if disturbance.size != count or noise.size != count or preview.size != count:
        raise ValueError('disturbance, noise and preview need one value per setpoint sample')
    ff = elements.feedforward
    if ff is None:
        ff_code, predictor, ff_state, ff_coeffs = 0, SetpointPredictor(), np.zeros(3), np.zeros(9)
    else:
        ff_code = 1 if isinstance(ff, PaperFeedforward) else 2
        predictor, ff_state, ff_coeffs = ff.predictor, ff.state, ff.coeffs
    out = [np.empty(count) for _ in range(4)]
    law = elements.law
    _run(y_d, preview, disturbance, noise, elements.plant.state, elements.plant.coeffs,
         elements.sensor.state, elements.sensor.coeffs, ff_code, predictor.state,
         predictor.coeffs, ff_state, ff_coeffs, law.state, law.coeffs, law.pi.state,
         law.pi.coeffs, *out)
    return ClosedLoopResult(np.arange(count) * dt, y_d, *out)
