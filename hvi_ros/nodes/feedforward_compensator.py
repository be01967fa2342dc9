"""
Feedforward hysteresis compensator node.

Subscribes ``displacement_setpoint`` [m] (or, with ``preview``,
``displacement_setpoint_preview``) and publishes
``feedforward_voltage`` [V] (std_msgs/Float64), one output per input in
either time mode. ``method`` selects the compensator of
:mod:`hvi_ros.core.feedforward`:

* ``inverse`` (default): the exact inverse of the identified Bouc-Wen model.
  It exists only if the model's loop is monotone over ``[v_min, v_max]``;
  a set that is not (the paper's printed one, for instance) is refused with
  the reason, at start-up and at run time;
* ``paper``: the paper's observer, eq. (18) with the errata fixed.

The drive computed from a setpoint shows in the output only after the loop's
delay, so the compensator inverts the setpoint of the instant the drive
takes effect (:mod:`hvi_ros.core.prediction`): a polynomial of degree
``prediction_order`` through the last setpoints, extrapolated
``prediction_samples`` ahead in lockstep, or ``prediction_horizon_s`` in
real time (converted at ``sample_rate_hz``, the rate of the setpoints). The
default horizon, one sample, is the lockstep transport delay; the plant's
own dynamics change it (0.72 samples for the calibrated plant, as the
experiment identifies it from a step run). A horizon of 0 inverts each
setpoint as it comes. With ``preview`` true the compensator subscribes
``displacement_setpoint_preview`` instead, the setpoint at the horizon from
a source that knows its trajectory (the reference generator with
``publish_preview``), and inverts it as it is.

A change of the model, the limits, the method or the prediction while
running rebuilds the compensator from the last voltage, hysteretic state
and setpoint history, so the output does not restart from rest.

The model starts at rest at ``initial_voltage`` with the hysteretic state
``z0`` (0 unless a parameter file of ``hvi-identify`` gives it).

Input checks (:class:`hvi_ros.ros.input_guard.InputGuard`, logged once
per burst, counted in the health report on ``/diagnostics``): a
non-finite setpoint is replaced by the last good one (the rest position
``k_v * initial_voltage + y0 + z0`` at first), and an output is still published
for it. A setpoint outside the linear reach ``y0 + k_v [v_min, v_max]`` is
used as it is and counted; the compensator's output stays within
``[v_min, v_max]`` (outputs at a limit are counted as saturated).
"""

import math
import sys

from hvi_ros.core.bouc_wen import BoucWenParams
from hvi_ros.core.feedforward import InverseFeedforward, PaperFeedforward
from hvi_ros.core.prediction import MAX_PREDICTION_ORDER
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT
from hvi_ros.ros.health import DIAGNOSTICS, HealthReporter, OK, WARN
from hvi_ros.ros.input_guard import InputGuard
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import (
    bouc_wen_specs, check_initial_voltage, check_voltage_limits, horizon_samples, horizon_specs,
    initial_state_spec, initial_voltage_spec, loop_specs, ParamSpec, voltage_limit_specs,
)
from hvi_ros.ros.qos import subscription_qos
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import FOLLOWED_CLOCK
from hvi_ros.ros.usage import loop_topic
from std_msgs.msg import Float64

__all__ = [
    'FEEDFORWARD_CLASSES', 'FeedforwardCompensator', 'NODE_NAME', 'PARAMETERS', 'TOPICS', 'main',
]

NODE_NAME = 'feedforward_compensator'

FEEDFORWARD_CLASSES = {'inverse': InverseFeedforward, 'paper': PaperFeedforward}
"""Compensator class by ``method``."""

PARAMETERS = (
    ParamSpec('method', 'inverse', "Compensator: exact model inverse or the paper's "
              'observer (eq. 18) [-]', choices=tuple(FEEDFORWARD_CLASSES)),
    *bouc_wen_specs(CALIBRATED_HYSTERESIS, 'identified model'),
    *voltage_limit_specs(CALIBRATED_PLANT.v_min, CALIBRATED_PLANT.v_max, 'feedforward'),
    *horizon_specs('prediction', 'how far ahead of each setpoint the one to invert is '
                   'predicted, the delay from a drive to the output'),
    ParamSpec('prediction_order', 2,
              'Degree of the polynomial through the last setpoints that predicts them [-]',
              low=0, high=MAX_PREDICTION_ORDER),
    ParamSpec('preview', False,
              'Invert displacement_setpoint_preview, the setpoint at the horizon from the '
              'source, instead of predicting it [-]', read_only=True),
    initial_voltage_spec(),
    initial_state_spec('identified model'),
    *loop_specs(),
)
"""Parameters of the node, SI units."""

TOPICS = (
    loop_topic('subscribes', 'displacement_setpoint',
               'with preview, displacement_setpoint_preview instead'),
    loop_topic('publishes', 'feedforward_voltage', 'one per setpoint'),
    FOLLOWED_CLOCK,
    DIAGNOSTICS,
)
"""Topics of the node, for its help text."""


def _build(values):
    check_voltage_limits(values)
    return FEEDFORWARD_CLASSES[values['method']](
        BoucWenParams.from_dict(values), values['v_min'], values['v_max'],
        prediction_samples=horizon_samples(values, 'prediction'),
        prediction_order=values['prediction_order'])


class FeedforwardCompensator(ParameterNode):
    """The feedforward compensator of the loop."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _build, check_initial_voltage, **kwargs)
        self._start()

    def _start(self):
        values = self._node_parameters.values
        self._set_up(self.create_publisher)
        self._rest(values['initial_voltage'])
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)

    def _set_up(self, create_publisher):
        """Build the compensator, the input check and the topics from the loaded parameters."""
        values = self._node_parameters.values
        schedule_node(self, values)
        self._compensator = self._node_parameters.candidate
        self._preview = values['preview']
        topic = 'displacement_setpoint_preview' if self._preview else 'displacement_setpoint'
        self._guard = InputGuard(
            topic, self.get_logger(),
            initial=values['k_v'] * values['initial_voltage'] + values['y0'] + values['z0'],
            out_of_range='pass')
        self._set_limits(values)
        self._samples = 0
        self._saturated = 0
        self._output = Float64()
        self._publisher = self._create_loop_output('feedforward_voltage', create_publisher)
        self._setpoint_subscription = self.create_subscription(
            Float64, topic, self._on_setpoint, subscription_qos(values['time_mode']))

    def _rest(self, voltage):
        """Put the compensator at rest at a voltage, in the initial state ``z0``."""
        self._compensator.reset(v=voltage, z=self._node_parameters.values['z0'])

    def _set_limits(self, values):
        k_v, y0, v_min, v_max = values['k_v'], values['y0'], values['v_min'], values['v_max']
        self._limits = (v_min, v_max)
        self._guard.set_range(y0 + k_v * v_min, y0 + k_v * v_max)

    def _health(self):
        values = {'method': self._node_parameters.values['method'],
                  'time_mode': self._node_parameters.values['time_mode'],
                  'samples': self._samples, **self._guard.items(),
                  'saturated samples': self._saturated,
                  'saturated fraction': self._saturated / max(self._samples, 1)}
        if self._guard.in_burst:
            return WARN, f'rejecting {self._guard.name}', values
        return OK, 'running', values

    def _apply(self, candidate, changed):
        old = self._compensator
        if type(candidate) is type(old):
            candidate.state[:] = old.state
        else:
            candidate.reset(v=old.voltage, z=float(old.state[1]))
        candidate.predictor.state[:] = old.predictor.state
        self._compensator = candidate
        self._set_limits(self._node_parameters.values)

    def _on_setpoint(self, msg):
        self._publish(self._feedforward(self._guard.check(msg.data)))

    def _feedforward(self, setpoint):
        return self._compensator.step(setpoint, setpoint if self._preview else math.nan)

    def _publish(self, voltage):
        self._samples += 1
        v_min, v_max = self._limits
        if not v_min < voltage < v_max:
            self._saturated += 1
        self._output.data = voltage
        self._publisher.publish(self._output)


main = node_main(FeedforwardCompensator, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
