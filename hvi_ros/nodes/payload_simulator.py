"""
Payload simulator node: the floor, the passive mounts and the payload of the example platform.

A model (see :mod:`hvi_ros.core.isolation`): the floor moves the
platform's base by a sum of tones (``floor_amplitudes_m`` at
``floor_frequencies_hz``); the legs listed in ``legs`` stand on it, and
the payload sees, through its passive mounts
(:class:`hvi_ros.core.isolation.PassiveStage`, ``natural_frequency_hz``,
``damping_ratio``), the floor plus the mean of the legs' extensions.

Subscribes each leg's ``<leg>/displacement`` [m] (std_msgs/Float64, the
stack's true output; latest value held). Publishes, at ``sample_rate_hz``
in real time (:mod:`hvi_ros.ros.sample_loop`), ``floor_displacement`` [m]
(a base sensor: the floor, with ``floor_noise_rms_m`` of white noise) and
``payload_displacement`` [m] (a payload sensor: the payload, with
``payload_noise_rms_m``). The floor's time is ``k / sample_rate_hz`` at
sample ``k`` of the sample clock, counted from the first sample after every
leg has published; the mounts are stepped once per sample period, missed
deadlines included (with the legs as last heard), so the payload keeps the
floor's time. Nothing is published before every leg has; a non-finite leg
displacement is rejected (the last good one is held).
"""

import math
import sys

from hvi_ros.core.isolation import PassiveStage, PassiveStageParams
from hvi_ros.core.references import multisine
from hvi_ros.ros.health import DIAGNOSTICS, HealthReporter, OK, WARN
from hvi_ros.ros.input_guard import InputGuard
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import loop_specs, ParamSpec, REALTIME_ONLY
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS, subscription_qos
from hvi_ros.ros.sample_loop import SampleLoop
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.usage import loop_topic
import numpy as np
from std_msgs.msg import Float64

__all__ = ['NODE_NAME', 'PARAMETERS', 'TOPICS', 'PayloadSimulator', 'main']

NODE_NAME = 'payload_simulator'

EXAMPLE_LEGS = ('/leg_a', '/leg_b', '/leg_c')
"""Namespaces of the example platform's legs."""

PARAMETERS = (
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
"""Parameters of the node, SI units."""

TOPICS = (
    loop_topic('subscribes', '<leg>/displacement', "each leg's, the latest value held"),
    loop_topic('publishes', 'floor_displacement', 'with floor_noise_rms_m of noise'),
    loop_topic('publishes', 'payload_displacement', 'with payload_noise_rms_m of noise'),
    DIAGNOSTICS,
)
"""Topics of the node, for its help text."""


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


class PayloadSimulator(ParameterNode):
    """The floor, the passive mounts and the payload, with their two sensors."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _build, **kwargs)
        values = self._node_parameters.values
        self._stage = PassiveStage(self._node_parameters.candidate)
        self._tones = (values['floor_amplitudes_m'], values['floor_frequencies_hz'])
        self._noise = (values['floor_noise_rms_m'], values['payload_noise_rms_m'])
        self._rng = np.random.default_rng(values['seed'])
        logger = self.get_logger()
        self._leg_guards = [InputGuard(f'{leg}/displacement', logger) for leg in values['legs']]
        self._first = None
        self._last = None
        self._samples = 0
        self._floor_output, self._payload_output = Float64(), Float64()
        self._floor_publisher = self.create_publisher(Float64, 'floor_displacement',
                                                      LOOP_PUBLISHER_QOS)
        self._payload_publisher = self.create_publisher(Float64, 'payload_displacement',
                                                        LOOP_PUBLISHER_QOS)
        for guard in self._leg_guards:
            self.create_subscription(Float64, guard.name,
                                     lambda msg, guard=guard: guard.check(msg.data),
                                     subscription_qos('realtime'))
        schedule_node(self, values)
        self._sampling = SampleLoop(self, values['sample_rate_hz'], self._on_sample)
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)

    def _floor(self, index):
        amplitudes, frequencies = self._tones
        return float(multisine((index - self._first) * self._sampling.grid.period_ns * 1e-9,
                               amplitudes, frequencies))

    def _on_sample(self, index, now_ns):
        legs = [guard.last_good for guard in self._leg_guards]
        if not all(math.isfinite(value) for value in legs):
            return  # a leg has not published yet
        base = sum(legs) / len(legs)
        if self._first is None:
            self._first = self._last = index
            self._stage.reset(self._floor(index) + base)
            self.get_logger().info('every leg is publishing: the floor starts moving')
        # The mounts move on through missed deadlines, the legs as last heard.
        for missed in range(self._last + 1, index):
            self._stage.step(self._floor(missed) + base)
        self._last = index
        floor = self._floor(index)
        payload = self._stage.step(floor + base)
        floor_noise, payload_noise = self._noise
        self._floor_output.data = floor + floor_noise * self._rng.standard_normal()
        self._payload_output.data = payload + payload_noise * self._rng.standard_normal()
        self._floor_publisher.publish(self._floor_output)
        self._payload_publisher.publish(self._payload_output)
        self._samples += 1

    def _health(self):
        values = {'samples': self._samples, **self._sampling.grid.items()}
        for guard in self._leg_guards:
            values.update(guard.items())
        waiting = [guard.name for guard in self._leg_guards if not math.isfinite(guard.last_good)]
        if waiting:
            return WARN, 'waiting for ' + ', '.join(waiting), values
        bursts = [f'rejecting {guard.name}' for guard in self._leg_guards if guard.in_burst]
        return (WARN, '; '.join(bursts), values) if bursts else (OK, 'running', values)


main = node_main(PayloadSimulator, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
