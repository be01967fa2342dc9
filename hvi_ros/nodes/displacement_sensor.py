"""
Capacitive displacement sensor node: ``measured_displacement`` from the true ``displacement``.

Low-pass, offset, noise, range and resolution of :class:`hvi_ros.core.sensor.CapacitiveSensor`;
the first good sample settles the filter, as the offline loop starts. docs/nodes.md lists
its parameters and topics.
"""

import math
import sys

from hvi_ros.core.presets import DEFAULT_SENSOR
from hvi_ros.core.sensor import CapacitiveSensor, SensorParams
from hvi_ros.ros.parameters import loop_specs, quantity_specs
from hvi_ros.ros.stage import In, Out, Stage, stage_main

__all__ = ['DisplacementSensor', 'main']

_SENSOR_FIELDS = ('noise_rms_m', 'resolution_m', 'bandwidth_hz', 'offset_m', 'range_min_m',
                  'range_max_m', 'seed')


class DisplacementSensor(Stage):
    """The simulated displacement sensor."""

    name = 'displacement_sensor'
    params = (
        *quantity_specs(DEFAULT_SENSOR, _SENSOR_FIELDS, read_only=('seed',)),
        *loop_specs(),
    )
    inputs = (In('displacement', 'the trigger of triggered timing', trigger=True),)
    outputs = (Out('measured_displacement',
                   'filtered, offset, noisy, quantized, within the range'),)

    def __init__(self, **kwargs):
        self._settled = False
        self._clamped = 0
        super().__init__(**kwargs)

    @staticmethod
    def configure(values):
        return CapacitiveSensor(SensorParams(
            **{name: values[name] for name in _SENSOR_FIELDS},
            dt=1.0 / values['sample_rate_hz']))

    def update(self, sensor, x):
        y_true = x['displacement']
        if not self._settled:
            if math.isfinite(y_true):
                sensor.reset(y_true)
                self._settled = True
            elif not self._lockstep:
                return None  # nothing measured before the first displacement
        y_m = sensor.step(y_true)
        self._clamped += sensor.saturated
        return y_m

    def health_items(self, sensor):
        return [], {'readings at the range limit': self._clamped,
                    'saturated fraction': self._clamped / max(self._samples, 1)}


main = stage_main(DisplacementSensor)


if __name__ == '__main__':
    sys.exit(main())
