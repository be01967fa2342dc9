"""
Capacitive displacement sensor node.

Subscribes ``displacement`` [m], the true plant output, and publishes
``measured_displacement`` [m] through
:class:`hvi_ros.core.sensor.CapacitiveSensor` (low-pass, offset, noise,
range, resolution; std_msgs/Float64).

Lockstep: one measurement per displacement message. The first message
settles the filter at its value before it is measured, as
:func:`hvi_ros.core.closed_loop.build_loop` does. Real time: a timer at
``sample_rate_hz`` measures the latest displacement (nothing is published
before the first one arrives).

The noise generator is seeded with ``seed`` and draws one value per
measurement, so a lockstep run repeats the offline loop's noise sequence.

Input checks (:class:`hvi_ros.ros.input_guard.InputGuard`, logged once
per burst, counted in the health report on ``/diagnostics``): a
non-finite displacement is replaced by the last good one (a lockstep
sample is still measured and published, so the loop goes on). A reading
clamped to the measuring range is counted as out of range.
"""

import math
import sys

from hvi_ros.core.presets import DEFAULT_SENSOR
from hvi_ros.core.sensor import CapacitiveSensor, SensorParams
from hvi_ros.ros.health import DIAGNOSTICS, HealthReporter, OK, WARN
from hvi_ros.ros.input_guard import InputGuard
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import loop_specs, quantity_specs, take_parameters
from hvi_ros.ros.qos import subscription_qos
from hvi_ros.ros.sample_loop import SampleLoop
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import FOLLOWED_CLOCK
from hvi_ros.ros.usage import loop_topic
from std_msgs.msg import Float64

__all__ = ['DisplacementSensor', 'NODE_NAME', 'PARAMETERS', 'TOPICS', 'main']

NODE_NAME = 'displacement_sensor'

_SENSOR_FIELDS = ('noise_rms_m', 'resolution_m', 'bandwidth_hz', 'offset_m', 'range_min_m',
                  'range_max_m', 'seed')

PARAMETERS = (
    *quantity_specs(DEFAULT_SENSOR, _SENSOR_FIELDS, read_only=('seed',)),
    *loop_specs(),
)
"""Parameters of the node, SI units."""

TOPICS = (
    loop_topic('subscribes', 'displacement'),
    loop_topic('publishes', 'measured_displacement',
               'filtered, offset, noisy, quantized, within the range'),
    FOLLOWED_CLOCK,
    DIAGNOSTICS,
)
"""Topics of the node, for its help text."""


def _build(values):
    return CapacitiveSensor(SensorParams(
        **{name: values[name] for name in _SENSOR_FIELDS}, dt=1.0 / values['sample_rate_hz']))


class DisplacementSensor(ParameterNode):
    """The simulated displacement sensor."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _build, **kwargs)
        values = self._node_parameters.values
        schedule_node(self, values)
        self._sensor = self._node_parameters.candidate
        self._settled = False
        self._latest = math.nan
        self._guard = InputGuard('displacement', self.get_logger())
        self._samples = 0
        self._clamped = 0
        self._output = Float64()
        time_mode = values['time_mode']
        self._publisher = self._create_loop_output('measured_displacement')
        lockstep = time_mode == 'lockstep'
        self.create_subscription(
            Float64, 'displacement', self._on_displacement_lockstep if lockstep
            else self._on_displacement, subscription_qos(time_mode))
        self._sampling = (None if lockstep
                          else SampleLoop(self, values['sample_rate_hz'], self._on_sample))
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)

    def _apply(self, candidate, changed):
        take_parameters(self._sensor, candidate)

    def _health(self):
        values = {'time_mode': 'realtime' if self._sampling else 'lockstep',
                  'samples': self._samples, **self._guard.items(),
                  'readings at the range limit': self._clamped,
                  'saturated fraction': self._clamped / max(self._samples, 1)}
        if self._sampling is not None:
            values.update(self._sampling.grid.items())
        if self._guard.in_burst:
            return WARN, 'rejecting displacement', values
        return OK, 'running', values

    def _measure(self, y_true):
        if not self._settled and math.isfinite(y_true):
            self._sensor.reset(y_true)
            self._settled = True
        self._output.data = self._sensor.step(y_true)
        self._samples += 1
        self._clamped += self._sensor.saturated
        self._publisher.publish(self._output)

    def _on_displacement_lockstep(self, msg):
        self._measure(self._guard.check(msg.data))

    def _on_displacement(self, msg):
        self._latest = self._guard.check(msg.data)

    def _on_sample(self, index, now_ns):
        if self._settled or math.isfinite(self._latest):
            self._measure(self._latest)


main = node_main(DisplacementSensor, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
