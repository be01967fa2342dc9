"""
Simulated piezo plant node, and the time master of a lockstep graph.

Applies ``drive_voltage`` (clamped like an amplifier) to :class:`hvi_ros.core.plant.PiezoPlant`
and publishes its true ``displacement``; in lockstep it publishes ``/clock`` and advances
exactly one sample per drive. docs/nodes.md lists its parameters and topics, docs/ros.md the
lockstep start handshake, docs/safety.md the drive's one publisher and the watchdog.
"""

import sys
import time

from hvi_ros.core.bouc_wen import BoucWenParams
from hvi_ros.core.plant import PiezoPlant, PlantParams
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT
from hvi_ros.ros.parameters import (
    bouc_wen_specs, check_voltage_limits, initial_state_spec,
    initial_voltage_spec, loop_specs, ParamSpec, quantity_specs, voltage_limit_specs,
)
from hvi_ros.ros.qos import INPUT_QOS, publisher_qos
from hvi_ros.ros.stage import In, Out, Stage, stage_main
from hvi_ros.ros.timing import CLOCK_TOPIC, steady_clock, step_time_ns
from hvi_ros.ros.usage import TopicSpec
from rclpy.lifecycle import TransitionCallbackReturn
from rosgraph_msgs.msg import Clock

__all__ = ['PlantSimulator', 'main']

_START_POLL_S = 0.01
_PLANT_FIELDS = ('natural_frequency_hz', 'damping_ratio', 'creep_gain', 'creep_time_constant_s')


class PlantSimulator(Stage):
    """The simulated plant; in lockstep also the time master."""

    name = 'plant_simulator'
    params = (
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
        ParamSpec('drive_timeout_s', 0.1, 'Real time: watchdog; with no drive for this long '
                  'the amplifier ramps to initial_voltage at rest_slew_rate; 0 = never, else at '
                  'least 2 / sample_rate_hz [s]', low=0.0),
        ParamSpec('rest_slew_rate', 1000.0, 'Rate of the watchdog ramp to rest, > 0 [V/s]',
                  low=0.0),
        *loop_specs(follow_clock=False),
    )
    inputs = (
        In('drive_voltage', 'lockstep: one sample per message; clamped to [v_min, v_max]; '
           'one publisher only',
           out_of_range='clamp', limits=lambda values: (values['v_min'], values['v_max']),
           initial=lambda values: values['initial_voltage'], exclusive=True,
           missing_text='no drive yet: holding initial_voltage',
           stale_text='no drive for drive_timeout_s: ramping to rest',
           episodes_key='drive timeouts'),
        In('disturbance', 'the latest value held, 0 until one arrives', aligned=False,
           initial=lambda values: 0.0, qos=INPUT_QOS),
    )
    outputs = (Out('displacement'),)
    extra_interfaces = (
        TopicSpec('publishes', CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock',
                  'Lockstep: the simulated time, k / sample_rate_hz at sample k [s]'),)
    timeout_param = 'drive_timeout_s'

    def __init__(self, **kwargs):
        self._step = 0
        self._running = False
        super().__init__(**kwargs)

    @staticmethod
    def configure(values):
        check_voltage_limits(values)
        timeout_s, rate = values['drive_timeout_s'], values['sample_rate_hz']
        if 0.0 < timeout_s < 2.0 / rate:
            raise ValueError(f'drive_timeout_s {timeout_s!r} s is shorter than two samples at '
                             f'sample_rate_hz; 0 turns the watchdog off')
        if not values['rest_slew_rate'] > 0.0:
            raise ValueError(f'rest_slew_rate must be > 0 V/s, got {values["rest_slew_rate"]!r}')
        return PiezoPlant(PlantParams(
            hysteresis=BoucWenParams.from_dict(values), v_min=values['v_min'],
            v_max=values['v_max'], **{name: values[name] for name in _PLANT_FIELDS},
            dt=1.0 / values['sample_rate_hz']))

    def on_configure(self, state):
        """Configure as every stage does; rest the plant and, in lockstep, create /clock."""
        result = super().on_configure(state)
        if result == TransitionCallbackReturn.SUCCESS:
            values = self.values
            self.core.reset(values['initial_voltage'], values['z0'])
            self._applied = values['initial_voltage']
            self._clock_msg = Clock()
            if self._lockstep and not hasattr(self, '_clock_pub'):
                self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC,
                                                        publisher_qos('lockstep'))
        return result

    def start_lockstep(self):
        """Start the run at once, or once the expected subscribers have matched."""
        values = self.values
        self._expected = (values['expected_displacement_subscribers'],
                          values['expected_clock_subscribers'])
        if not values['wait_for_subscribers']:
            self._start()
            return
        self.get_logger().info('waiting for %d displacement and %d clock subscriber(s) and a '
                               'drive_voltage publisher' % self._expected)
        self._start_timer = self.create_timer(_START_POLL_S, self._try_start,
                                              clock=steady_clock())

    def _try_start(self):
        displacement, clock = self._expected
        if (self._publisher.get_subscription_count() >= displacement
                and self._clock_pub.get_subscription_count() >= clock
                and self._subscriptions_of_loop[0].get_publisher_count() >= 1):
            self.destroy_timer(self._start_timer)
            self._start()

    def _start(self):
        self.get_logger().info('lockstep start: %s samples at %g Hz' % (
            self.values['steps'] or 'unlimited', self.values['sample_rate_hz']))
        self._running = True
        self._started_at = time.perf_counter()
        self._publish_clock()
        self.publish_output(self.core.displacement)

    def activate(self, plant, held):
        self._started_at = time.perf_counter()
        self._running = not self._lockstep

    def _publish_clock(self):
        seconds, nanoseconds = divmod(step_time_ns(self._step, self.values['sample_rate_hz']),
                                      1_000_000_000)
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = seconds, nanoseconds
        self._clock_pub.publish(self._clock_msg)

    def update(self, plant, x):
        if not self._running:
            return None
        drive = x['drive_voltage']
        if not self._lockstep and not x.fresh['drive_voltage']:
            drive = self._toward_rest()  # the watchdog: no drive, or a contested one
        self._applied = drive
        output = plant.step(drive, x['disturbance'])
        self._step += 1
        if self._step == self.values['steps']:
            self._finish()
            if self._lockstep:
                return None  # the drive of the last sample opens no further one
        elif self._lockstep:
            # The clock goes first: its path to the controller is the longer one.
            self._publish_clock()
        return output

    def _toward_rest(self):
        values = self.values
        rest = min(max(values['initial_voltage'], values['v_min']), values['v_max'])
        step = values['rest_slew_rate'] / values['sample_rate_hz']
        return self._applied + min(max(rest - self._applied, -step), step)

    def _finish(self):
        self._running = False
        self._stop_sampling()
        elapsed = time.perf_counter() - self._started_at
        self.get_logger().info('finished %d samples in %.3f s of wall time (%.0f samples/s)' % (
            self._step, elapsed, self._step / elapsed if elapsed > 0.0 else float('inf')))

    def health_items(self, plant):
        drive = self._input_guards[0]
        return [], {'running': self._running, 'samples': self._step,
                    'applied drive [V]': self._applied,
                    'saturated fraction': drive.out_of_range / max(self._step, 1)}


main = stage_main(PlantSimulator)


if __name__ == '__main__':
    sys.exit(main())
