"""
Payload simulator node: the floor, the passive mounts and the payload of the example platform.

The floor moves the base by a sum of tones; the payload sees, through its passive mounts
(:class:`hvi_ros.core.isolation.PassiveStage`), the floor plus the mean of the legs'
extensions. docs/ros.md describes the platform, docs/nodes.md the parameters and topics.
"""

import math
import sys

from hvi_ros.core.isolation import PassiveStage, PassiveStageParams
from hvi_ros.core.references import multisine
from hvi_ros.ros.parameters import loop_specs, ParamSpec, REALTIME_ONLY
from hvi_ros.ros.stage import In, Out, Stage, stage_main
import numpy as np

__all__ = ['EXAMPLE_LEGS', 'PayloadSimulator', 'main']

EXAMPLE_LEGS = ('/leg_a', '/leg_b', '/leg_c')
"""Namespaces of the example platform's legs."""

_PARAMETERS = (
    ParamSpec('legs', EXAMPLE_LEGS, 'Namespaces of the legs under the payload; their '
              '<leg>/displacement is subscribed [-]', read_only=True),
    ParamSpec('natural_frequency_hz', 2.0, 'Natural frequency of the payload on its passive '
              'mounts [Hz], > 0', low=0.0, read_only=True),
    ParamSpec('damping_ratio', 0.1, 'Damping ratio of the passive mounts [-]', low=0.0,
              read_only=True),
    ParamSpec('floor_amplitudes_m', (0.5e-6, 0.5e-6, 0.5e-6, 0.5e-6),
              'Amplitude of each tone of the floor vibration [m]', read_only=True),
    ParamSpec('floor_frequencies_hz', (0.5, 1.0, 2.0, 4.0),
              'Frequency of each tone of the floor vibration [Hz], > 0', read_only=True),
    ParamSpec('floor_noise_rms_m', 1e-9, 'White noise of the base sensor [m]', low=0.0,
              read_only=True),
    ParamSpec('payload_noise_rms_m', 1e-9, 'White noise of the payload sensor [m]', low=0.0,
              read_only=True),
    ParamSpec('seed', 0, "Seed of the sensors' noise [-]", low=0, read_only=True),
    *loop_specs(REALTIME_ONLY, follow_clock=False),
)


def _build(values):
    amplitudes, frequencies = values['floor_amplitudes_m'], values['floor_frequencies_hz']
    if len(amplitudes) != len(frequencies) or not amplitudes:
        raise ValueError('floor_amplitudes_m and floor_frequencies_hz need one entry per tone, '
                         f'got {len(amplitudes)} and {len(frequencies)}')
    if min(frequencies) <= 0.0 or min(amplitudes) < 0.0:
        raise ValueError('floor tones need frequencies > 0 Hz and amplitudes >= 0 m')
    if not values['legs'] or not all(leg.startswith('/') for leg in values['legs']):
        raise ValueError(f'legs must list absolute namespaces, got {values["legs"]!r}')
    return PassiveStageParams(values['natural_frequency_hz'], values['damping_ratio'],
                              1.0 / values['sample_rate_hz'])


class PayloadSimulator(Stage):
    """The floor, the passive mounts and the payload, with their two sensors."""

    name = 'payload_simulator'
    params = _PARAMETERS
    inputs = (In('<leg>/displacement', "each leg's, the latest value held", aligned=False),)
    outputs = (Out('floor_displacement', 'with floor_noise_rms_m of noise'),
               Out('payload_displacement', 'with payload_noise_rms_m of noise'))

    def stage_inputs(self, values):
        return tuple(In(f'{leg}/displacement', aligned=False) for leg in values['legs'])

    @staticmethod
    def configure(values):
        return PassiveStage(_build(values))

    def activate(self, stage, held):
        values = self.values
        self._rng = np.random.default_rng(values['seed'])
        self._first = self._last = None

    def _floor(self, index):
        values = self.values
        t = (index - self._first) * self._sampling.grid.period_ns * 1e-9
        return float(multisine(t, values['floor_amplitudes_m'], values['floor_frequencies_hz']))

    def update(self, stage, x):
        legs = list(x.values.values())
        if not all(math.isfinite(value) for value in legs):
            return None  # a leg has not published yet
        base = sum(legs) / len(legs)
        if self._first is None:
            self._first = self._last = x.index
            stage.reset(self._floor(x.index) + base)
            self.get_logger().info('every leg is publishing: the floor starts moving')
        # The mounts move on through missed deadlines, the legs as last heard.
        for missed in range(self._last + 1, x.index):
            stage.step(self._floor(missed) + base)
        self._last = x.index
        floor = self._floor(x.index)
        payload = stage.step(floor + base)
        values = self.values
        return (floor + values['floor_noise_rms_m'] * self._rng.standard_normal(),
                payload + values['payload_noise_rms_m'] * self._rng.standard_normal())

    def health_items(self, stage):
        waiting = [spec.topic for spec in self._inputs
                   if not math.isfinite(self.latest[spec.topic])]
        return ['waiting for ' + ', '.join(waiting)] if waiting else [], {}


main = stage_main(PayloadSimulator)


if __name__ == '__main__':
    sys.exit(main())
