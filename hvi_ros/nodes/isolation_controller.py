"""
Isolation controller node: the example platform's outer vibration loop.

It stands for a platform's vibration controller, the loop above hvi_ros
(see :mod:`hvi_ros.core.isolation`). Subscribes ``floor_displacement`` [m]
(the base sensor; latest value). At ``sample_rate_hz``, in real time
(:mod:`hvi_ros.ros.sample_loop`), it publishes every leg's setpoint,
``<leg>/displacement_setpoint`` [m] for each namespace of ``legs``: the
leg's ``leg_rest_setpoints_m`` entry plus the command of
:class:`hvi_ros.core.isolation.IsolationLaw`, the measured floor predicted
``latency_s`` ahead and cancelled, within ``+-max_command_m``.

``mode`` (changeable live): ``active`` cancels the floor; ``passive`` holds
every leg at its rest setpoint, which leaves the payload to the passive
mounts. Until the first floor sample, and while the floor is older than
``floor_timeout_s``, the legs are held at rest too (logged once, reported on
``/diagnostics``). A change of ``mode``, ``latency_s`` or
``prediction_order`` restarts the prediction from the next floor sample.
"""

import sys
import time

from hvi_ros.core.isolation import IsolationLaw
from hvi_ros.core.prediction import MAX_PREDICTION_HORIZON, MAX_PREDICTION_ORDER
from hvi_ros.nodes.payload_simulator import EXAMPLE_LEGS
from hvi_ros.ros.health import DIAGNOSTICS, HealthReporter, OK, WARN
from hvi_ros.ros.input_guard import InputGuard
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import loop_specs, ParamSpec, REALTIME_ONLY
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS, subscription_qos
from hvi_ros.ros.sample_loop import SampleLoop
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.usage import loop_topic
from std_msgs.msg import Float64

__all__ = ['ISOLATION_MODES', 'IsolationController', 'NODE_NAME', 'PARAMETERS', 'TOPICS', 'main']

NODE_NAME = 'isolation_controller'

ISOLATION_MODES = ('active', 'passive')
"""``active``: cancel the floor; ``passive``: hold the legs at rest."""

_EXAMPLE_REST_M = 20e-6

PARAMETERS = (
    ParamSpec('mode', 'active', 'active: cancel the floor with the legs; passive: hold them at '
              'rest [-]', choices=ISOLATION_MODES),
    ParamSpec('legs', EXAMPLE_LEGS, 'Namespaces of the legs whose displacement_setpoint is '
              'commanded [-]', read_only=True),
    ParamSpec('leg_rest_setpoints_m', (_EXAMPLE_REST_M,) * len(EXAMPLE_LEGS),
              "Each leg's setpoint at rest, one per leg [m]"),
    ParamSpec('latency_s', 0.0, "Latency from a command to the legs' motion, across which the "
              f'floor is predicted; at most {MAX_PREDICTION_HORIZON:g} samples [s]', low=0.0),
    ParamSpec('prediction_order', 2, 'Degree of the polynomial that predicts the floor [-]',
              low=0, high=MAX_PREDICTION_ORDER),
    ParamSpec('max_command_m', 5e-6, 'Largest command about the rest setpoints [m], > 0',
              low=0.0),
    ParamSpec('floor_timeout_s', 0.1, 'Age beyond which the floor measurement is stale and the '
              'legs are held at rest [s], > 0', low=0.0),
    *loop_specs(REALTIME_ONLY, follow_clock=False),
)
"""Parameters of the node, SI units."""

TOPICS = (
    loop_topic('subscribes', 'floor_displacement', 'the latest value'),
    loop_topic('publishes', '<leg>/displacement_setpoint',
               "each leg's: its rest setpoint plus the isolation command"),
    DIAGNOSTICS,
)
"""Topics of the node, for its help text."""


def _build(values):
    if len(values['leg_rest_setpoints_m']) != len(values['legs']):
        raise ValueError(f'leg_rest_setpoints_m needs one entry per leg ({len(values["legs"])}),'
                         f' got {len(values["leg_rest_setpoints_m"])}')
    if not all(leg.startswith('/') for leg in values['legs']):
        raise ValueError(f'legs must list absolute namespaces, got {values["legs"]!r}')
    if values['floor_timeout_s'] <= 0.0:
        raise ValueError(f'floor_timeout_s must be > 0 s, got {values["floor_timeout_s"]!r}')
    return IsolationLaw(values['latency_s'] * values['sample_rate_hz'],
                        values['prediction_order'], values['max_command_m'])


class IsolationController(ParameterNode):
    """The outer loop that commands every leg's setpoint."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _build, **kwargs)
        values = self._node_parameters.values
        self._law = self._node_parameters.candidate
        self._guard = InputGuard('floor_displacement', self.get_logger())
        self._received_ns = None
        self._holding = True
        self._samples = 0
        self._command = 0.0
        self._outputs = [Float64() for _ in values['legs']]
        self._publishers_of_legs = [
            self.create_publisher(Float64, f'{leg}/displacement_setpoint', LOOP_PUBLISHER_QOS)
            for leg in values['legs']]
        self.create_subscription(Float64, 'floor_displacement', self._on_floor,
                                 subscription_qos('realtime'))
        schedule_node(self, values)
        self._sampling = SampleLoop(self, values['sample_rate_hz'], self._on_sample)
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)

    def _apply(self, candidate, changed):
        if changed & {'mode', 'latency_s', 'prediction_order', 'max_command_m'}:
            self._law = candidate

    def _on_floor(self, msg):
        self._guard.check(msg.data)
        if not self._guard.in_burst:
            self._received_ns = time.monotonic_ns()

    def _on_sample(self, index, now_ns):
        values = self._node_parameters.values
        fresh = (self._received_ns is not None
                 and now_ns - self._received_ns <= values['floor_timeout_s'] * 1e9)
        if fresh != (not self._holding):
            self._holding = not fresh
            self._law.reset()
            if self._holding:
                self.get_logger().warning('floor measurement stale: legs held at rest')
            else:
                self.get_logger().info('floor measurement fresh')
        self._command = (self._law.step(self._guard.last_good)
                         if fresh and values['mode'] == 'active' else 0.0)
        for rest, output, publisher in zip(values['leg_rest_setpoints_m'], self._outputs,
                                           self._publishers_of_legs):
            output.data = rest + self._command
            publisher.publish(output)
        self._samples += 1

    def _health(self):
        values = self._node_parameters.values
        report = {'mode': values['mode'], 'latency_s': values['latency_s'],
                  'samples': self._samples, 'command [m]': self._command,
                  **self._sampling.grid.items(), **self._guard.items()}
        if self._holding:
            return WARN, 'no fresh floor measurement: legs held at rest', report
        return OK, 'running', report


main = node_main(IsolationController, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
