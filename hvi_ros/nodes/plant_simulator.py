"""
Simulated piezo plant node, and the time master of a lockstep graph.

The plant starts at rest at ``initial_voltage`` with the hysteretic state
``z0`` (0 unless a parameter file of ``hvi-identify`` gives it).

Subscribes ``drive_voltage`` [V] (std_msgs/Float64) and, optionally,
``disturbance`` [m] (the latest value is added to the output, 0 until one
arrives); publishes ``displacement`` [m], the true output of
:class:`hvi_ros.core.plant.PiezoPlant`.

Lockstep (default): the node publishes ``/clock`` (rosgraph_msgs/Clock) and
the output of sample 0, then advances exactly one sample per drive voltage
it receives and publishes the next clock and output. Sample ``k`` has the
time ``k / sample_rate_hz``. After the drive of the last of ``steps``
samples (0 = no limit) it logs the throughput and ignores further drive
voltages; the output that drive leads to would open a sample that is not
run, so it is not published, and every loop topic carries ``steps``
messages, as in real time. Start handshake: the first sample waits (if
``wait_for_subscribers``) until ``displacement`` has
``expected_displacement_subscribers`` matched subscriptions, ``/clock`` has
``expected_clock_subscribers`` and ``drive_voltage`` has a matched
publisher. The loop links between the other nodes need no wait: they are
transient local (see :mod:`hvi_ros.ros.qos`), so a sample published
before a link matched is delivered when it does. The counts are there for
observers outside the loop (a recorder, a test) that must see sample 0.

Real time: a timer at ``sample_rate_hz`` of the node clock applies the
latest drive voltage (``initial_voltage`` before the first).

Input checks (:class:`hvi_ros.ros.input_guard.InputGuard`, logged once
per burst, counted in the health report on ``/diagnostics``): a
non-finite drive voltage or disturbance is replaced by the last good one
(the drive starts from ``initial_voltage``, the disturbance from 0); a
drive voltage outside ``[v_min, v_max]`` is clamped by the amplifier and
counted as saturated. In lockstep a rejected drive voltage still advances
the plant by one sample, so the loop goes on.
"""

import sys
import time

from hvi_ros.core.bouc_wen import BoucWenParams
from hvi_ros.core.plant import PiezoPlant, PlantParams
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT
from hvi_ros.ros.health import DIAGNOSTICS, HealthReporter, OK, WARN
from hvi_ros.ros.input_guard import InputGuard
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import (
    bouc_wen_specs, check_initial_voltage, check_voltage_limits, initial_state_spec,
    initial_voltage_spec, loop_specs, ParamSpec, quantity_specs, take_parameters,
    voltage_limit_specs,
)
from hvi_ros.ros.qos import INPUT_QOS, publisher_qos, subscription_qos
from hvi_ros.ros.sample_loop import SampleLoop
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import CLOCK_TOPIC, steady_clock, step_time_ns
from hvi_ros.ros.usage import loop_topic, TopicSpec
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

__all__ = ['NODE_NAME', 'PARAMETERS', 'TOPICS', 'PlantSimulator', 'main']

NODE_NAME = 'plant_simulator'

_START_POLL_S = 0.01

_PLANT_FIELDS = ('natural_frequency_hz', 'damping_ratio', 'creep_gain', 'creep_time_constant_s')

PARAMETERS = (
    *bouc_wen_specs(CALIBRATED_HYSTERESIS, 'simulated stack (the truth)'),
    *voltage_limit_specs(CALIBRATED_PLANT.v_min, CALIBRATED_PLANT.v_max, 'amplifier output'),
    *quantity_specs(CALIBRATED_PLANT, _PLANT_FIELDS),
    initial_voltage_spec(),
    initial_state_spec('simulated stack'),
    ParamSpec('steps', 0, 'Samples to simulate before stopping; 0 = no limit [-]',
              low=0, read_only=True),
    ParamSpec('wait_for_subscribers', True,
              'Lockstep: hold sample 0 until the expected subscribers have matched [-]',
              read_only=True),
    ParamSpec('expected_displacement_subscribers', 1,
              'Lockstep start: matched subscriptions of displacement to wait for [-]',
              low=0, read_only=True),
    ParamSpec('expected_clock_subscribers', 1,
              'Lockstep start: matched subscriptions of /clock to wait for [-]',
              low=0, read_only=True),
    *loop_specs(follow_clock=False),
)
"""Parameters of the node, SI units."""

TOPICS = (
    loop_topic('subscribes', 'drive_voltage', 'lockstep: one sample per message'),
    loop_topic('subscribes', 'disturbance', 'the latest value held, 0 until one arrives'),
    loop_topic('publishes', 'displacement'),
    TopicSpec('publishes', CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock',
              'Lockstep: the simulated time, k / sample_rate_hz at sample k [s]'),
    DIAGNOSTICS,
)
"""Topics of the node, for its help text."""


def _build(values):
    check_voltage_limits(values)
    return PiezoPlant(PlantParams(
        hysteresis=BoucWenParams.from_dict(values), v_min=values['v_min'],
        v_max=values['v_max'], **{name: values[name] for name in _PLANT_FIELDS},
        dt=1.0 / values['sample_rate_hz']))


class PlantSimulator(ParameterNode):
    """The simulated plant; in lockstep also the time master."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _build, check_initial_voltage, **kwargs)
        values = self._node_parameters.values
        schedule_node(self, values)
        self._plant = self._node_parameters.candidate
        self._plant.reset(values['initial_voltage'], values['z0'])
        self._rate = values['sample_rate_hz']
        self._steps = values['steps']
        self._step = 0
        self._drive = self._plant.applied_voltage
        self._disturbance = 0.0
        self._running = False
        self._started_at = 0.0
        self._output = Float64()
        self._clock_msg = Clock()
        lockstep = values['time_mode'] == 'lockstep'
        logger = self.get_logger()
        self._drive_guard = InputGuard('drive_voltage', logger, initial=self._drive,
                                       low=values['v_min'], high=values['v_max'],
                                       out_of_range='clamp')
        self._disturbance_guard = InputGuard('disturbance', logger, initial=0.0)
        self._sampling = None
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)
        self._displacement_pub = self.create_publisher(Float64, 'displacement',
                                                       publisher_qos(values['time_mode']))
        self._drive_sub = self.create_subscription(
            Float64, 'drive_voltage', self._on_drive_lockstep if lockstep else self._on_drive,
            subscription_qos(values['time_mode']))
        self.create_subscription(Float64, 'disturbance', self._on_disturbance, INPUT_QOS)
        if not lockstep:
            self._started_at = time.perf_counter()
            self._sampling = SampleLoop(self, self._rate, self._on_sample)
            return
        self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, publisher_qos('lockstep'))
        self._expected = (values['expected_displacement_subscribers'],
                          values['expected_clock_subscribers'])
        if values['wait_for_subscribers']:
            self.get_logger().info(
                'waiting for %d displacement and %d clock subscriber(s) and a drive_voltage '
                'publisher' % self._expected)
            self._start_timer = self.create_timer(_START_POLL_S, self._try_start,
                                                  clock=steady_clock())
        else:
            self._start()

    def _apply(self, candidate, changed):
        take_parameters(self._plant, candidate)
        values = self._node_parameters.values
        self._drive_guard.set_range(values['v_min'], values['v_max'])

    def _health(self):
        guards = (self._drive_guard, self._disturbance_guard)
        realtime = self._sampling is not None
        values = {'time_mode': 'realtime' if realtime else 'lockstep',
                  'running': self._running or realtime, 'samples': self._step}
        for guard in guards:
            values.update(guard.items())
        values['saturated fraction'] = self._drive_guard.out_of_range / max(self._step, 1)
        if realtime:
            values.update(self._sampling.grid.items())
        bursts = [f'rejecting {guard.name}' for guard in guards if guard.in_burst]
        return (WARN, '; '.join(bursts), values) if bursts else (OK, 'running', values)

    def _on_disturbance(self, msg):
        self._disturbance = self._disturbance_guard.check(msg.data)

    def _try_start(self):
        displacement, clock = self._expected
        if (self._displacement_pub.get_subscription_count() >= displacement
                and self._clock_pub.get_subscription_count() >= clock
                and self._drive_sub.get_publisher_count() >= 1):
            self.destroy_timer(self._start_timer)
            self._start()

    def _start(self):
        self.get_logger().info('lockstep start: %s samples at %g Hz' % (
            self._steps or 'unlimited', self._rate))
        self._running = True
        self._started_at = time.perf_counter()
        self._publish_clock()
        self._output.data = self._plant.displacement
        self._displacement_pub.publish(self._output)

    def _publish_clock(self):
        seconds, nanoseconds = divmod(step_time_ns(self._step, self._rate), 1_000_000_000)
        self._clock_msg.clock.sec = seconds
        self._clock_msg.clock.nanosec = nanoseconds
        self._clock_pub.publish(self._clock_msg)

    def _on_drive_lockstep(self, msg):
        if not self._running:
            return
        self._output.data = self._plant.step(self._drive_guard.check(msg.data),
                                             self._disturbance)
        self._step += 1
        if self._step == self._steps:
            self._finish()
            return
        # The clock goes first: its path to the controller (reference,
        # feedforward) is the longer one.
        self._publish_clock()
        self._displacement_pub.publish(self._output)

    def _on_drive(self, msg):
        self._drive = self._drive_guard.check(msg.data)

    def _on_sample(self, index, now_ns):
        self._output.data = self._plant.step(self._drive, self._disturbance)
        self._displacement_pub.publish(self._output)
        self._step += 1
        if self._step == self._steps:
            self._sampling.destroy()
            self._finish()

    def _finish(self):
        self._running = False
        elapsed = time.perf_counter() - self._started_at
        self.get_logger().info('finished %d samples in %.3f s of wall time (%.0f samples/s)' % (
            self._step, elapsed, self._step / elapsed if elapsed > 0.0 else float('inf')))


main = node_main(PlantSimulator, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
